//! A hand as capsules: palm, four fingers and a thumb, posed over a point of the target.

use glam::DVec3;
use optics::{Capsule, Occluder};

/// How the index finger meets the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandPose {
    /// The fingertip touches the surface.
    Touching,
    /// The fingertip hovers this far above the surface (mm).
    Hovering(f64),
}

/// A hand of adult size: finger radius 8 mm, index finger 75 mm long, palm 45 mm wide.
#[derive(Debug, Clone, PartialEq)]
pub struct Hand {
    /// Its capsules.
    pub capsules: Vec<Capsule>,
    /// Where the index fingertip's centre is (mm).
    pub fingertip: DVec3,
    /// The point of the surface under the fingertip.
    pub contact: DVec3,
}

impl Hand {
    /// A hand pointing at `contact` on a surface with unit normal `normal` (toward the plate),
    /// the arm coming from direction `from` (in the surface's plane, e.g. -y), the finger rising
    /// away from the surface at 35 deg toward the palm.
    pub fn pointing(contact: DVec3, normal: DVec3, from: DVec3, pose: HandPose) -> Hand {
        let n = normal.normalize();
        // In-plane direction toward the arm.
        let back = (from - n * from.dot(n)).normalize_or(n.any_orthonormal_vector());
        let side = n.cross(back).normalize();
        let r = 8.0;
        let gap = match pose {
            HandPose::Touching => 0.0,
            HandPose::Hovering(h) => h.max(0.0),
        };
        let tip = contact + n * (r + gap);
        let rise = (back * 35f64.to_radians().cos() + n * 35f64.to_radians().sin()).normalize();
        let knuckle = tip + rise * 75.0;
        let mut capsules = vec![Capsule { a: tip, b: knuckle, radius: r }];
        // Three curled fingers beside the index, lifted off the surface.
        for (i, len) in [(1.0, 45.0), (2.0, 40.0), (3.0, 35.0)] {
            let base = knuckle + side * (17.0 * i) + n * 4.0;
            capsules.push(Capsule { a: base, b: base - rise * len * 0.5 + n * 12.0, radius: r * 0.95 });
        }
        // Palm: a thick capsule across the knuckles, reaching back toward the wrist.
        let palm_a = knuckle + side * 25.0 + rise * 10.0 + n * 8.0;
        let palm_b = palm_a + back * 70.0 + n * 25.0;
        capsules.push(Capsule { a: palm_a, b: palm_b, radius: 25.0 });
        // Thumb, on the other side.
        let thumb_base = knuckle - side * 12.0 + rise * 20.0;
        capsules.push(Capsule { a: thumb_base, b: thumb_base - side * 30.0 + n * 20.0, radius: 9.0 });
        Hand { capsules, fingertip: tip, contact }
    }

    /// The hand as an occluder of rays.
    pub fn occluder(&self) -> Occluder {
        Occluder::new(self.capsules.clone())
    }

    /// Whether the segment from `a` to `b` passes through the hand.
    pub fn blocks(&self, a: DVec3, b: DVec3) -> bool {
        self.occluder().blocks(a, b - a)
    }
}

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

/// Radius of the disc over which a touching fingertip's pad lies flat on the surface (mm).
///
/// A fingertip is soft: pressed on a surface with a light touch it flattens into a contact
/// patch some 50 to 100 mm^2 in area, not a point. The hand's capsules are rigid, so a touching
/// finger is sunk into the surface until its surface crosses the target's on a disc of this
/// radius (4.5 mm: 64 mm^2, the lower end, a light touch), 1.39 mm deep for the 8 mm finger.
/// This is an assumption of the model, not a measurement: it matters for the touch sensor,
/// since the skin leaves the surface at the patch's rim at an angle (34 deg) instead of
/// tangentially, so the finger's outline stays close to the surface around the patch, and its
/// image on the proxy stays sharp there.
pub const CONTACT_PATCH_RADIUS_MM: f64 = 4.5;

/// Around a contact, the target may reach into the hand: within twice the contact patch's
/// radius of the contact, [`Hand::penetration`] does not look. The fingertip is sunk into the
/// surface there by design, and more so where the surface curves up around the patch.
pub const CONTACT_CLEARANCE_MM: f64 = 2.0 * CONTACT_PATCH_RADIUS_MM;

/// The angle at which [`Hand::with_fingers`]'s fingers rise from the surface (deg).
pub const FINGER_RISE_DEG: f64 = 35.0;

/// A hand of adult size: finger radius 8 mm, index finger 75 mm long, palm 45 mm wide.
#[derive(Debug, Clone, PartialEq)]
pub struct Hand {
    /// Its capsules.
    pub capsules: Vec<Capsule>,
    /// The centres of the extended fingers' tips (mm).
    pub fingertips: Vec<DVec3>,
    /// The surface points under the extended fingertips: the touched points when touching.
    pub contacts: Vec<DVec3>,
    /// The pose.
    pub pose: HandPose,
}

impl Hand {
    /// A hand pointing at `contact` on a surface with unit normal `normal` (toward the plate),
    /// the arm coming from direction `from` (in the surface's plane, e.g. -y), the finger rising
    /// away from the surface at 35 deg toward the palm. Touching, the fingertip's pad lies flat
    /// on a disc of [`CONTACT_PATCH_RADIUS_MM`] around `contact`.
    pub fn pointing(contact: DVec3, normal: DVec3, from: DVec3, pose: HandPose) -> Hand {
        Hand::with_fingers(&[(contact, normal)], from, pose)
    }

    /// A hand with one extended finger per `(contact, surface normal)` (index, then middle,
    /// ring, little; at most four), the others curled, the arm coming from `from`. Each extended
    /// finger rises from its tip at 35 deg toward the palm; the palm and the curled fingers sit
    /// behind the first finger's knuckle, as in [`Hand::pointing`].
    pub fn with_fingers(touch: &[(DVec3, DVec3)], from: DVec3, pose: HandPose) -> Hand {
        Hand::rising(touch, from, pose, FINGER_RISE_DEG.to_radians())
    }

    /// [`Hand::with_fingers`] with the fingers rising from their tips at `rise_rad` to the
    /// surface instead of [`FINGER_RISE_DEG`]: steeper to reach a narrow part (an ear) without
    /// the palm coming down on what lies around it.
    pub fn rising(touch: &[(DVec3, DVec3)], from: DVec3, pose: HandPose, rise_rad: f64) -> Hand {
        let touch = if touch.is_empty() { &[(DVec3::ZERO, DVec3::Z)][..] } else { &touch[..touch.len().min(4)] };
        let n = touch.iter().map(|t| t.1).sum::<DVec3>().normalize_or(DVec3::Z);
        // In-plane direction toward the arm.
        let back = (from - n * from.dot(n)).normalize_or(n.any_orthonormal_vector());
        let side = n.cross(back).normalize();
        let r = 8.0;
        let gap = match pose {
            // Sunk so that the tip's sphere meets the surface on the contact patch.
            HandPose::Touching => -(r - (r * r - CONTACT_PATCH_RADIUS_MM * CONTACT_PATCH_RADIUS_MM).sqrt()),
            HandPose::Hovering(h) => h.max(0.0),
        };
        let rise = (back * rise_rad.cos() + n * rise_rad.sin()).normalize();
        let mut capsules = Vec::new();
        let mut fingertips = Vec::new();
        let mut knuckle = DVec3::ZERO;
        for (i, &(contact, normal)) in touch.iter().enumerate() {
            let tip = contact + normal.normalize_or(n) * (r + gap);
            let k = tip + rise * [75.0, 80.0, 75.0, 62.0][i];
            if i == 0 {
                knuckle = k;
            }
            capsules.push(Capsule { a: tip, b: k, radius: r });
            fingertips.push(tip);
        }
        // The curled fingers beside the extended ones, lifted off the surface.
        for (i, len) in [(1.0, 45.0), (2.0, 40.0), (3.0, 35.0)].into_iter().skip(touch.len() - 1) {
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
        Hand { capsules, fingertips, contacts: touch.iter().map(|t| t.0).collect(), pose }
    }

    /// The hand as an occluder of rays.
    pub fn occluder(&self) -> Occluder {
        Occluder::new(self.capsules.clone())
    }

    /// How deep the hand reaches into `target` (mm; 0 when clear), away from its contacts: over
    /// the target's vertices, edge midpoints and face centres farther than
    /// [`CONTACT_CLEARANCE_MM`] from every contact, the deepest inside a capsule.
    ///
    /// [`Hand::with_fingers`] poses the hand against the contact's tangent plane, blind to the
    /// rest of the target. On a curved object, a finger rising from a contact on the bunny's
    /// ear down the slope runs through its head: a pose no user can take, whose finger meets
    /// the head's surface in a sharp edge, a second touch. Choose poses for which this is 0.
    ///
    /// The target is sampled, not intersected exactly: a capsule that passes through a face
    /// larger than itself between those samples (a board of two triangles) reads 0. For
    /// tessellated objects (the bunny's faces are about 3 mm across, the fingers 16 mm thick)
    /// the samples are close enough. A hand with non-finite capsules reads infinite.
    pub fn penetration(&self, target: &geometry::Mesh) -> f64 {
        (-self.clearance(target, CONTACT_CLEARANCE_MM)).max(0.0)
    }

    /// The least gap between the hand and `target` (mm; negative where the hand reaches into
    /// it) over the samples of [`Hand::penetration`] farther than `beyond_mm` from every
    /// contact: how close the rest of the hand comes to touching there. A part of the hand a
    /// millimetre or two off the surface gives the edge of a touch too. Around the contact the
    /// touching finger itself is near the surface (about 3 mm off a plane at [`CONTACT_CLEARANCE_MM`]),
    /// so ask beyond that. Infinite with no sample that far out; minus infinity for a hand with
    /// non-finite capsules.
    pub fn clearance(&self, target: &geometry::Mesh, beyond_mm: f64) -> f64 {
        if !self.capsules.iter().all(|c| c.a.is_finite() && c.b.is_finite() && c.radius.is_finite()) {
            return f64::NEG_INFINITY;
        }
        let gap = |p: DVec3| -> f64 {
            if self.contacts.iter().any(|c| (p - *c).length() < beyond_mm) {
                return f64::INFINITY;
            }
            self.capsules
                .iter()
                .map(|c| (p - (c.a + (c.b - c.a) * c.axis_param(p))).length() - c.radius)
                .fold(f64::INFINITY, f64::min)
        };
        let v = |i: u32| target.positions.get(i as usize).copied().unwrap_or(DVec3::NAN);
        target
            .triangles
            .iter()
            .flat_map(|&[i, j, k]| {
                let (a, b, c) = (v(i), v(j), v(k));
                [a, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5, (a + b + c) / 3.0]
            })
            .filter(|p| p.is_finite())
            .map(gap)
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the segment from `a` to `b` passes through the hand.
    pub fn blocks(&self, a: DVec3, b: DVec3) -> bool {
        self.occluder().blocks(a, b - a)
    }
}

/// The target's surface nearest the plate above plate point `(x, y)`, and its unit normal
/// (turned toward the plate), if the target is there.
pub fn surface_under(scene: &optics::Scene, x: f64, y: f64) -> Option<(DVec3, DVec3)> {
    let target = scene.target();
    geometry::surface_under(&geometry::RayCaster::new(target), target, x, y).map(|(p, n, _)| (p, n))
}

/// Two fingers (index and middle) on the target, 22 mm apart across the arm, centred on plate
/// point `(x, y)`, the arm coming from `-y` (Fig. 12's two-finger touch); `None` where the
/// target is not under both fingertips.
pub fn two_fingers(scene: &optics::Scene, x: f64, y: f64, pose: HandPose) -> Option<Hand> {
    two_fingers_from(scene, x, y, -DVec3::Y, pose)
}

/// [`two_fingers`] with the arm coming from direction `from` (its part across the plate's
/// normal, as seen from the plate): the fingertips 22 mm apart across it.
pub fn two_fingers_from(scene: &optics::Scene, x: f64, y: f64, from: DVec3, pose: HandPose) -> Option<Hand> {
    let back = DVec3::new(from.x, from.y, 0.0).try_normalize()?;
    let across = DVec3::Z.cross(back) * 11.0;
    let a = surface_under(scene, x - across.x, y - across.y)?;
    let b = surface_under(scene, x + across.x, y + across.y)?;
    Some(Hand::with_fingers(&[a, b], back, pose))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether point `p` lies inside one of the hand's capsules (distance to its axis segment).
    fn inside(hand: &Hand, p: DVec3) -> bool {
        hand.capsules.iter().any(|c| {
            let d = c.b - c.a;
            let t = ((p - c.a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
            (p - (c.a + d * t)).length() < c.radius
        })
    }

    #[test]
    fn a_touching_fingertip_lies_flat_on_its_contact_patch_and_a_hovering_one_clears_the_surface() {
        // A plane tilted 45 deg about x, as in the paper's rig; the arm from -y.
        let n = DVec3::new(0.0, -1.0, 1.0).normalize();
        let (u, v) = (DVec3::X, n.cross(DVec3::X));
        let contact = DVec3::new(10.0, -20.0, -300.0);
        let touch = Hand::pointing(contact, n, -DVec3::Y, HandPose::Touching);
        let hover = Hand::pointing(contact, n, -DVec3::Y, HandPose::Hovering(10.0));
        let a = CONTACT_PATCH_RADIUS_MM;
        for k in 0..16 {
            let phi = k as f64 / 16.0 * std::f64::consts::TAU;
            let dir = u * phi.cos() + v * phi.sin();
            // The surface point itself, a hair above it (rays leave from there).
            let at = |s: f64| contact + dir * s + n * 1e-6;
            assert!(inside(&touch, at(0.97 * a)), "inside the patch at {phi:.2} rad");
            assert!(!inside(&hover, at(0.0)) && !inside(&hover, at(0.97 * a)));
        }
        // Outside the patch, away from the arm (ahead of the tip and to its sides), the surface is
        // clear of the finger.
        for phi in [0.0, 0.25, 0.5, 0.75, 1.0].map(|f: f64| f * std::f64::consts::PI) {
            let dir = u * phi.cos() + v * phi.sin();
            assert!(!inside(&touch, contact + dir * (1.03 * a) + n * 1e-6), "outside the patch at {phi:.2} rad");
        }
        // The contact is the patch's centre: the tip's sphere sits straight over it.
        let tip = touch.fingertips[0];
        assert!(((tip - contact).normalize() - n).length() < 1e-9);
        assert!((tip - contact).length() < 8.0 && (tip - contact).length() > 6.0);
    }

    /// A tiny triangle (0.02 mm) centred on `c`, as mesh positions from index `base`.
    fn speck(c: DVec3, base: u32) -> (Vec<DVec3>, [u32; 3]) {
        let e = 0.01;
        (
            vec![c + DVec3::new(e, 0.0, 0.0), c + DVec3::new(-e, e, 0.0), c + DVec3::new(-e, -e, 0.0)],
            [base, base + 1, base + 2],
        )
    }

    #[test]
    fn a_hand_reaching_into_the_target_away_from_its_contact_is_caught_by_its_depth() {
        // A large floor at z = 0 under a touching hand, the arm from -y.
        let contact = DVec3::ZERO;
        let hand = Hand::pointing(contact, DVec3::Z, -DVec3::Y, HandPose::Touching);
        let mut positions = vec![
            DVec3::new(-300.0, -300.0, 0.0),
            DVec3::new(300.0, -300.0, 0.0),
            DVec3::new(300.0, 300.0, 0.0),
            DVec3::new(-300.0, 300.0, 0.0),
        ];
        let mut triangles = vec![[0, 1, 2], [0, 2, 3]];
        // A speck of the floor at the contact lies inside the sunk fingertip, as the pose intends.
        let (p, t) = speck(contact, 4);
        positions.extend(p);
        triangles.push(t);
        let floor = geometry::Mesh::new(positions.clone(), triangles.clone());
        assert_eq!(hand.penetration(&floor), 0.0, "the contact patch is no penetration");
        // A speck on the index finger's axis, 40 mm up from the tip: 8 mm deep (the radius).
        let tip = hand.fingertips[0];
        let rise = (hand.capsules[0].b - hand.capsules[0].a).normalize();
        let (p, t) = speck(tip + rise * 40.0, positions.len() as u32);
        positions.extend(p);
        triangles.push(t);
        let depth = Hand::penetration(&hand, &geometry::Mesh::new(positions, triangles));
        assert!((depth - 8.0).abs() < 0.02, "depth {depth}");
        // The same speck 2 mm outside the finger's surface: clear again.
        let out = tip + rise * 40.0 + rise.cross(DVec3::X).normalize() * 10.0;
        let (p, t) = speck(out, 0);
        assert_eq!(hand.penetration(&geometry::Mesh::new(p, vec![t])), 0.0);
    }

    #[test]
    fn clearance_reads_the_gap_to_the_rest_of_the_target_and_a_steeper_finger_widens_it() {
        // A floor at z = 0, ending 30 mm beyond the contact.
        let floor = [
            DVec3::new(-300.0, -300.0, 0.0),
            DVec3::new(300.0, -300.0, 0.0),
            DVec3::new(300.0, 30.0, 0.0),
            DVec3::new(-300.0, 30.0, 0.0),
        ];
        let hovering = Hand::pointing(DVec3::ZERO, DVec3::Z, -DVec3::Y, HandPose::Hovering(10.0));
        let plane = geometry::Mesh::new(floor.to_vec(), vec![[0, 1, 2], [0, 2, 3]]);
        // Samples (vertices, edge midpoints, centres) near the contact, under the hovering
        // tip: the gap there is the hover height, and nothing is nearer.
        let mut positions = plane.positions.clone();
        let mut triangles = plane.triangles.clone();
        let (p, t) = speck(DVec3::new(0.0, 0.0, 0.0), positions.len() as u32);
        positions.extend(p);
        triangles.push(t);
        let with_speck = geometry::Mesh::new(positions, triangles);
        let gap = hovering.clearance(&with_speck, 0.0);
        assert!((gap - 10.0).abs() < 0.05, "hover gap {gap}");
        assert_eq!(hovering.penetration(&with_speck), 0.0);
        // Beyond 15 mm only the floor's far samples count (its corners, edge midpoints and
        // centres), and the finger rises away from the surface: the gap there is wider.
        let far = hovering.clearance(&with_speck, 15.0);
        assert!(far > 10.5 && far.is_finite(), "gap beyond 15 mm {far}");
        // A speck 20 mm up, 25 mm beyond the tip along the arm: a finger at 35 deg passes
        // through it, one at 80 deg clears it.
        let (p, t) = speck(DVec3::new(0.0, -25.0, 20.0), 0);
        let speck_mesh = geometry::Mesh::new(p, vec![t]);
        let flat = Hand::pointing(DVec3::ZERO, DVec3::Z, -DVec3::Y, HandPose::Touching);
        let steep = Hand::rising(&[(DVec3::ZERO, DVec3::Z)], -DVec3::Y, HandPose::Touching, 80f64.to_radians());
        assert!(flat.clearance(&speck_mesh, 15.0) < 0.0 && flat.penetration(&speck_mesh) > 0.0);
        assert!(steep.clearance(&speck_mesh, 15.0) > 5.0, "{}", steep.clearance(&speck_mesh, 15.0));
        assert_eq!(flat, Hand::rising(&[(DVec3::ZERO, DVec3::Z)], -DVec3::Y, HandPose::Touching, 35f64.to_radians()));
    }
}

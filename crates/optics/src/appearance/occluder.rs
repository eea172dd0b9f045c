//! What stands in the light's way between the plate and the target: an [`Occluder`] made of
//! [`Capsule`]s (a hand: palm and fingers), with exact ray and segment tests against them.
//!
//! The forward simulation asks whether a ray from a hole to its landing point passes through
//! the hand ([`Occluder::blocks`]); the plate run backward asks where a ray first meets the
//! skin ([`Occluder::first_hit`]). Both are asked millions of times, so each has a quick way
//! out: a bounding sphere around all capsules, and per plate point a [`GnomonicBox`] of the
//! directions that can meet the hand at all.

use glam::{DVec2, DVec3};

/// A capsule: the points within `radius` of the segment `a`-`b` (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: DVec3,
    /// The other end.
    pub b: DVec3,
    /// Radius.
    pub radius: f64,
}

/// Something in the light's way between the plate and the target, made of capsules (a hand:
/// palm and fingers).
#[derive(Debug, Clone, PartialEq)]
pub struct Occluder {
    capsules: Vec<Capsule>,
    /// A sphere around all capsules, for a quick miss.
    bound: Capsule,
}

impl Occluder {
    /// An occluder of these capsules.
    pub fn new(capsules: Vec<Capsule>) -> Occluder {
        let pts: Vec<DVec3> = capsules.iter().flat_map(|c| [c.a, c.b]).collect();
        let center = pts.iter().copied().sum::<DVec3>() / pts.len().max(1) as f64;
        let radius = capsules
            .iter()
            .map(|c| (c.a - center).length().max((c.b - center).length()) + c.radius)
            .fold(0.0, f64::max);
        Occluder { capsules, bound: Capsule { a: center, b: center, radius } }
    }

    /// Its capsules.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// Whether the segment from `o` to `o + d` passes through any capsule.
    pub fn blocks(&self, o: DVec3, d: DVec3) -> bool {
        segment_hits_capsule(o, d, &self.bound) && self.capsules.iter().any(|c| segment_hits_capsule(o, d, c))
    }

    /// A box in gnomonic coordinates seen from plate point `h` (a direction `g` is the ray
    /// `h + g d`, `z = -d`) that holds every direction through the occluder: a ray whose direction
    /// lies outside it cannot meet it (see [`GnomonicBox::may_hit_from`] for rays starting
    /// elsewhere). `None` when a capsule reaches within its radius of the plate plane (then every
    /// ray must be tested).
    pub fn gnomonic_box(&self, h: DVec2) -> Option<GnomonicBox> {
        let boxes = self.capsule_boxes(h)?;
        let mut all = GnomonicBox {
            lo: DVec2::splat(f64::INFINITY),
            hi: DVec2::splat(f64::NEG_INFINITY),
            nearest: f64::INFINITY,
        };
        for b in &boxes {
            all = GnomonicBox { lo: all.lo.min(b.lo), hi: all.hi.max(b.hi), nearest: all.nearest.min(b.nearest) };
        }
        Some(all)
    }

    /// [`Self::gnomonic_box`] of each capsule.
    pub fn capsule_boxes(&self, h: DVec2) -> Option<Vec<GnomonicBox>> {
        self.capsules
            .iter()
            .map(|c| {
                let (da, db) = (-c.a.z, -c.b.z);
                let near = da.min(db) - c.radius;
                if near <= 1e-6 * c.radius.max(1.0) {
                    return None;
                }
                let ga = (DVec2::new(c.a.x, c.a.y) - h) / da;
                let gb = (DVec2::new(c.b.x, c.b.y) - h) / db;
                // A sphere of radius r at depth d seen in direction g spans at most
                // (r / (d - r)) (1 + |g|^2) in gnomonic units (radially stretched by sec^2); the
                // segment's projection is the segment between its ends', so the worst end bounds it.
                let g2 = ga.length_squared().max(gb.length_squared());
                let rho = 1.6 * c.radius / near * (1.0 + g2);
                Some(GnomonicBox {
                    lo: ga.min(gb) - DVec2::splat(rho),
                    hi: ga.max(gb) + DVec2::splat(rho),
                    nearest: near,
                })
            })
            .collect()
    }

    /// [`Self::first_hit`] for a ray of gnomonic direction `g` that starts at most `offset_mm`
    /// from the plate point of `boxes` (from [`Self::capsule_boxes`]): capsules whose box the
    /// direction misses are skipped.
    pub fn first_hit_boxed(
        &self,
        o: DVec3,
        u: DVec3,
        t_max: f64,
        g: DVec2,
        offset_mm: f64,
        boxes: &[GnomonicBox],
    ) -> Option<(usize, f64, DVec3)> {
        let mut best: Option<(usize, f64, DVec3)> = None;
        for (i, (c, b)) in self.capsules.iter().zip(boxes).enumerate() {
            if !b.may_hit_from(g, offset_mm) {
                continue;
            }
            if let Some(t) = ray_capsule(o, u, c)
                && t <= t_max
                && best.is_none_or(|b| t < b.1)
            {
                best = Some((i, t, c.normal_at(o + u * t)));
            }
        }
        best
    }

    /// The nearest surface of the occluder along the ray `o + t u` (`u` unit) with
    /// `0 < t <= t_max`, seen from outside: `(capsule index, t, outward unit normal)`.
    pub fn first_hit(&self, o: DVec3, u: DVec3, t_max: f64) -> Option<(usize, f64, DVec3)> {
        if !segment_hits_capsule(o, u * t_max, &self.bound) {
            return None;
        }
        let mut best: Option<(usize, f64, DVec3)> = None;
        for (i, c) in self.capsules.iter().enumerate() {
            if let Some(t) = ray_capsule(o, u, c)
                && t <= t_max
                && best.is_none_or(|b| t < b.1)
            {
                best = Some((i, t, c.normal_at(o + u * t)));
            }
        }
        best
    }
}

/// See [`Occluder::gnomonic_box`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnomonicBox {
    /// Lower corner.
    pub lo: DVec2,
    /// Upper corner.
    pub hi: DVec2,
    /// The least depth of any point of the occluder (mm).
    pub nearest: f64,
}

impl GnomonicBox {
    /// Whether direction `g` may meet the occluder.
    #[inline(always)]
    pub fn may_hit(&self, g: DVec2) -> bool {
        g.x >= self.lo.x && g.x <= self.hi.x && g.y >= self.lo.y && g.y <= self.hi.y
    }

    /// Whether a ray of direction `g` starting at most `offset_mm` from the box's plate point
    /// (in the plate plane) may meet the occluder: seen from that point, the ray's points at
    /// depth `d >= nearest` lie within `offset / d` of `g`.
    #[inline(always)]
    pub fn may_hit_from(&self, g: DVec2, offset_mm: f64) -> bool {
        let e = offset_mm / self.nearest;
        g.x >= self.lo.x - e && g.x <= self.hi.x + e && g.y >= self.lo.y - e && g.y <= self.hi.y + e
    }
}

impl Capsule {
    /// The parameter in `[0, 1]` of the axis point nearest `p`.
    pub fn axis_param(&self, p: DVec3) -> f64 {
        let ab = self.b - self.a;
        let l2 = ab.length_squared();
        if l2 <= 1e-18 { 0.0 } else { ((p - self.a).dot(ab) / l2).clamp(0.0, 1.0) }
    }

    /// The outward unit normal at (or the direction toward) surface point `p`.
    pub fn normal_at(&self, p: DVec3) -> DVec3 {
        let c = self.a + (self.b - self.a) * self.axis_param(p);
        (p - c).normalize_or(DVec3::Z)
    }
}

/// The first `t > 0` where the ray `o + t u` (`u` unit) enters capsule `c`, if it does (a ray
/// starting inside gets `None`).
fn ray_capsule(o: DVec3, u: DVec3, c: &Capsule) -> Option<f64> {
    let sphere = |center: DVec3| -> Option<f64> {
        let oc = o - center;
        let b = u.dot(oc);
        let h = b * b - (oc.length_squared() - c.radius * c.radius);
        (h >= 0.0).then(|| -b - h.sqrt()).filter(|t| *t > 0.0)
    };
    let ba = c.b - c.a;
    let baba = ba.length_squared();
    if baba <= 1e-18 {
        return sphere(c.a);
    }
    let oa = o - c.a;
    let (bard, baoa, rdoa, oaoa) = (ba.dot(u), ba.dot(oa), u.dot(oa), oa.length_squared());
    let a = baba - bard * bard;
    let b = baba * rdoa - baoa * bard;
    let cc = baba * oaoa - baoa * baoa - c.radius * c.radius * baba;
    if a > 1e-12 * baba {
        let h = b * b - a * cc;
        if h < 0.0 {
            return None;
        }
        let t = (-b - h.sqrt()) / a;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba {
            return (t > 0.0).then_some(t);
        }
    }
    // The caps (or a ray along the axis).
    match (sphere(c.a), sphere(c.b)) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

/// Whether the segment `o + t d`, `t in [0, 1]`, comes within `c.radius` of the capsule's axis.
fn segment_hits_capsule(o: DVec3, d: DVec3, c: &Capsule) -> bool {
    // Closest points between two segments (Ericson, Real-Time Collision Detection, 5.1.9).
    let (p1, q1, p2, q2) = (o, o + d, c.a, c.b);
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    let (s, t);
    if a <= 1e-18 && e <= 1e-18 {
        return r.length_squared() <= c.radius * c.radius;
    }
    if a <= 1e-18 {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let cc = d1.dot(r);
        if e <= 1e-18 {
            t = 0.0;
            s = (-cc / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 1e-18 { ((b * f - cc * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-cc / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - cc) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    let (c1, c2) = (p1 + d1 * s, p2 + d2 * t);
    (c1 - c2).length_squared() <= c.radius * c.radius
}

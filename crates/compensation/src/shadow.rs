//! A hand's soft shadow: how much of the plate each target point still sees past an occluder.

use glam::{DVec2, DVec3};
use optics::{Occluder, Scene};
use rayon::prelude::*;

/// The fraction of the converging light that still reaches each target point in `points` past
/// `occluder`: over the open holes at the points of a `spacing_mm` grid on the plate, each
/// weighted by its converging flux from the point's mirror on the proxy (Eq. 2's
/// both-deflected fraction, the incidence cosine, `1 / d^2`), the share whose ray from the
/// hole to the point the occluder does not cut. 1 where nothing is in the way; 0 where the
/// point sees no open hole. The visibility varies over the shadow's penumbra, tens of mm, so a
/// grid of 10 mm (about 2,400 holes on the paper's plate) is enough.
pub fn plate_visibility(
    scene: &Scene,
    points: &[DVec3],
    open: Option<&[bool]>,
    occluder: &Occluder,
    spacing_mm: f64,
) -> Vec<f32> {
    let holes = scene.holes();
    let plate = scene.plate();
    let spacing = if spacing_mm.is_finite() && spacing_mm > 0.0 { spacing_mm } else { 10.0 };
    let (nx, ny) = ((plate.size_mm[0] / spacing).ceil() as usize, (plate.size_mm[1] / spacing).ceil() as usize);
    let mut samples: Vec<(DVec3, Option<optics::GnomonicBox>)> = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let p = DVec2::new(
                -plate.size_mm[0] / 2.0 + (i as f64 + 0.5) * spacing,
                -plate.size_mm[1] / 2.0 + (j as f64 + 0.5) * spacing,
            );
            if let Some(id) = holes.id_at(p)
                && open.is_none_or(|o| o.get(id).copied().unwrap_or(false))
            {
                let h = holes.position(id);
                samples.push((DVec3::new(h.x, h.y, 0.0), occluder.gnomonic_box(h)));
            }
        }
    }
    let optics = scene.optics();
    points
        .par_iter()
        .map(|x| {
            let p = DVec3::new(x.x, x.y, -x.z);
            let (mut all, mut seen) = (0.0f64, 0.0f64);
            for (h3, gbox) in &samples {
                let d = *h3 - p;
                let u = d.normalize();
                let w = optics.paths(u).both * (-u.z) / d.length_squared();
                if w.is_nan() || w <= 0.0 {
                    continue;
                }
                all += w;
                // The occluder's directions from this hole bound where it can cut (gnomonic
                // coordinates of the ray toward the point); most rays pass far from it.
                let g = DVec2::new(x.x - h3.x, x.y - h3.y) / -x.z;
                let maybe = gbox.as_ref().is_none_or(|b| b.may_hit(g));
                if !(maybe && occluder.blocks(*h3, *x - *h3)) {
                    seen += w;
                }
            }
            if all > 0.0 { (seen / all) as f32 } else { 0.0 }
        })
        .collect()
}

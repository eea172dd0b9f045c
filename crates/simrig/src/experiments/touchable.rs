//! Where on a target a user can touch so that the IR camera sees it well, and how to spread a
//! study's touches over such points. Shared by the `ir` experiment's segment study and the touch
//! accuracy study.

use geometry::RayCaster;
use glam::{DVec2, DVec3};
use optics::Scene;

use crate::{IrRig, Result, SimError};

/// A point of the target that a user can touch where the IR camera sees it well.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchable {
    /// On the target (mm).
    pub point: DVec3,
    /// The target's normal there, toward the plate.
    pub normal: DVec3,
    /// The target's face.
    pub triangle: u32,
    /// The projector sees its proxy point within 60 deg of the normal.
    pub projector_sees: bool,
}

/// What the detector that will look at the frames ignores: the touchable points keep clear of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorReach {
    /// Every background pixel within this many pixels of a point must read at least
    /// `min_background` (the detector's border: the point lies in its valid region; the border
    /// plus the edge filter's half-width: so does all that the filter reads around it).
    pub clear_px: usize,
    /// The darkest background the detector works on (DN).
    pub min_background: f64,
}

/// The mean of the 5 x 5 pixels of an 8-bit `width`-wide image around continuous pixel
/// coordinates `px`; 0 where that window leaves the image.
pub fn mean_5x5(image: &[u8], width: usize, px: DVec2) -> f64 {
    let height = image.len() / width.max(1);
    let (x, y) = (px.x.floor() as i64, px.y.floor() as i64);
    if x < 2 || y < 2 || x + 2 >= width as i64 || y + 2 >= height as i64 {
        return 0.0;
    }
    let (x, y) = (x as usize, y as usize);
    (y - 2..=y + 2).flat_map(|j| (x - 2..=x + 2).map(move |i| image[j * width + i] as f64)).sum::<f64>() / 25.0
}

/// The touchable points of a `step` mm grid of the target's plate-facing surface (the first
/// surface under the plate): the proxy point is visible to the IR camera within `max_view_deg`
/// of its normal, 25 px inside the frame, lit by the LEDs (the background's 5 x 5 mean at least
/// 40 % of its 99th percentile), and clear of what the detector ignores (`reach`).
/// [`Touchable::projector_sees`] says whether the projector sees it within 60 deg too, as a
/// study point needs (the projector shows a cross there).
pub fn touchable_points(
    scene: &Scene,
    ir: &IrRig,
    background: &[u8],
    step: f64,
    reach: DetectorReach,
    max_view_deg: f64,
) -> Result<Vec<Touchable>> {
    let target = scene.target();
    let proxy = geometry::proxy_of(target);
    target.aabb().ok_or_else(|| SimError::Unsuitable {
        what: "the target has no triangles".into(),
        fix: "give a target mesh with faces".into(),
    })?;
    let pc = RayCaster::new(&proxy);
    let (projector, _) = rig::default_viewpoint(&proxy)?;
    let pin = &ir.camera.pinhole;
    let sees = |eye: DVec3, q: DVec3, n: DVec3, min_cos: f64| {
        let d = eye - q;
        let len = d.length();
        n.dot(d / len) > min_cos && pc.first_hit(eye, -d / len, 0.0, len - 0.5, None).is_none()
    };
    let mut sorted: Vec<u8> = background.iter().copied().filter(|v| *v > 0).collect();
    sorted.sort_unstable();
    let bright = sorted.get(sorted.len() * 99 / 100).copied().unwrap_or(0) as f64;
    let (w, h) = (pin.width, pin.height);
    let r = reach.clear_px;
    let window_min = |px: DVec2| {
        let (x, y) = (px.x as usize, px.y as usize);
        (y - r..=y + r).flat_map(|j| (x - r..=x + r).map(move |i| background[j * w + i])).min().unwrap_or(0) as f64
    };
    let mut pts = Vec::new();
    for (p, n, triangle) in geometry::surface_grid(target, step) {
        let (q, nq) = (DVec3::new(p.x, p.y, -p.z), DVec3::new(n.x, n.y, -n.z));
        let margin = 25f64.max(r as f64 + 1.0);
        let Some(px) = pin
            .project(q)
            .filter(|px| px.x > margin && px.y > margin && px.x < w as f64 - margin && px.y < h as f64 - margin)
        else {
            continue;
        };
        let brightness = mean_5x5(background, w, px);
        let darkest_near = window_min(px);
        if brightness >= 0.4 * bright
            && darkest_near >= reach.min_background
            && sees(pin.position, q, nq, max_view_deg.to_radians().cos())
        {
            let projector_sees = sees(projector, q, nq, 0.5);
            pts.push(Touchable { point: p, normal: n, triangle, projector_sees });
        }
    }
    Ok(pts)
}

/// Up to `count` of `points` spread out: farthest-point sampling from the one nearest their
/// mean. Their indices, in the order chosen.
pub fn spread(points: &[DVec3], count: usize) -> Vec<usize> {
    if points.is_empty() {
        return Vec::new();
    }
    let mean = points.iter().sum::<DVec3>() / points.len() as f64;
    let first = (0..points.len()).min_by(|&a, &b| (points[a] - mean).length().total_cmp(&(points[b] - mean).length()));
    let mut chosen = vec![first.unwrap_or(0)];
    let mut dist: Vec<f64> = points.iter().map(|p| (*p - points[chosen[0]]).length()).collect();
    while chosen.len() < count.min(points.len()) {
        let Some(k) = (0..points.len()).max_by(|&a, &b| dist[a].total_cmp(&dist[b])) else { break };
        chosen.push(k);
        for (d, p) in dist.iter_mut().zip(points) {
            *d = d.min((*p - points[k]).length());
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_starts_in_the_middle_and_takes_the_farthest_next() {
        // Five points on a line: the middle one (nearest the mean), then an end, then the other.
        let pts: Vec<DVec3> = [0.0, 1.0, 2.0, 3.0, 10.0].iter().map(|&x| DVec3::new(x, 0.0, 0.0)).collect();
        // Mean 3.2: nearest is x = 3; farthest from it x = 10 (7), then x = 0 (3 from 3).
        assert_eq!(spread(&pts, 3), vec![3, 4, 0]);
        assert_eq!(spread(&pts, 99).len(), 5);
        assert!(spread(&[], 3).is_empty());
    }

    #[test]
    fn the_5x5_mean_is_the_window_average_and_zero_at_the_border() {
        let w = 8;
        let img: Vec<u8> = (0..64).map(|i| i as u8).collect();
        // Window around pixel (4, 4): rows 2..=6, columns 2..=6; mean of j * 8 + i = 4 * 8 + 4.
        assert_eq!(mean_5x5(&img, w, DVec2::new(4.5, 4.5)), 36.0);
        assert_eq!(mean_5x5(&img, w, DVec2::new(1.0, 4.0)), 0.0);
        assert_eq!(mean_5x5(&img, w, DVec2::new(4.0, 6.0)), 0.0);
    }
}

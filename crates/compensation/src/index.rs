//! A hash grid over points (cells' target points, element centres): the nearest within a
//! distance.

use glam::DVec3;

/// A hash grid over the lit cells' target points.
pub(crate) struct PointIndex<'a> {
    points: &'a [DVec3],
    size: f64,
    map: std::collections::HashMap<(i64, i64, i64), Vec<usize>>,
}

impl<'a> PointIndex<'a> {
    pub(crate) fn new(points: &'a [DVec3], keep: &[bool], size: f64) -> Self {
        let mut map: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = std::collections::HashMap::new();
        for (i, p) in points.iter().enumerate() {
            if keep[i] {
                map.entry(Self::key(*p, size)).or_default().push(i);
            }
        }
        PointIndex { points, size, map }
    }

    fn key(p: DVec3, size: f64) -> (i64, i64, i64) {
        ((p.x / size).floor() as i64, (p.y / size).floor() as i64, (p.z / size).floor() as i64)
    }

    /// The nearest kept point within `within` mm of `p`.
    pub(crate) fn nearest(&self, p: DVec3, within: f64) -> Option<usize> {
        self.nearest_where(p, within, |_| true)
    }

    /// The nearest kept point within `within` mm of `p` for which `accept` holds.
    pub(crate) fn nearest_where(&self, p: DVec3, within: f64, accept: impl Fn(usize) -> bool) -> Option<usize> {
        let (kx, ky, kz) = Self::key(p, self.size);
        let reach = (within / self.size).ceil() as i64;
        let mut best: Option<(f64, usize)> = None;
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    if let Some(list) = self.map.get(&(kx + dx, ky + dy, kz + dz)) {
                        for &i in list {
                            let d = (self.points[i] - p).length();
                            if d <= within && best.is_none_or(|b| d < b.0) && accept(i) {
                                best = Some((d, i));
                            }
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

//! The mirror holes: the square cells (rhombi seen along the plate's edges) where the two crossed
//! mirror layers divide the plate, indexed so that an id maps to its position and back.
//!
//! The top layer's mirrors run at -45 deg to the plate's x edge, so its mirror *normal* is
//! `e_t = (1, 1) / sqrt 2`; the bottom layer's mirrors run at +45 deg, normal `e_b = (1, -1) / sqrt 2`.
//! With `s = p . e_t` and `r = p . e_b`, hole `(a, b)` is the cell `a w <= s < (a + 1) w`,
//! `b w <= r < (b + 1) w`. A hole belongs to the plate when its centre lies on the plate
//! (about 952,000 on the 488 mm plate with w = 0.5 mm). Ids run row by row in `a`, then `b`.

use std::f64::consts::FRAC_1_SQRT_2;

use geometry::Plate;
use glam::DVec2;

/// Unit normal of the top layer's mirrors, in the plate's plane.
pub const E_TOP: DVec2 = DVec2::new(FRAC_1_SQRT_2, FRAC_1_SQRT_2);
/// Unit normal of the bottom layer's mirrors, in the plate's plane.
pub const E_BOTTOM: DVec2 = DVec2::new(FRAC_1_SQRT_2, -FRAC_1_SQRT_2);

/// The holes of one plate.
#[derive(Debug, Clone, PartialEq)]
pub struct HoleGrid {
    /// Mirror pitch `w` (mm).
    pitch: f64,
    /// Half edge lengths of the plate (mm).
    half: [f64; 2],
    /// Smallest row index `a`.
    a_min: i32,
    /// Per row: the first `b` of the row.
    row_b0: Vec<i32>,
    /// Per row: the id of the row's first hole; one extra entry holds the total.
    row_start: Vec<u32>,
}

impl HoleGrid {
    /// The holes of `plate`.
    pub fn new(plate: &Plate) -> Self {
        let w = plate.pitch_mm;
        let half = plate.half_size();
        let s_max = (half[0] + half[1]) * FRAC_1_SQRT_2;
        let a_min = (-s_max / w).floor() as i32 - 1;
        let a_max = (s_max / w).ceil() as i32 + 1;
        let mut row_b0 = Vec::new();
        let mut row_start = vec![0u32];
        let mut kept_a_min = None;
        for a in a_min..=a_max {
            let s = (a as f64 + 0.5) * w;
            // Centre (s, r) is on the plate when |x| <= hx and |y| <= hy with
            // x = (s + r)/sqrt2, y = (s - r)/sqrt2: r in [max(-sqrt2 hx - s, s - sqrt2 hy), min(sqrt2 hx - s, s + sqrt2 hy)].
            let sq = std::f64::consts::SQRT_2;
            let lo = (-sq * half[0] - s).max(s - sq * half[1]);
            let hi = (sq * half[0] - s).min(s + sq * half[1]);
            // b with (b + 0.5) w in [lo, hi].
            let b_lo = (lo / w - 0.5).ceil() as i32;
            let b_hi = (hi / w - 0.5).floor() as i32;
            if b_hi < b_lo {
                if kept_a_min.is_some() {
                    break;
                }
                continue;
            }
            kept_a_min.get_or_insert(a);
            row_b0.push(b_lo);
            let last = *row_start.last().unwrap_or(&0);
            row_start.push(last + (b_hi - b_lo + 1) as u32);
        }
        Self { pitch: w, half, a_min: kept_a_min.unwrap_or(0), row_b0, row_start }
    }

    /// Mirror pitch `w` (mm).
    pub fn pitch(&self) -> f64 {
        self.pitch
    }

    /// Half edge lengths of the plate (mm).
    pub fn half(&self) -> [f64; 2] {
        self.half
    }

    /// The first row index `a` (inclusive; [`HoleGrid::a_max`] is the last).
    pub fn a_min(&self) -> i32 {
        self.a_min
    }

    /// Number of holes.
    pub fn len(&self) -> usize {
        *self.row_start.last().unwrap_or(&0) as usize
    }

    /// Whether there are no holes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of rows (values of `a`).
    pub fn rows(&self) -> usize {
        self.row_b0.len()
    }

    /// Area of one hole (mm^2).
    pub fn hole_area(&self) -> f64 {
        self.pitch * self.pitch
    }

    /// Lattice coordinates `(a, b)` of hole `id`.
    pub fn lattice(&self, id: usize) -> (i32, i32) {
        let id = id as u32;
        let row = self.row_start.partition_point(|&s| s <= id) - 1;
        (self.a_min + row as i32, self.row_b0[row] + (id - self.row_start[row]) as i32)
    }

    /// Centre of lattice cell `(a, b)` in plate coordinates (mm).
    pub fn cell_center(&self, a: f64, b: f64) -> DVec2 {
        let s = (a + 0.5) * self.pitch;
        let r = (b + 0.5) * self.pitch;
        E_TOP * s + E_BOTTOM * r
    }

    /// Centre of hole `id` in plate coordinates (mm).
    pub fn position(&self, id: usize) -> DVec2 {
        let (a, b) = self.lattice(id);
        self.cell_center(a as f64, b as f64)
    }

    /// Continuous lattice coordinates of a plate point: hole `(a, b)` spans `[a, a+1) x [b, b+1)`.
    pub fn lattice_of(&self, p: DVec2) -> DVec2 {
        DVec2::new(p.dot(E_TOP), p.dot(E_BOTTOM)) / self.pitch
    }

    /// The hole whose cell contains the plate point `p`, if it belongs to the plate.
    pub fn id_at(&self, p: DVec2) -> Option<usize> {
        let l = self.lattice_of(p);
        self.id_of(l.x.floor() as i32, l.y.floor() as i32)
    }

    /// The id of lattice cell `(a, b)`, if it is a hole of the plate.
    pub fn id_of(&self, a: i32, b: i32) -> Option<usize> {
        let row = a.checked_sub(self.a_min)?;
        if row < 0 || row as usize >= self.rows() {
            return None;
        }
        let row = row as usize;
        let off = b - self.row_b0[row];
        let n = (self.row_start[row + 1] - self.row_start[row]) as i32;
        (0..n).contains(&off).then(|| (self.row_start[row] as i32 + off) as usize)
    }

    /// The range of `b` in row `a` (empty when the row has no hole).
    pub fn row_range(&self, a: i32) -> std::ops::Range<i32> {
        let row = a - self.a_min;
        if row < 0 || row as usize >= self.rows() {
            return 0..0;
        }
        let row = row as usize;
        let n = (self.row_start[row + 1] - self.row_start[row]) as i32;
        self.row_b0[row]..self.row_b0[row] + n
    }

    /// The last row index `a` (inclusive).
    pub fn a_max(&self) -> i32 {
        self.a_min + self.rows() as i32 - 1
    }
}

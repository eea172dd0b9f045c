//! The binary spatial mask that blocks stray light (the paper's Sec. 3.2.2): the ratio
//! `rho = Phi_s / Phi_c` per hole, its normalisation, the threshold mask (Eq. 5), the weighted
//! energy `E(lambda)` (Eq. 6) and the linear search for `lambda*`; the universal mask (uniform
//! gray) and the mask optimal for a content image; and the files to print it: a 1-bit PNG of the
//! whole plate at 600 dpi, a PDF tiled on A3 (or A4) sheets at exact scale, a cut-paper SVG, and
//! the figures people look at (`rho.png`, `energy.svg`).
//!
//! Invariants: knows nothing about devices; every file is written atomically
//! (`base::write_atomic`); lambda lives in `[0, 1]`.

mod content;
mod error;
pub mod files;
mod solve;

pub use content::{Encoding, decode_content_image, load_content_image, load_content_image_as, require_light};
pub use error::{MaskError, Result};
pub use solve::{
    LambdaSearch, Mask, MaskSolution, Normalisation, Thresholded, energy_of, normalised_ratio, solve, solve_at,
};

//! Eq. 1, 3 and 4 for every hole: how much converging and how much stray light each hole passes.
//!
//! **The accelerated evaluation.** The fluxes are smooth functions of a hole's position (a sum
//! over thousands of elements of smooth terms and of edges that fall elsewhere for each element),
//! so they are evaluated exactly at *nodes*, every `node_stride` holes along both lattice axes,
//! and interpolated bilinearly to every hole. At a node `H`, everything that depends on the
//! target's shape is answered by one small raster: the target seen from `H` through the plate
//! plane (gnomonic coordinates `(X - H)_xy / -X_z`), holding for each direction the depth of the
//! nearest target surface. Because the proxy is the mirror of the target, the same raster is the
//! proxy seen from `H` upward. Then for proxy element `P`, with `g = (H - P)_xy / P_z`:
//! - the stray ray that neither layer deflects leaves along `H - P` and hits the target iff the
//!   raster is covered at `g`; one deflected by the top layer only (its component along
//!   `e_t = (1, 1)/sqrt 2` flipped) iff covered at `R_t g = (-g_y, -g_x)`; by the bottom layer
//!   only iff covered at `R_b g = (g_y, g_x)` (the alphas of Eq. 3);
//! - `P` sees `H` (Eq. 1's visibility) iff no proxy surface is nearer to the plate along the
//!   direction `-g` by more than `occlusion_tolerance_mm` (skipped, exactly, for convex proxies).
//!
//! The converging ray from `H` reaches the mirror point of `P`, and by the symmetry its path is
//! free exactly when `P` sees `H`.
//!
//! [`compute_fluxes_brute_force`] evaluates every hole directly with ray casting against the
//! meshes (`geometry::RayCaster`) and is the reference the tests hold the fast path to.
//!
//! Holes lie in the plate's mid-plane (the plate's 5.3 mm thickness is small against the
//! distances to the objects). Eq. 1 uses the hole's solid angle `w^2 |cos| / d^2`.
//!
//! The parts: [`scene`] (the rig prepared for the computation and its settings), [`raster`] (the
//! per-node direction raster), [`nodes`] (exact evaluation at the nodes and the interpolation to
//! every hole) and [`brute`] (the ray-cast reference).

mod brute;
mod nodes;
mod raster;
mod scene;

pub use brute::{compute_fluxes_brute_force, element_hole_flux};
pub(crate) use nodes::{Elements, Nodes, gnomonic_splits, node_weights, pair_terms};
pub use nodes::{HoleFlux, compute_fluxes, flux_workload};
pub(crate) use raster::DirectionRaster;
pub use scene::{FluxConfig, Scene};

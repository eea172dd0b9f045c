//! Geometry of a shadowless projection-mapping rig: meshes in millimetres (OBJ and STL in and
//! out), the plate and its frame, where the target sits under the plate, the plane-symmetric
//! proxy to print, the checks that tell whether a placement works, ray casting against a mesh,
//! and the splitting of a surface into the small area elements the optics integrates over.
//!
//! Invariants: no optics and no devices here; every length is in millimetres and every angle in
//! radians; files are written atomically (`base::write_atomic`).

pub mod board;
pub mod camera;
mod checks;
mod error;
pub mod exact;
pub mod io;
mod mesh;
mod normals;
mod placement;
mod plate;
mod raycast;
mod sampling;
mod segments;
pub mod targets;

pub use board::{Board, BoardPose};
pub use camera::{CameraHit, Distortion, Lens, Pinhole, camera_hits, surface_map};
pub use checks::{Check, CheckConfig, MeshStats, PlacementReport, PlateReport, check_placement, visible_area_fraction};
pub use error::{GeometryError, Result};
pub use mesh::{Aabb, Mesh, Topology};
pub use normals::SmoothNormals;
pub use placement::{MAX_DISTANCE_MM, Placement, proxy_of};
pub use plate::{GLASS_REFRACTIVE_INDEX, MEASURED_MIRROR_REFLECTANCE, Plate};
pub use raycast::{Hit, RayCaster, surface_grid, surface_under};
pub use sampling::{Element, sample_surface};
pub use segments::SegmentMap;

//! Criterion benchmarks live in `benches/benches/`; this library holds the inputs they share
//! with the tests in `benches/tests/`.

use glam::{DVec2, DVec3};
use optics::{FluxConfig, GatherConfig, PlateOptics, Scene};
use simrig::{Hand, HandPose, IrRig, surface_under};

/// The touch bench's input: a 720 x 540 IR frame of the simulated paper plane with three
/// fingers touching it, 22 mm apart, the arm from -y.
pub struct ThreeFingers {
    /// Frame width (px).
    pub width: usize,
    /// Frame height (px).
    pub height: usize,
    /// A frame without the hand (seeded noise).
    pub background: Vec<u8>,
    /// The frame of the touch (seeded noise).
    pub frame: Vec<u8>,
    /// Each finger's contact, as the camera sees it (px).
    pub contacts_px: Vec<DVec2>,
}

/// Render [`ThreeFingers`] (12 x 12 plate samples; a few seconds).
pub fn three_fingers() -> ThreeFingers {
    let rig = rig::Rig::builtin("paper-plane").expect("the built-in rig");
    let placed = rig.place().expect("the built-in rig is placed");
    let flux = FluxConfig { element_mm: 8.0, ..FluxConfig::default() };
    let scene = Scene::new(rig.plate, PlateOptics::paper(&rig.plate), placed.target, &flux).expect("the scene");
    let mut ir = IrRig::new(&scene, GatherConfig { plate_samples: 12, ..Default::default() }).expect("the IR rig");
    let bg = ir.radiance(None, &()).expect("the background");
    ir.auto_exposure(&bg, 200.0);
    let c = scene.target().aabb().expect("the plane").center();
    let touch: Vec<(DVec3, DVec3)> = [-22.0, 0.0, 22.0]
        .iter()
        .map(|dx| surface_under(&scene, c.x + dx, c.y).expect("the plane under the fingers"))
        .collect();
    let hand = Hand::with_fingers(&touch, -DVec3::Y, HandPose::Touching);
    let (frame, _) = ir.frame(Some(&hand), 3, &()).expect("the frame");
    ThreeFingers {
        width: frame.width,
        height: frame.height,
        background: ir.expose(&bg, 1),
        contacts_px: frame.truth.iter().filter_map(|t| t.pixel).collect(),
        frame: frame.pixels,
    }
}

//! Bad input gives typed errors that say what to fix.

#![allow(clippy::unwrap_used)]

mod common;

use base::frame::RgbFrame;
use common::{Quad, small_model};
use geometry::{Plate, SegmentMap};
use glam::DVec3;
use optics::FluxConfig;
use render::{Compensation, Gain, Lookup, RenderError, SegmentContent, Texture, Throughput};

#[test]
fn a_frame_or_calibration_of_another_resolution_is_refused() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    let mut frame = RgbFrame::uniform(1366, 768, [0; 3]);
    let e = lookup.gather_texture(&Texture::solid([255; 3]), &mut frame).unwrap_err();
    assert!(matches!(e, RenderError::Resolution { expected_width: 160, got_width: 1366, .. }), "{e}");
    assert!(e.to_string().contains("160 x 90") && e.to_string().contains("1366 x 768"), "{e}");
    assert!(lookup.check_resolution(1920, 1080).is_err());
    assert!(matches!(model.check_resolution(1366, 768), Err(RenderError::Resolution { .. })));
}

#[test]
fn an_impossible_model_is_refused_before_any_ray_is_cast() {
    let quad = Quad::new();
    let placed = quad.placed();
    let mut model = small_model(&placed.proxy, 160, 90);
    model.lens.pinhole.cx = f64::NAN;
    let e = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap_err();
    assert!(matches!(&e, RenderError::InvalidModel { field, .. } if field == "cx"), "{e}");
    let mut model = small_model(&placed.proxy, 160, 90);
    model.lens.pinhole.position = DVec3::new(0.0, f64::INFINITY, 0.0);
    assert!(matches!(
        Lookup::build(&model, &placed, &Plate::default(), None, None),
        Err(RenderError::InvalidModel { .. })
    ));
    // A projector that looks away from the proxy lights nothing.
    let mut model = small_model(&placed.proxy, 160, 90);
    model.lens.pinhole.rotation = -model.lens.pinhole.rotation;
    let e = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap_err();
    assert!(matches!(e, RenderError::NothingLit { hits: 0, .. }), "{e}");
}

#[test]
fn content_files_that_cannot_be_read_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.png");
    let e = Texture::load(&missing).unwrap_err();
    assert!(matches!(&e, RenderError::TextureFile { path, .. } if *path == missing), "{e}");
    assert!(e.to_string().contains("missing.png"));
    let garbage = dir.path().join("garbage.png");
    std::fs::write(&garbage, b"not an image at all").unwrap();
    let e = Texture::load(&garbage).unwrap_err();
    assert!(e.to_string().contains("garbage.png") && e.to_string().contains("PNG or JPEG"), "{e}");
    // A real image reads, as sRGB.
    let astronaut = Texture::load(&fixtures::path("natural/astronaut.png")).unwrap();
    assert!(astronaut.width() > 100 && astronaut.height() > 100);
    assert!(matches!(Texture::from_srgb8(4, 4, &[0; 47]), Err(RenderError::TextureSize { bytes: 47, .. })));
}

#[test]
fn meshes_segments_and_throughputs_of_another_target_are_refused() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let plate = Plate::default();
    // A proxy that is not the target's mirror.
    let mut wrong = placed.clone();
    wrong.proxy.positions[2].z += 1.0;
    assert!(matches!(Lookup::build(&model, &wrong, &plate, None, None), Err(RenderError::Meshes { .. })));
    // A segment map of three faces for a target of two.
    let segments = SegmentMap::new(vec!["a".into()], vec![0, 0, 0]).unwrap();
    let e = Lookup::build(&model, &placed, &plate, Some(&segments), None).unwrap_err();
    assert!(matches!(e, RenderError::Segments { .. }) && e.to_string().contains("3 faces"), "{e}");
    // Contents for the wrong number of segments, or without a map.
    let segments = SegmentMap::new(vec!["a".into(), "b".into()], vec![0, 1]).unwrap();
    let lookup = Lookup::build(&model, &placed, &plate, Some(&segments), None).unwrap();
    let mut frame = lookup.frame();
    let e = lookup.gather_segments(&[SegmentContent::Off], &mut frame).unwrap_err();
    assert!(e.to_string().contains("1 contents for 2 segments (a, b)"), "{e}");
    let plain = Lookup::build(&model, &placed, &plate, None, None).unwrap();
    assert!(matches!(plain.gather_segments(&[], &mut frame), Err(RenderError::Segments { .. })));
    // A throughput computed for another rig's target.
    let flux = FluxConfig::preview();
    let (_, scene) = simrig::prepare_scene("square-50", None, &flux).unwrap();
    let other = Throughput::compute(&scene, &flux, None).unwrap();
    let e = Lookup::build(&model, &placed, &plate, None, Some(&other)).unwrap_err();
    assert!(matches!(e, RenderError::Throughput { .. }), "{e}");
    // Throughput compensation without a throughput; a quantile out of range.
    let mut plain = plain;
    let e = plain.set_gain(Gain { compensation: Compensation::ProjectorAndPlate, ..Gain::default() }).unwrap_err();
    assert!(e.to_string().contains("Throughput::compute"), "{e}");
    assert!(plain.set_gain(Gain { compensation: Compensation::None, reference_quantile: 1.5, headroom: 0.0 }).is_err());
    for headroom in [1.0, -0.1, f64::NAN] {
        let e =
            plain.set_gain(Gain { compensation: Compensation::None, reference_quantile: 0.0, headroom }).unwrap_err();
        assert!(e.to_string().contains("headroom"), "{e}");
    }
}

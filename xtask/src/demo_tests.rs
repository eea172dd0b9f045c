//! The ear study's scoring of shadowless-touch's reports, on a made-up study and output.

use super::*;

/// Two touches (frames 0000-0001 and 0004-0005), each followed by a hover (0002-0003, 0006-0007).
fn study() -> Study {
    Study::from_ir(&ir_with(serde_json::json!({
        "segment": "ears",
        "apart_mm": 15.0,
        "hover_mm": 10.0,
        "touches": [
            {"frames": ["0000.png", "0001.png"], "hover_frames": ["0002.png", "0003.png"],
             "truth": [{"target_mm": [0.0, 0.0, -300.0]}]},
            {"frames": ["0004.png", "0005.png"], "hover_frames": ["0006.png", "0007.png"],
             "truth": [{"target_mm": [50.0, 0.0, -300.0]}]}
        ]
    })))
    .unwrap()
}

/// An ir.json with this `segment_touch` (the rest as the ir experiment writes it).
fn ir_with(segment_touch: serde_json::Value) -> reports::IrReport {
    let truth = |p: [f64; 3]| serde_json::json!({"target_mm": p, "proxy_mm": [p[0], p[1], -p[2]], "pixel": null, "touching": true});
    let mut seg = segment_touch;
    for t in seg["touches"].as_array_mut().into_iter().flatten() {
        let p: Vec<f64> = t["truth"][0]["target_mm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        t["truth"] = serde_json::json!([truth([p[0], p[1], p[2]])]);
        t["touch"] = serde_json::json!(0);
        t["clearance_mm"] = serde_json::json!(5.0);
        t["hover_clearance_mm"] = serde_json::json!(5.0);
    }
    seg["frames"] = serde_json::json!("ir-segment");
    seg["hold_frames"] = serde_json::json!(2);
    serde_json::from_value(serde_json::json!({
        "segment_touch": seg,
        "camera": {"width": 720, "height": 540, "exposure_dn_per_radiance": 1.0, "electrons_per_dn": 10.0,
                   "read_noise_dn": 1.0, "position_mm": [0.0, 0.0, 100.0], "from_rig_file": true},
        "leds": 120, "materials": {}, "gather": {}, "rig": "test", "frames": [], "background": "ir-background.png",
        "arm_from": [0.0, -1.0], "touch_over_hover_sharpness": [null, null], "seconds_per_frame": 1.0, "seed": 1
    }))
    .unwrap()
}

fn down(frame: &str, mm: [f64; 3], segment: &str) -> reports::TouchEvent {
    reports::TouchEvent {
        frame: format!("out/ir-segment/{frame}"),
        phase: reports::TouchPhase::Down,
        id: 1,
        pixel: [10.0, 20.0],
        surface_mm: Some(mm),
        segment: Some(segment.into()),
    }
}

#[test]
fn sorts_reports_into_found_near_false_and_hovers() {
    let study = study();
    let unplaced = reports::TouchEvent {
        frame: "out/ir-segment/0005.png".into(),
        id: 2,
        surface_mm: None,
        segment: None,
        ..down("0005.png", [0.0; 3], "")
    };
    let moved = reports::TouchEvent { phase: reports::TouchPhase::Move, ..unplaced.clone() };
    let events = [
        down("0000.png", [3.0, 4.0, -300.0], "ears"),   // touch 1, 5 mm off: found
        down("0001.png", [1.0, 0.0, -300.0], "ears"),   // touch 1 again: the first one stays
        down("0004.png", [60.0, 0.0, -300.0], "body"),  // touch 2, 10 mm off: near, misnamed
        down("0006.png", [52.0, 0.0, -300.0], "ears"),  // hover 2 taken for a touch
        down("0002.png", [200.0, 0.0, -300.0], "ears"), // in hover 1's frames, far: false
        down("0009.png", [0.0, 0.0, -300.0], "ears"),   // while nothing touches: false
        unplaced,                                       // in touch 2's frames, not placed
        moved,                                          // not a Down
    ];
    let score = score_reports(&study, &events);
    assert_eq!(score.found.len(), 2);
    let (d, segment) = score.found[0].as_ref().unwrap();
    assert!((d - 5.0).abs() < 1e-9 && segment == "ears", "{d} {segment}");
    assert!(score.found[1].is_none());
    assert_eq!(score.near.len(), 2, "{:?}", score.near);
    assert!(score.near[0].starts_with("touch 2: ") && score.near[0].ends_with("[10.0 mm from the touched point]"));
    assert!(score.near[1].ends_with("[not placed on the surface]"));
    assert_eq!(score.misnamed.len(), 1);
    assert_eq!(score.false_touches.len(), 2);
    assert_eq!(score.hovers.len(), 1);
    assert_eq!(score.hovers[0].0, 1);
    assert!(judge(&study, &score).unwrap_err().to_string().starts_with("shadowless-touch reported 2 touch(es)"));
}

#[test]
fn fails_when_nothing_is_found() {
    let study = study();
    let score = score_reports(&study, &[]);
    assert!(judge(&study, &score).unwrap_err().to_string().starts_with("no touch on the bunny's ears was found"));
    let fine = score_reports(&study, &[down("0000.png", [0.0, 0.0, -300.0], "ears")]);
    judge(&study, &fine).unwrap();
}

#[test]
fn refuses_a_study_without_touches() {
    let ir = ir_with(serde_json::json!({"segment": "ears", "touches": [], "apart_mm": 15.0, "hover_mm": 10.0}));
    let err = Study::from_ir(&ir).err().unwrap().to_string();
    assert_eq!(err, "ir.json: segment_touch.touches is empty");
    // A report of another shape is refused, naming the field.
    let bad: Result<reports::IrReport, _> = serde_json::from_value(serde_json::json!({"segment_touch": null}));
    assert!(bad.unwrap_err().to_string().contains("camera"));
}

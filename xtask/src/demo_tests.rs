//! The ear study's scoring of shadowless-touch's reports, on a made-up study and output.

use super::*;

/// Two touches (frames 0000-0001 and 0004-0005), each followed by a hover (0002-0003, 0006-0007).
fn study() -> Study {
    let ir = serde_json::json!({"segment_touch": {
        "segment": "ears",
        "apart_mm": 15.0,
        "hover_mm": 10.0,
        "touches": [
            {"frames": ["0000.png", "0001.png"], "hover_frames": ["0002.png", "0003.png"],
             "truth": [{"target_mm": [0.0, 0.0, -300.0]}]},
            {"frames": ["0004.png", "0005.png"], "hover_frames": ["0006.png", "0007.png"],
             "truth": [{"target_mm": [50.0, 0.0, -300.0]}]}
        ]
    }});
    Study::from_ir(&ir).unwrap()
}

fn down(frame: &str, mm: &str, segment: &str) -> String {
    format!("out/ir-segment/{frame}: Down id 1 at (10.0, 20.0) px -> ({mm}) mm, segment {segment}")
}

#[test]
fn sorts_reports_into_found_near_false_and_hovers() {
    let study = study();
    let stdout = [
        down("0000.png", "3.0, 4.0, -300.0", "ears"),   // touch 1, 5 mm off: found
        down("0001.png", "1.0, 0.0, -300.0", "ears"),   // touch 1 again: the first one stays
        down("0004.png", "60.0, 0.0, -300.0", "body"),  // touch 2, 10 mm off: near, misnamed
        down("0006.png", "52.0, 0.0, -300.0", "ears"),  // hover 2 taken for a touch
        down("0002.png", "200.0, 0.0, -300.0", "ears"), // in hover 1's frames, far: false
        down("0009.png", "0.0, 0.0, -300.0", "ears"),   // while nothing touches: false
        "out/ir-segment/0005.png: Down id 2 at (1.0, 2.0) px -> none".to_string(), // unplaced
        "out/ir-segment/0005.png: Move id 2 at (1.0, 2.0) px".to_string(), // not a Down
    ]
    .join("\n");
    let score = score_reports(&study, &stdout);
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
    let score = score_reports(&study, "");
    assert!(judge(&study, &score).unwrap_err().to_string().starts_with("no touch on the bunny's ears was found"));
    let fine = score_reports(&study, &down("0000.png", "0.0, 0.0, -300.0", "ears"));
    judge(&study, &fine).unwrap();
}

#[test]
fn refuses_a_study_without_touches() {
    let ir =
        serde_json::json!({"segment_touch": {"segment": "ears", "touches": [], "apart_mm": 15.0, "hover_mm": 10.0}});
    let err = Study::from_ir(&ir).err().unwrap().to_string();
    assert_eq!(err, "ir.json: segment_touch.touches is empty or missing");
}

//! The touch detector on the touch bench's frame: three fingers on the simulated paper plane,
//! 22 mm apart, are three touches, each at its own finger.

#![allow(clippy::unwrap_used)]

use touch::{Detector, DetectorConfig, Frame};

#[test]
fn three_fingers_side_by_side_are_three_touches_each_at_its_finger() {
    let t = shadowless_benches::three_fingers();
    assert_eq!(t.contacts_px.len(), 3, "the camera sees all three contacts");
    let (w, h) = (t.width, t.height);
    let mut det =
        Detector::new(DetectorConfig::default(), w, h, Some(Frame { width: w, height: h, pixels: &t.background }))
            .unwrap();
    let blobs = det.detect(Frame { width: w, height: h, pixels: &t.frame }, "three fingers").unwrap();
    assert_eq!(blobs.len(), 3, "{blobs:?}");
    // The fingers are some 50 px apart in the frame; each blob lies within 25 px of its own
    // contact (the edge sits past the contact, away from the arm: about 16 px on this rig).
    for c in &t.contacts_px {
        let near: Vec<_> = blobs.iter().filter(|b| (b.centroid - *c).length() < 25.0).collect();
        assert_eq!(near.len(), 1, "contact {c:?}: {blobs:?}");
    }
}

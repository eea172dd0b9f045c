//! A map point's class from its cameras' predictions, and the worst of two renders.

use reports::{CameraMargin, TouchClass};

/// The class of a point from its cameras' predictions (`margins`, one a camera that sees it
/// or the surface around it): where no camera sees the contact and none finds the touch, it
/// is not seen; a hover is taken where the detector finds a blob on some camera's hover frame,
/// noise-free or noisy; a touch makes a second touch where it is found and some camera's touch
/// frame (either kind) also has a blob beyond a finger's reach; a camera finds the touch where
/// its noise-free frame has a blob within reach and so do at least half of its noisy frames
/// ([`found_by`]); a touch passes where it is found without the others; where a camera finds
/// it noise-free only, the edge is noisy; where none finds it, the contact is too dim where
/// every camera that sees it sees it under the detector's floor, else it has no edge.
pub(crate) fn class_of(margins: &[CameraMargin]) -> TouchClass {
    let found = margins.iter().any(found_by);
    let seeing = || margins.iter().filter(|m| m.sees_contact);
    if !found && seeing().next().is_none() {
        TouchClass::NotSeen
    } else if margins.iter().any(|m| m.hover_blobs > 0 || m.hover_noisy > 0) {
        TouchClass::HoverTaken
    } else if found && margins.iter().any(|m| m.touch_far_blobs > 0 || m.second_noisy > 0) {
        TouchClass::SecondTouch
    } else if found {
        TouchClass::Touchable
    } else if margins.iter().any(|m| m.touch_blobs > 0) {
        TouchClass::NoisyEdge
    } else if seeing().all(|m| m.dim) {
        TouchClass::TooDim
    } else {
        TouchClass::NoEdge
    }
}

/// The worse of one camera's predictions at a point from two renders: the weaker touch, the
/// more blobs beside it and on the hover, the fewer noisy frames that find the touch and the
/// more that show a blob beside it or on the hover. A camera that sees the point in one render
/// sees it in the other (the geometry is the same); where one render has none, so has this.
pub(crate) fn worst_of(a: Option<CameraMargin>, b: Option<CameraMargin>) -> Option<CameraMargin> {
    let (a, b) = (a?, b?);
    Some(CameraMargin {
        camera: a.camera,
        touch: a.touch.min(b.touch),
        hover: a.hover.max(b.hover),
        touch_blobs: a.touch_blobs.min(b.touch_blobs),
        hover_blobs: a.hover_blobs.max(b.hover_blobs),
        touch_far_blobs: a.touch_far_blobs.max(b.touch_far_blobs),
        dim: a.dim || b.dim,
        sees_contact: a.sees_contact && b.sees_contact,
        noisy_frames: a.noisy_frames.max(b.noisy_frames),
        touch_found_noisy: a.touch_found_noisy.min(b.touch_found_noisy),
        hover_noisy: a.hover_noisy.max(b.hover_noisy),
        second_noisy: a.second_noisy.max(b.second_noisy),
    })
}

/// Whether camera `m` finds the touch: a blob within a finger's reach of the contact on its
/// noise-free frame and in at least half of its noisy ones (the tracker needs the blob in
/// frames in a row; in maps without noisy frames, the noise-free one alone).
pub(crate) fn found_by(m: &CameraMargin) -> bool {
    m.touch_blobs > 0 && 2 * m.touch_found_noisy >= m.noisy_frames
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(touch_blobs: usize, hover_blobs: usize, dim: bool) -> CameraMargin {
        CameraMargin {
            camera: 0,
            touch: 0.0,
            hover: 0.0,
            touch_blobs,
            hover_blobs,
            touch_far_blobs: 0,
            dim,
            sees_contact: true,
            noisy_frames: 0,
            touch_found_noisy: 0,
            hover_noisy: 0,
            second_noisy: 0,
        }
    }

    #[test]
    fn a_camera_that_does_not_see_the_contact_still_spoils_it_with_its_blobs() {
        let blind = |hover_blobs, touch_far_blobs| CameraMargin {
            sees_contact: false,
            hover_blobs,
            touch_far_blobs,
            ..m(0, 0, false)
        };
        // Alone, and clean, it does not see the point.
        assert_eq!(class_of(&[blind(0, 0)]), TouchClass::NotSeen);
        assert_eq!(class_of(&[blind(1, 0)]), TouchClass::NotSeen);
        // Beside a camera that finds the touch, its blobs around the contact count.
        assert_eq!(class_of(&[m(1, 0, false), blind(0, 0)]), TouchClass::Touchable);
        assert_eq!(class_of(&[m(1, 0, false), blind(1, 0)]), TouchClass::HoverTaken);
        assert_eq!(class_of(&[m(1, 0, false), blind(0, 1)]), TouchClass::SecondTouch);
        // Its darkness at a contact it does not see says nothing.
        assert_eq!(class_of(&[m(0, 0, true), blind(0, 0)]), TouchClass::TooDim);
    }

    #[test]
    fn the_worst_of_two_renders_counts() {
        let a = CameraMargin { touch: 1.4, noisy_frames: 6, touch_found_noisy: 6, ..m(1, 0, false) };
        let b = CameraMargin { touch: 1.1, touch_found_noisy: 2, hover_noisy: 1, ..a };
        let w = worst_of(Some(a), Some(b)).unwrap();
        assert_eq!((w.touch, w.touch_found_noisy, w.hover_noisy), (1.1, 2, 1));
        assert_eq!(class_of(&[a]), TouchClass::Touchable);
        assert_eq!(class_of(&[w]), TouchClass::HoverTaken);
        // A render that finds no blob at all takes the touch away.
        let lost = worst_of(Some(a), Some(CameraMargin { touch_blobs: 0, ..a })).unwrap();
        assert_eq!(class_of(&[lost]), TouchClass::NoEdge);
        assert!(worst_of(Some(a), None).is_none());
    }

    #[test]
    fn noisy_frames_take_a_touch_found_in_too_few_and_see_blobs_the_noise_free_frame_lacks() {
        let noisy = |found: usize, hover: usize, second: usize| CameraMargin {
            noisy_frames: 6,
            touch_found_noisy: found,
            hover_noisy: hover,
            second_noisy: second,
            ..m(1, 0, false)
        };
        assert_eq!(class_of(&[noisy(6, 0, 0)]), TouchClass::Touchable);
        assert_eq!(class_of(&[noisy(3, 0, 0)]), TouchClass::Touchable);
        // Found noise-free, but in fewer than half of the noisy frames.
        assert_eq!(class_of(&[noisy(2, 0, 0)]), TouchClass::NoisyEdge);
        // Another camera that finds it reliably makes the point touchable.
        assert_eq!(class_of(&[noisy(2, 0, 0), noisy(5, 0, 0)]), TouchClass::Touchable);
        // One noisy hover frame with a blob, or one noisy touch frame with a second blob.
        assert_eq!(class_of(&[noisy(6, 1, 0)]), TouchClass::HoverTaken);
        assert_eq!(class_of(&[noisy(6, 0, 1)]), TouchClass::SecondTouch);
        // A second blob where the touch is not found reliably: the touch fails first.
        assert_eq!(class_of(&[noisy(1, 0, 3)]), TouchClass::NoisyEdge);
        // Noise-free blobs are needed too: noisy finds alone are not a touch.
        let lucky = CameraMargin { touch_blobs: 0, ..noisy(6, 0, 0) };
        assert_eq!(class_of(&[lucky]), TouchClass::NoEdge);
    }

    #[test]
    fn a_point_is_touchable_only_where_a_touch_gives_a_blob_and_no_hover_does() {
        assert_eq!(class_of(&[m(1, 0, false)]), TouchClass::Touchable);
        // One camera's hover blob spoils it: fused, that camera reports the hover.
        assert_eq!(class_of(&[m(1, 0, false), m(0, 1, false)]), TouchClass::HoverTaken);
        assert_eq!(class_of(&[m(0, 0, false), m(0, 0, true)]), TouchClass::NoEdge);
        assert_eq!(class_of(&[m(0, 0, true), m(0, 0, true)]), TouchClass::TooDim);
        // A dim contact whose edge is found anyway (the blob lies beside it) is touchable.
        assert_eq!(class_of(&[m(2, 0, true)]), TouchClass::Touchable);
        assert_eq!(class_of(&[]), TouchClass::NotSeen);
        // A touch that one camera also reports beside the contact gives a false touch, even
        // where another camera finds it cleanly; a hover taken is worse still.
        let second = CameraMargin { touch_far_blobs: 1, ..m(1, 0, false) };
        assert_eq!(class_of(&[m(1, 0, false), second]), TouchClass::SecondTouch);
        assert_eq!(class_of(&[second, m(0, 1, false)]), TouchClass::HoverTaken);
        // Far blobs without the touch found: the touch fails first.
        let far_only = CameraMargin { touch_far_blobs: 1, ..m(0, 0, false) };
        assert_eq!(class_of(&[far_only]), TouchClass::NoEdge);
    }
}

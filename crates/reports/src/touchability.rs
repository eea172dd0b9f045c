//! What `shadowless touchability` writes: the touch map of a rig (`touchability.json`).

use serde::{Deserialize, Serialize};

/// What a touch at a point of the target comes to, as the map predicts it: the worst first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TouchClass {
    /// The plate does not see the surface (it faces away, or another part of the target is
    /// in the way): no image of a touch there reaches the proxy.
    HiddenFromPlate,
    /// No hand pose reaches the point without entering the target or touching its other parts.
    NoHandPose,
    /// No IR camera sees the point's mirror on the proxy.
    NotSeen,
    /// No camera's detector finds the touch, and every camera that sees the contact sees it
    /// darker than the detector works on.
    TooDim,
    /// A camera's detector finds a blob on a 10 mm hover over the point (it would take the
    /// hover for a touch).
    HoverTaken,
    /// A camera's detector finds the touch and also a second blob beyond a finger's reach of
    /// the contact, where the rest of the hand meets or shadows the surface (it would report a
    /// false touch beside the true one).
    SecondTouch,
    /// Seen, but no camera's detector finds the touch.
    NoEdge,
    /// A camera's detector finds the touch on the noise-free frame, but no camera's finds it in
    /// at least half of its frames with camera noise: an edge just over the threshold, that
    /// noise breaks up or hides.
    NoisyEdge,
    /// Some camera's detector finds the touch (on the noise-free frame and in at least half of
    /// the noisy ones), and none finds the hover or a second touch on any frame.
    Touchable,
}

impl TouchClass {
    /// Every class, in order.
    pub const ALL: [TouchClass; 9] = [
        TouchClass::HiddenFromPlate,
        TouchClass::NoHandPose,
        TouchClass::NotSeen,
        TouchClass::TooDim,
        TouchClass::HoverTaken,
        TouchClass::SecondTouch,
        TouchClass::NoEdge,
        TouchClass::NoisyEdge,
        TouchClass::Touchable,
    ];

    /// Its name as written in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            TouchClass::HiddenFromPlate => "hidden_from_plate",
            TouchClass::NoHandPose => "no_hand_pose",
            TouchClass::NotSeen => "not_seen",
            TouchClass::TooDim => "too_dim",
            TouchClass::HoverTaken => "hover_taken",
            TouchClass::SecondTouch => "second_touch",
            TouchClass::NoEdge => "no_edge",
            TouchClass::NoisyEdge => "noisy_edge",
            TouchClass::Touchable => "touchable",
        }
    }
}

/// One camera's prediction at a point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraMargin {
    /// The camera (index in the rig's `[[ir_camera]]`, 0 the first or the default).
    pub camera: usize,
    /// The touch's strongest edge near the contact, in units of the detector's threshold
    /// there (noise-free frame; above 1 the detector marks it).
    pub touch: f64,
    /// The same for a 10 mm hover over the point.
    pub hover: f64,
    /// Blobs the whole detector (morphology, shape tests) finds on the touch's noise-free frame
    /// within a finger's reach of the contact.
    pub touch_blobs: usize,
    /// Blobs it finds on the hover's, anywhere within the map's far look (tens of mm around
    /// the point: a hover taken for a touch there).
    pub hover_blobs: usize,
    /// Blobs it finds on the touch's frame beyond a finger's reach of the contact, within the
    /// far look: false touches beside the true one (0 in maps written before it was counted).
    #[serde(default)]
    pub touch_far_blobs: usize,
    /// The background at the contact is darker than the detector's floor (`min_background`;
    /// false where the camera does not see the contact).
    pub dim: bool,
    /// The camera sees the contact's mirror on the proxy. A camera that does not still sees
    /// the surface around it, where a hand's shadow can make a blob (true in maps written
    /// before such cameras were counted).
    #[serde(default = "sees")]
    pub sees_contact: bool,
    /// Frames of each hand with the camera's shot and read noise (seeded) the detector also ran
    /// on, besides the noise-free one (0 in maps written before they were drawn).
    #[serde(default)]
    pub noisy_frames: usize,
    /// Of the touch's noisy frames, those with a blob within a finger's reach of the contact.
    #[serde(default)]
    pub touch_found_noisy: usize,
    /// Of the hover's noisy frames, those with a blob within the far look.
    #[serde(default)]
    pub hover_noisy: usize,
    /// Of the touch's noisy frames, those with a blob beyond a finger's reach, within the far
    /// look.
    #[serde(default)]
    pub second_noisy: usize,
}

/// The default of [`TouchabilityReport::renders`]: maps written before rendered once.
fn one() -> usize {
    1
}

/// The default of [`CameraMargin::sees_contact`]: maps written before it held only the cameras
/// that see the contact.
fn sees() -> bool {
    true
}

/// A point of the map: a node of the grid over the surface the plate sees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchPoint {
    /// On the target (mm).
    pub at_mm: [f64; 3],
    /// The target's face there.
    pub face: u32,
    /// Its segment, with a segment map.
    pub segment: Option<String>,
    /// What a touch there comes to.
    pub class: TouchClass,
    /// Per camera that sees it or the surface within the map's far look around it: its margins
    /// and blobs.
    pub cameras: Vec<CameraMargin>,
    /// The surface it stands for (mm^2): its grid cell across the plate over the cosine of the
    /// surface's tilt to the plate (at most 5 cells).
    pub area_mm2: f64,
}

/// One segment's area by class: each map point stands for the surface of its grid cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentTouchability {
    /// The segment's name (`target` without a segment map).
    pub segment: String,
    /// Its whole area (mm^2).
    pub area_mm2: f64,
    /// The part the plate sees (mm^2): the map points' areas.
    pub seen_by_plate_mm2: f64,
    /// The touchable part (mm^2).
    pub touchable_mm2: f64,
    /// `touchable_mm2 / seen_by_plate_mm2` (NaN, written null, where the plate sees none).
    #[serde(deserialize_with = "crate::nan_if_null")]
    pub touchable_fraction: f64,
    /// Area by class (mm^2), every class listed (`hidden_from_plate` 0: the map's points are
    /// what the plate sees; `area_mm2 - seen_by_plate_mm2` is, roughly, the hidden part).
    pub by_class: Vec<(TouchClass, f64)>,
    /// Map points on it.
    pub points: usize,
}

/// One touch-eval frame set against the map's prediction at the same point and hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchabilityCheck {
    /// The contact (mm).
    pub at_mm: [f64; 3],
    /// Its segment, with a segment map.
    pub segment: Option<String>,
    /// The map's prediction there: some camera's detector finds the touch.
    pub predicted_edge: bool,
    /// The map's prediction there: some camera's detector finds a blob on the hover.
    pub predicted_hover: bool,
    /// The touch's best margin over the cameras.
    pub touch_margin: f64,
    /// The hover's worst margin over the cameras.
    pub hover_margin: f64,
    /// The detector found the touch on the simulated frame (camera noise on).
    pub found: bool,
    /// The detector reported anything on the hover's frame.
    pub hover_reported: bool,
    /// The map's prediction there: some camera's detector finds a second blob on the touch's
    /// frame beyond a finger's reach of the contact (false in checks written before).
    #[serde(default)]
    pub predicted_second: bool,
    /// The detector found the touch and reported another touch besides it on the touch's
    /// frame (anywhere in it; false in checks written before).
    #[serde(default)]
    pub second_reported: bool,
}

/// How well the map's predictions agree with touch-eval's frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchabilityAgreement {
    /// Touches predicted with an edge and found.
    pub edge_found: usize,
    /// Touches predicted with an edge and not found.
    pub edge_missed: usize,
    /// Touches predicted without an edge and found.
    pub no_edge_found: usize,
    /// Touches predicted without an edge and not found.
    pub no_edge_missed: usize,
    /// Hovers predicted taken and reported.
    pub hover_predicted_reported: usize,
    /// Hovers predicted taken and not reported.
    pub hover_predicted_clean: usize,
    /// Hovers predicted clean and reported (by a blob anywhere in the frame; the map looks
    /// within its far look of the point).
    pub hover_clean_reported: usize,
    /// Hovers predicted clean and not reported.
    pub hover_clean_clean: usize,
    /// Touches predicted to make a second blob, and a second touch reported.
    #[serde(default)]
    pub second_predicted_reported: usize,
    /// Touches predicted to make a second blob, and none reported.
    #[serde(default)]
    pub second_predicted_clean: usize,
    /// Touches predicted without a second blob, and a second touch reported.
    #[serde(default)]
    pub second_clean_reported: usize,
    /// Touches predicted without a second blob, and none reported.
    #[serde(default)]
    pub second_clean_clean: usize,
    /// Touch and hover predictions that agree, over all of them (the second blobs not
    /// counted, so that the figure compares with maps checked before they were predicted).
    pub agreement: f64,
}

/// `touchability.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TouchabilityReport {
    /// The rig's name.
    pub rig: String,
    /// The map's grid step over the surface (mm).
    pub step_mm: f64,
    /// The IR cameras (positions, mm).
    pub cameras: Vec<[f64; 3]>,
    /// IR LEDs.
    pub leds: usize,
    /// Per segment.
    pub segments: Vec<SegmentTouchability>,
    /// Every map point.
    pub points: Vec<TouchPoint>,
    /// The prediction against touch-eval's simulated frames at its own points (empty when not
    /// asked for).
    pub check: Vec<TouchabilityCheck>,
    /// The agreement over `check` (none without it).
    pub agreement: Option<TouchabilityAgreement>,
    /// The seed of the check's camera noise and of the plate integration.
    pub seed: u64,
    /// Frames with camera noise per hand and camera besides the noise-free one (0 in maps
    /// written before they were drawn).
    #[serde(default)]
    pub noisy_frames: usize,
    /// Renders of each camera's frames, each with its own jitter of the plate's samples; per
    /// camera the worst counts (1 in maps written before).
    #[serde(default = "one")]
    pub renders: usize,
    /// The simulated IR cameras' sensor, `[electrons per DN, read noise DN]`, where the map was
    /// made for one other than the paper's camera (`None`: the paper's, and maps written before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<[f64; 2]>,
    /// Seconds the map took (the check excluded).
    pub map_seconds: f64,
}

/// A camera candidate of the placement search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacementCandidate {
    /// Where it stands (mm).
    pub position_mm: [f64; 3],
    /// What it looks at (mm).
    pub look_at_mm: [f64; 3],
}

/// One placement the search scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacementTried {
    /// The camera candidates it uses (indices into `cameras`).
    pub cameras: Vec<usize>,
    /// The LED option (index into `led_options`).
    pub leds: usize,
    /// Per segment, the touchable share of what the plate sees.
    pub touchable_fraction: Vec<f64>,
    /// The least of them (the score, first).
    pub least: f64,
    /// Their mean (the score, second).
    pub mean: f64,
}

/// `placement.json`: what `shadowless touchability --optimise` tried and found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacementReport {
    /// The rig searched from.
    pub rig: String,
    /// The name of the rig found (its file: `rig.toml`).
    pub found: String,
    /// At most this many IR cameras.
    pub max_cameras: usize,
    /// The camera candidates.
    pub cameras: Vec<PlacementCandidate>,
    /// Candidates dropped by the mounting limits, and why.
    pub cameras_dropped: Vec<String>,
    /// The LED options: name and number of LEDs.
    pub led_options: Vec<(String, usize)>,
    /// Every placement scored.
    pub tried: Vec<PlacementTried>,
    /// The one chosen (index into `tried`).
    pub chosen: usize,
    /// The segments, in the order of the fractions.
    pub segments: Vec<String>,
    /// Per segment: the share of what the plate sees that some candidate camera, under some
    /// LED option, makes touchable. What lies outside it no placement tried reaches.
    pub touchable_by_some_candidate: Vec<(String, f64)>,
    /// Seconds the search took.
    pub seconds: f64,
}

//! The cut-paper SVG parsed back: its size is the plate's, its black shapes lie on the cells
//! where most holes are covered and nowhere else, and it says how many cells it blackened.

#![allow(clippy::unwrap_used)]

use std::collections::HashMap;

use geometry::Plate;
use mask::Mask;
use mask::files::{PrintConfig, write_cut_svg};

/// An element of the SVG: its name, its attributes, and the `fill` of the group it lies in.
#[derive(Debug)]
struct Element {
    name: String,
    attrs: HashMap<String, String>,
    group_fill: Option<String>,
}

impl Element {
    fn num(&self, key: &str) -> f64 {
        let v = &self.attrs[key];
        v.trim_end_matches("mm").parse().unwrap_or_else(|_| panic!("{key}={v:?} is not a number"))
    }
}

/// A small XML reader, enough for the flat SVG the crate writes: tags with quoted attributes,
/// groups, self-closing elements; text (the title) skipped.
fn parse(svg: &str) -> Vec<Element> {
    let mut out = Vec::new();
    let mut groups: Vec<Option<String>> = Vec::new();
    for piece in svg.split('<').skip(1) {
        let tag = &piece[..piece.find('>').expect("every tag is closed")];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            if name.trim() == "g" {
                groups.pop().expect("a </g> closes an open <g>");
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let (name, mut rest) = tag.split_once(char::is_whitespace).unwrap_or((tag, ""));
        let mut attrs = HashMap::new();
        while let Some((key, after)) = rest.split_once('=') {
            let after = after.trim_start().strip_prefix('"').expect("attribute values are quoted");
            let (value, tail) = after.split_once('"').expect("attribute values end");
            attrs.insert(key.trim().to_owned(), value.to_owned());
            rest = tail;
        }
        let group_fill = groups.last().cloned().flatten();
        if name == "g" && !self_closing {
            groups.push(attrs.get("fill").cloned());
        }
        out.push(Element { name: name.to_owned(), attrs, group_fill });
    }
    assert!(groups.is_empty(), "every <g> is closed");
    out
}

/// An axis-aligned rectangle in the SVG's frame (mm, x right from the plate's `-x` edge, y down
/// from its `+y` edge).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x && x < self.x + self.w && y >= self.y && y < self.y + self.h
    }
}

#[test]
fn the_cut_svg_is_the_plate_at_true_size_with_black_cells_where_most_holes_are_covered() {
    // A 65 x 40 mm plate in 10 mm cells: 7 columns (the last 5 mm wide) by 4 rows. The pattern
    // is given in the SVG's frame; a plate point (x, y) is at (x + 32.5, 20 - y) there.
    let plate = Plate { size_mm: [65.0, 40.0], ..Plate::default() };
    let holes = optics::HoleGrid::new(&plate);
    let to_svg = |p: glam::DVec2| (p.x + 32.5, 20.0 - p.y);
    let covered_regions = [
        Rect { x: 0.0, y: 0.0, w: 20.0, h: 10.0 }, // two whole cells side by side: (0, 0), (1, 0)
        Rect { x: 40.0, y: 30.0, w: 10.0, h: 10.0 }, // the whole cell (4, 3), on the bottom edge
        Rect { x: 30.0, y: 10.0, w: 7.0, h: 10.0 }, // 70 % of cell (3, 1): black
        Rect { x: 50.0, y: 20.0, w: 3.0, h: 10.0 }, // 30 % of cell (5, 2): left open
        Rect { x: 60.0, y: 0.0, w: 5.0, h: 10.0 }, // the whole narrow cell (6, 0), on the right edge
    ];
    // The cells that must come out black, clipped to the plate.
    let black_cells = [(0, 0), (1, 0), (4, 3), (3, 1), (6, 0)];
    let black_area: Vec<Rect> = black_cells
        .iter()
        .map(|&(cx, cy)| {
            let (x, y) = (10.0 * cx as f64, 10.0 * cy as f64);
            Rect { x, y, w: (65.0 - x).min(10.0), h: (40.0 - y).min(10.0) }
        })
        .collect();
    let mut m = Mask::open(holes.len());
    for id in 0..holes.len() {
        let (x, y) = to_svg(holes.position(id));
        m.set(id, covered_regions.iter().any(|r| r.contains(x, y)));
    }
    assert!(m.count() > 1000, "{} covered holes", m.count());

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.svg");
    let cfg = PrintConfig { cut_cell_mm: 10.0, ..PrintConfig::default() };
    let count = write_cut_svg(&path, &holes, &m, &cfg).unwrap();
    let elements = parse(&std::fs::read_to_string(&path).unwrap());

    // The document is the plate at true size, 1 user unit = 1 mm.
    let svg = elements.iter().find(|e| e.name == "svg").unwrap();
    assert_eq!((svg.attrs["width"].as_str(), svg.attrs["height"].as_str()), ("65mm", "40mm"));
    assert_eq!((svg.num("width"), svg.num("height")), (65.0, 40.0));
    let view: Vec<f64> = svg.attrs["viewBox"].split_whitespace().map(|v| v.parse().unwrap()).collect();
    assert_eq!(view, [0.0, 0.0, 65.0, 40.0]);

    let rects: Vec<(&Element, Rect)> = elements
        .iter()
        .filter(|e| e.name == "rect")
        .map(|e| (e, Rect { x: e.num("x"), y: e.num("y"), w: e.num("width"), h: e.num("height") }))
        .collect();
    // One outline of the whole plate, not filled.
    let outlines: Vec<&Rect> =
        rects.iter().filter(|(e, _)| e.attrs.get("fill").map(String::as_str) == Some("none")).map(|(_, r)| r).collect();
    assert_eq!(outlines, [&Rect { x: 0.0, y: 0.0, w: 65.0, h: 40.0 }]);
    // The shapes to cut: black, inside the plate, not overlapping.
    let shapes: Vec<Rect> =
        rects.iter().filter(|(e, _)| e.group_fill.as_deref() == Some("black")).map(|(_, r)| *r).collect();
    assert_eq!(shapes.len() + 1, rects.len(), "every rectangle but the outline is a shape to cut");
    for s in &shapes {
        assert!(s.x >= 0.0 && s.y >= 0.0 && s.x + s.w <= 65.0 + 1e-9 && s.y + s.h <= 40.0 + 1e-9, "{s:?}");
    }
    let shape_area: f64 = shapes.iter().map(|s| s.w * s.h).sum();
    let expected_area: f64 = black_area.iter().map(|r| r.w * r.h).sum();
    assert!((shape_area - expected_area).abs() < 1e-6, "{shape_area} vs {expected_area} mm^2");

    // Sampled every half millimetre (off the cell edges): a point is in a shape exactly when it
    // is in a black cell; with the areas equal, the shapes cannot overlap either.
    for i in 0..130 {
        for j in 0..80 {
            let (x, y) = (0.25 + 0.5 * i as f64, 0.25 + 0.5 * j as f64);
            let in_shapes = shapes.iter().filter(|s| s.contains(x, y)).count();
            let expected = black_area.iter().any(|r| r.contains(x, y));
            assert_eq!(in_shapes, usize::from(expected), "at ({x}, {y}) mm");
        }
    }
    // The holes: every covered hole of a whole black cell lies in a shape; no hole of the 30 %
    // cell or of an untouched cell does, covered or not.
    let (mut in_black, mut elsewhere) = (0, 0);
    for id in 0..holes.len() {
        let (x, y) = to_svg(holes.position(id));
        let in_shape = shapes.iter().any(|s| s.contains(x, y));
        if black_area.iter().any(|r| r.contains(x, y)) {
            assert!(in_shape, "hole {id} at ({x:.2}, {y:.2}) mm in a black cell is cut");
            in_black += usize::from(m.covered(id));
        } else {
            assert!(!in_shape, "hole {id} at ({x:.2}, {y:.2}) mm outside the black cells is not cut");
            elsewhere += usize::from(m.covered(id));
        }
    }
    assert!(in_black > 0 && elsewhere > 0, "covered holes on both sides: {in_black}, {elsewhere}");
    // The count returned is the number of black cells.
    assert_eq!(count, black_cells.len());
}

//! The lookup against closed-form geometry: a planar proxy seen by an ideal pinhole (and by a
//! distorted lens), a checker landing where the analytic UV mapping puts it, segments.

#![allow(clippy::unwrap_used)]

mod common;

use common::{Quad, small_model};
use geometry::{Distortion, Plate, SegmentMap};
use glam::{DVec2, DVec3};
use render::{Compensation, Gain, Lookup, SegmentContent, Texture};

fn inside_convex(poly: &[DVec2], p: DVec2) -> Option<bool> {
    // Signed distance (pixels) to each edge; None within 0.01 px of an edge (either answer).
    let mut sign = 0.0f64;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let d = (b - a).perp_dot(p - a) / (b - a).length();
        if d.abs() < 0.01 {
            return None;
        }
        if sign == 0.0 {
            sign = d.signum();
        } else if d.signum() != sign {
            return Some(false);
        }
    }
    Some(true)
}

#[test]
fn every_lookup_point_lies_on_the_proxy_projects_to_its_pixel_and_mirrors_to_the_target() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 320, 180);
    let lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    let pin = model.lens.pinhole;
    // The pixels whose centre the projected quad covers (a convex quadrilateral under a pinhole).
    let poly: Vec<DVec2> = placed.proxy.positions.iter().map(|p| pin.project(*p).unwrap()).collect();
    let mut expected = 0;
    for y in 0..pin.height {
        for x in 0..pin.width {
            let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let Some(inside) = inside_convex(&poly, c) else { continue };
            let info = lookup.pixel(x, y);
            assert_eq!(info.is_some(), inside, "pixel ({x}, {y})");
            let Some(info) = info else { continue };
            expected += 1;
            // On the proxy plane, where the pixel's ray meets it, and back onto the pixel.
            let analytic = quad.proxy_hit(pin.position, pin.ray(c));
            assert!((info.proxy - analytic).length() < 1e-3, "{} vs {analytic}", info.proxy);
            assert!((pin.project(info.proxy).unwrap() - c).length() < 1e-3);
            assert_eq!(info.target, DVec3::new(info.proxy.x, info.proxy.y, -info.proxy.z));
            // Content coordinates: the quad's own (u, v) of the target point.
            assert!((info.uv - quad.uv(info.target)).length() < 1e-5, "{} vs {}", info.uv, quad.uv(info.target));
            // The face: triangle 0 holds u > v, triangle 1 u < v.
            let uv = quad.uv(info.target);
            if (uv.x - uv.y).abs() > 1e-3 {
                assert_eq!(info.face, u32::from(uv.x < uv.y));
            }
            assert!(info.plate_sees);
        }
    }
    assert!(expected > 5000, "the quad covers {expected} pixels");
    assert!(lookup.hits() >= expected && lookup.hits() <= expected + 50);
    assert_eq!(lookup.lit(), lookup.hits());
}

#[test]
fn the_projector_gain_is_the_inverse_falloff_and_the_dimmest_pixel_gets_white() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    assert_eq!(lookup.gain().compensation, Compensation::Projector);
    let o = model.lens.pinhole.position;
    let n = DVec3::new(quad.normal().x, quad.normal().y, -quad.normal().z);
    // gain * cos / d^2 is the same everywhere (the reference), from the pose alone.
    let products: Vec<f64> = lookup
        .iter()
        .map(|(_, info)| {
            let to = o - info.proxy;
            info.gain * to.normalize().dot(n) / to.length_squared()
        })
        .collect();
    let (lo, hi) = products.iter().fold((f64::MAX, 0.0f64), |(l, h), p| (l.min(*p), h.max(*p)));
    assert!(hi / lo < 1.0 + 1e-5, "{lo} .. {hi}");
    let max_gain = lookup.iter().map(|(_, i)| i.gain).fold(0.0, f64::max);
    assert_eq!(max_gain, 1.0);
}

#[test]
fn a_distorted_lens_still_maps_each_point_back_to_its_pixel() {
    let quad = Quad::new();
    let placed = quad.placed();
    let mut model = small_model(&placed.proxy, 200, 120);
    model.lens.distortion = Distortion { k1: -0.15, k2: 0.04, p1: 0.002, p2: -0.001, k3: 0.0 };
    let lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    assert!(lookup.hits() > 2000);
    let (w, mut worst) = (model.width(), 0.0f64);
    for (pixel, info) in lookup.iter() {
        let c = DVec2::new((pixel % w) as f64 + 0.5, (pixel / w) as f64 + 0.5);
        worst = worst.max((model.lens.project(info.proxy).unwrap() - c).length());
        assert!((info.uv - quad.uv(info.target)).length() < 1e-5);
    }
    assert!(worst < 1e-3, "{worst} px");
}

#[test]
fn a_checker_lands_where_the_analytic_uv_mapping_puts_it() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 320, 180);
    let mut lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    lookup.set_gain(Gain { compensation: Compensation::None, ..Gain::default() }).unwrap();
    // 8 x 8 squares of 32 texels; row 0 is v = 1.
    let (size, square) = (256usize, 32usize);
    let checker = Texture::from_fn(size, size, |x, y| {
        if (x / square + y / square).is_multiple_of(2) { [255, 255, 255] } else { [0, 0, 0] }
    })
    .unwrap();
    let mut frame = lookup.frame();
    lookup.gather_texture(&checker, &mut frame).unwrap();
    let pin = model.lens.pinhole;
    let (mut checked, mut lit) = (0, 0);
    for y in 0..pin.height {
        for x in 0..pin.width {
            let px = frame.pixel(x, y).unwrap();
            let c = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let p = quad.proxy_hit(pin.position, pin.ray(c));
            let uv = quad.uv(DVec3::new(p.x, p.y, -p.z));
            let on = (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y);
            if !on {
                // Off the quad (away from its edges): black.
                if uv.x < -0.01 || uv.x > 1.01 || uv.y < -0.01 || uv.y > 1.01 {
                    assert_eq!(px, [0, 0, 0], "({x}, {y})");
                }
                continue;
            }
            lit += 1;
            let (tx, ty) = (uv.x * size as f64, (1.0 - uv.y) * size as f64);
            let near_edge = |t: f64| (t / square as f64 - (t / square as f64).round()).abs() * (square as f64) < 1.0;
            if near_edge(tx) || near_edge(ty) {
                continue;
            }
            let white = ((tx as usize / square) + (ty as usize / square)).is_multiple_of(2);
            assert_eq!(px, if white { [255; 3] } else { [0; 3] }, "({x}, {y}) at uv {uv}");
            checked += 1;
        }
    }
    assert!(checked > lit * 3 / 4 && checked > 10_000, "{checked} of {lit}");
}

#[test]
fn a_headroom_scales_every_lit_pixels_gain_and_lights_no_other() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let mut lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    lookup.set_gain(Gain { compensation: Compensation::Projector, ..Gain::default() }).unwrap();
    let full: Vec<f64> = lookup.iter().map(|(_, p)| p.gain).collect();
    lookup.set_gain(Gain { compensation: Compensation::Projector, headroom: 0.3, ..Gain::default() }).unwrap();
    let kept: Vec<f64> = lookup.iter().map(|(_, p)| p.gain).collect();
    assert!(full.iter().filter(|g| **g > 0.0).count() > 1000);
    for (f, k) in full.iter().zip(&kept) {
        assert!((k - 0.7 * f).abs() < 1e-6, "{f} -> {k}");
    }
    assert!(full.iter().any(|g| (g - 1.0).abs() < 1e-6), "the reference pixel at white before");
}

#[test]
fn each_segment_shows_its_own_content() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let segments = SegmentMap::new(vec!["lower".into(), "upper".into()], vec![0, 1]).unwrap();
    let mut lookup = Lookup::build(&model, &placed, &Plate::default(), Some(&segments), None).unwrap();
    lookup.set_gain(Gain { compensation: Compensation::None, ..Gain::default() }).unwrap();
    let stripes = Texture::from_fn(2, 1, |x, _| if x == 0 { [0, 255, 0] } else { [0, 0, 255] }).unwrap();
    let mut frame = lookup.frame();
    let w = model.width();
    for (contents, name) in [
        ([SegmentContent::Colour([255, 0, 0]), SegmentContent::Colour([0, 0, 255])], "colours"),
        ([SegmentContent::Off, SegmentContent::Texture(&stripes)], "off and texture"),
    ] {
        lookup.gather_segments(&contents, &mut frame).unwrap();
        let mut seen = [0usize; 2];
        for (pixel, info) in lookup.iter() {
            let px = frame.pixel(pixel % w, pixel / w).unwrap();
            // Which triangle from the analytic (u, v): u > v is face 0, "lower".
            let uv = quad.uv(info.target);
            if (uv.x - uv.y).abs() < 1e-3 || (uv.x - 0.5).abs() < 1e-3 {
                continue;
            }
            let lower = uv.x > uv.y;
            assert_eq!(info.segment, Some(u32::from(!lower)));
            let expected = match (name, lower) {
                ("colours", true) => [255, 0, 0],
                ("colours", false) => [0, 0, 255],
                (_, true) => [0, 0, 0],
                (_, false) if uv.x < 0.5 => [0, 255, 0],
                (_, false) => [0, 0, 255],
            };
            assert_eq!(px, expected, "{name} at uv {uv}");
            seen[usize::from(lower)] += 1;
        }
        assert!(seen[0] > 500 && seen[1] > 500, "{seen:?}");
    }
    // A function of the target point: white where x > 10 mm.
    lookup.gather_fn(|p, _| if p.x > 10.0 { [1.0; 3] } else { [0.0; 3] }, &mut frame).unwrap();
    for (pixel, info) in lookup.iter() {
        if (info.target.x - 10.0).abs() > 1e-3 {
            let expected = if info.target.x > 10.0 { [255; 3] } else { [0; 3] };
            assert_eq!(frame.pixel(pixel % w, pixel / w).unwrap(), expected);
        }
    }
}

#[test]
fn grey_content_is_decoded_from_srgb_and_the_response_inverted() {
    let quad = Quad::new();
    let placed = quad.placed();
    let model = small_model(&placed.proxy, 160, 90);
    let mut lookup = Lookup::build(&model, &placed, &Plate::default(), None, None).unwrap();
    lookup.set_gain(Gain { compensation: Compensation::None, ..Gain::default() }).unwrap();
    let mut frame = lookup.frame();
    for code in [0u8, 10, 60, 128, 200, 255] {
        lookup.gather_texture(&Texture::solid([code; 3]), &mut frame).unwrap();
        let (pixel, _) = lookup.iter().next().unwrap();
        let out = frame.rgb[3 * pixel];
        // The projector's light at the output code brackets the content's linear light.
        let want = render::srgb_to_linear(code);
        let r = model.response;
        let light = |v: u8| r.light(f64::from(v) / 255.0);
        if want <= r.black_level {
            assert_eq!(out, 0);
        } else {
            assert!(light(out.saturating_sub(1)) <= want + 1e-9 && light(out.saturating_add(1)) >= want - 1e-9);
        }
    }
    // Unlit pixels stay black whatever the content.
    lookup.gather_texture(&Texture::solid([255; 3]), &mut frame).unwrap();
    let lit_bytes = frame.rgb.iter().filter(|b| **b != 0).count();
    assert_eq!(lit_bytes, 3 * lookup.lit());
}

//! The gain against the simulated rig: the projector twin (`simrig::Projector`) lights the
//! proxy with the gathered frame, the plate's forward model (`simrig::predict_appearance`,
//! through `optics`) carries it to the target, and the target's converging irradiance over the
//! lit area is far more uniform with the gain than with uniform projector white.

#![allow(clippy::unwrap_used)]

use optics::FluxConfig;
use render::{Compensation, Gain, Lookup, Texture, Throughput};
use simrig::{Projector, ProjectorImage, predict_appearance};

/// Area-weighted coefficient of variation of `values` over the elements `keep` selects.
fn cv(values: &[f32], areas: &[f64], keep: &[bool]) -> f64 {
    let (mut w, mut s, mut s2) = (0.0, 0.0, 0.0);
    for ((v, a), k) in values.iter().zip(areas).zip(keep) {
        if *k {
            let v = f64::from(*v);
            w += a;
            s += a * v;
            s2 += a * v * v;
        }
    }
    let mean = s / w;
    (s2 / w - mean * mean).max(0.0).sqrt() / mean
}

/// The target's spread under uniform white, under white with the projector's falloff
/// compensated, and with the plate's throughput too: `[converging, converging plus stray]` over
/// the lit area, then the converging over the part of it whose pixels the gain turned down
/// (below full white, so the gain reached them: the dimmest pixels, brighter than the
/// reference quantile allows, stay at white).
struct Spreads {
    white: [f64; 3],
    projector: [f64; 3],
    plate: [f64; 3],
    reached: f64,
}

/// [`Spreads`] on `rig`, the gain's reference at `quantile`.
fn spreads(rig: &str, quantile: f64) -> Spreads {
    let flux = FluxConfig::preview();
    let (rig, scene) = simrig::prepare_scene(rig, None, &flux).unwrap();
    let placed = rig.place().unwrap();
    let projector = Projector::for_proxy(&placed.proxy).unwrap();
    let throughput = Throughput::compute(&scene, &flux, None).unwrap();
    let mut lookup = Lookup::build(&projector.model(), &placed, &rig.plate, None, Some(&throughput)).unwrap();
    let (w, h) = (lookup.width(), lookup.height());
    let white = Texture::solid([255; 3]);
    let mut frame = lookup.frame();
    let run = |image: &ProjectorImage| predict_appearance(&scene, &projector, image, &flux, None).unwrap();
    let uniform = run(&ProjectorImage::uniform(w, h, 1.0));
    let mut compensated = vec![];
    for compensation in [Compensation::Projector, Compensation::ProjectorAndPlate] {
        lookup.set_gain(Gain { compensation, reference_quantile: quantile, ..Gain::default() }).unwrap();
        lookup.gather_texture(&white, &mut frame).unwrap();
        compensated.push(run(&ProjectorImage::from_frame(&frame)));
    }
    // The lit area: elements that receive converging light under white, whose 3 x 3 pixel
    // neighbourhood is lit (away from the lit area's rim, where a pixel's centre and its
    // element may fall on either side) ...
    let pin = projector.pinhole;
    let around = |k: usize, ok: &dyn Fn(f64) -> bool| {
        let Some(p) = pin.project(scene.proxy_element(k).center) else { return false };
        let (x, y) = (p.x.floor() as i64, p.y.floor() as i64);
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                let (x, y) = (x + dx, y + dy);
                x >= 0 && y >= 0 && lookup.pixel(x as usize, y as usize).is_some_and(|i| i.plate_sees && ok(i.gain))
            })
        })
    };
    let n = scene.target_elements().len();
    // ... and whose own pixel (where the simulated projector samples the frame for it) shows
    // its own face: at an occluding edge or a crease, a pixel's centre and an element's may
    // fall on different faces, and the element gets the other face's gain (a seam one pixel
    // wide on the real proxy, but the whole element in the simulation).
    let own_face = |k: usize| {
        let e = scene.proxy_element(k);
        pin.project(e.center)
            .and_then(|p| lookup.pixel(p.x as usize, p.y as usize))
            .is_some_and(|i| i.face == e.triangle)
    };
    let keep: Vec<bool> =
        (0..n).map(|k| uniform.converging[k] > 0.0 && around(k, &|g| g > 0.0) && own_face(k)).collect();
    let reached: Vec<bool> = (0..n).map(|k| keep[k] && around(k, &|g| g < 1.0)).collect();
    let count = |v: &[bool]| v.iter().filter(|k| **k).count();
    eprintln!("{rig}: {} lit elements, {} reached by the gain", count(&keep), count(&reached), rig = rig.name);
    assert!(count(&keep) > 100 && count(&reached) > 100);
    let areas: Vec<f64> = scene.target_elements().iter().map(|e| e.area).collect();
    let spread = |a: &optics::Appearance| {
        let total: Vec<f32> = a.total().map(|v| v as f32).collect();
        [cv(&a.converging, &areas, &keep), cv(&total, &areas, &keep), cv(&a.converging, &areas, &reached)]
    };
    let s = Spreads {
        white: spread(&uniform),
        projector: spread(&compensated[0]),
        plate: spread(&compensated[1]),
        reached: 0.0,
    };
    Spreads { reached: s.plate[2], ..s }
}

fn report(rig: &str, s: &Spreads) {
    eprintln!(
        "{rig} CV [converging, total, converging where reached]: white {:.4?}, projector compensated {:.4?}, plate too {:.4?}",
        s.white, s.projector, s.plate
    );
}

#[test]
fn the_gain_makes_the_simulated_target_uniform_on_the_paper_plane() {
    let s = spreads("paper-plane", 0.0);
    report("paper-plane", &s);
    // With the plate's throughput divided out too, the converging light is uniform to a few
    // parts in a thousand (8-bit output, a pixel's centre against its element's). The
    // projector's falloff alone does not: on this rig it partly offsets the plate's own
    // falloff, so white alone is more uniform than the falloff compensated.
    assert!(s.plate[0] < 0.1 * s.white[0] && s.plate[0] < 0.01, "{:?} vs {:?}", s.plate, s.white);
    assert!(s.reached < 0.01);
    // Stray light is left as it is, yet the total's spread drops too.
    assert!(s.plate[1] < s.white[1], "{:?} vs {:?}", s.plate, s.white);
}

#[test]
fn the_gain_makes_the_simulated_target_uniform_on_the_bunny() {
    // The dimmest 5 % of lit pixels are the reference: they, and dimmer ones, show full white.
    let s = spreads("paper-bunny", 0.05);
    report("paper-bunny", &s);
    // Where the gain reaches (below full white), the converging light is uniform to about a
    // per cent; over the whole lit area the dim rim (grazing proxy facets, faces that see
    // little of the plate) stays dimmer, but the spread still drops to well under half.
    assert!(s.reached < 0.03 && s.reached < 0.05 * s.white[2], "{} vs {:?}", s.reached, s.white);
    assert!(s.plate[0] < 0.5 * s.white[0] && s.plate[0] < s.projector[0], "{:?} vs {:?}", s.plate, s.white);
}

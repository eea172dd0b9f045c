//! Rendering's hot paths: the per-frame gather of a 1366 x 768 projector frame on one core
//! (a content image, colours per segment), and the lookup build (every pixel ray cast, on all
//! cores), on the built-in `paper-plane` and `paper-bunny` rigs with the default projector and
//! the plate's throughput compensated. Also a frame where every pixel is lit (a 460 mm board
//! filling the projector's view), the gather's worst case.

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use geometry::{Placement, SegmentMap, proxy_of, targets};
use optics::{FluxConfig, PlateOptics, Scene};
use render::{Lookup, ProjectorModel, SegmentContent, Texture, Throughput};

struct Case {
    name: String,
    model: ProjectorModel,
    placed: rig::PlacedRig,
    plate: geometry::Plate,
    segments: Option<SegmentMap>,
    throughput: Throughput,
}

fn case(name: &str, placed: rig::PlacedRig, plate: geometry::Plate, segments: Option<SegmentMap>) -> Case {
    let flux = FluxConfig::preview();
    let scene = Scene::new(plate, PlateOptics::paper(&plate), placed.target.clone(), &flux).unwrap();
    let throughput = Throughput::compute(&scene, &flux, None).unwrap();
    let model = ProjectorModel::for_proxy(&placed.proxy).unwrap();
    Case { name: name.into(), model, placed, plate, segments, throughput }
}

fn builtin(name: &str) -> Case {
    let rig = rig::Rig::builtin(name).unwrap();
    let placed = rig.place().unwrap();
    let segments = (name == "paper-bunny")
        .then(|| SegmentMap::load(&fixtures::path("segments/bunny.json"), placed.target.triangles.len()).unwrap());
    case(name, placed, rig.plate, segments)
}

fn full_frame() -> Case {
    let target = Placement::new(300.0, [45.0, 0.0, 0.0]).place(&targets::board(460.0, 460.0, 3.0)).unwrap();
    case("board-460", rig::PlacedRig { proxy: proxy_of(&target), target }, geometry::Plate::default(), None)
}

fn bench(c: &mut Criterion) {
    let one_core = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let content = Texture::load(&fixtures::path("natural/astronaut.png")).unwrap();
    let mut g = c.benchmark_group("render");
    for case in [builtin("paper-plane"), builtin("paper-bunny"), full_frame()] {
        let build = || {
            Lookup::build(&case.model, &case.placed, &case.plate, case.segments.as_ref(), Some(&case.throughput))
                .unwrap()
        };
        let lookup = build();
        let (w, h) = (lookup.width(), lookup.height());
        eprintln!(
            "render/{}: {w} x {h}, {} pixels hit the proxy, {} lit ({:.0} %)",
            case.name,
            lookup.hits(),
            lookup.lit(),
            100.0 * lookup.lit() as f64 / (w * h) as f64
        );
        let mut frame = lookup.frame();
        lookup.bind(content.width(), content.height());
        g.sample_size(100);
        g.bench_function(format!("gather_texture_{w}x{h}_one_core/{}", case.name), |b| {
            one_core.install(|| b.iter(|| lookup.gather_texture(&content, &mut frame).unwrap()))
        });
        if let Some(names) = lookup.segment_names() {
            let palette = [[230, 80, 40], [40, 160, 230], [250, 220, 60]];
            let per: Vec<SegmentContent<'_>> = (0..names.len())
                .map(
                    |i| if i == 0 { SegmentContent::Texture(&content) } else { SegmentContent::Colour(palette[i % 3]) },
                )
                .collect();
            g.bench_function(format!("gather_segments_{w}x{h}_one_core/{}", case.name), |b| {
                one_core.install(|| b.iter(|| lookup.gather_segments(&per, &mut frame).unwrap()))
            });
        }
        g.sample_size(10);
        g.bench_function(format!("lookup_build_{w}x{h}/{}", case.name), |b| b.iter(|| std::hint::black_box(build())));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

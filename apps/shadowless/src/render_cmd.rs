//! `shadowless render`: the projector image that puts content where it belongs on the target,
//! from a rig and its calibration (`shadowless calibrate`), and the target image the simulated
//! plate predicts for it. Writes `projector.png` (what the projector shows), `target.png` (the
//! predicted target, along the plate normal, converging and stray light) and `content.png`
//! beside it; `--show` puts the image on the rig's projector.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use render::{Compensation, Gain, Lookup, ProjectorModel, Response, SegmentContent, Texture, Throughput};

/// Arguments of `shadowless render`.
#[derive(clap::Args)]
pub struct Args {
    /// A rig file or built-in name.
    #[arg(long, default_value = "paper-bunny")]
    rig: String,
    /// The rig's `calibration.yaml` (from `shadowless calibrate`).
    #[arg(long)]
    calibration: PathBuf,
    /// A content image (PNG or JPEG), mapped by the target's UVs (or a planar projection
    /// across the target's footprint where the mesh has none).
    #[arg(long, conflicts_with = "segments")]
    content: Option<PathBuf>,
    /// A segment map (JSON, a label per target face) for `--textures`.
    #[arg(long, requires = "textures")]
    segments: Option<PathBuf>,
    /// Per segment, `NAME=IMAGE` or `NAME=#RRGGBB`, comma-separated; segments not named stay black.
    #[arg(long)]
    textures: Option<String>,
    /// Which lit pixel gets full white, as a quantile of their responses (0: the dimmest; 0.05
    /// suits curved proxies, whose grazing facets would otherwise darken everything).
    #[arg(long, default_value_t = 0.05)]
    reference_quantile: f64,
    /// The projector's gamma.
    #[arg(long, default_value_t = 2.2)]
    gamma: f64,
    /// Output folder.
    #[arg(long, default_value = "render")]
    out: PathBuf,
    /// Also show the image on the rig's projector (its `[devices]`).
    #[arg(long)]
    show: bool,
}

enum Content {
    Image(Texture),
    Segments(Vec<Option<Texture>>),
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let rig = rig::Rig::load_or_builtin(&args.rig)?;
    let placed = rig.place()?;
    let (cal, lens) = calibration::Calibration::load_for_rig(&args.calibration, &rig.name)?;
    // The rig's projector, opened first when the image is to be shown: one of another
    // resolution than the calibration's is refused before any work.
    let mut shown = match args.show {
        true => {
            // The simulated projector lives in a simulated world of this rig.
            let world = match rig.devices.projector {
                rig::ProjectorBackend::Sim => Some(devices::sim::World::new(&rig, devices::sim::SimConfig::default())?),
                _ => None,
            };
            let p = devices::open_projector(&rig.devices.projector, world.as_ref())?;
            let size = p.size();
            if [size.0, size.1] != cal.stereo.projector.size {
                return Err(calibration::CalibrationError::Mismatch {
                    path: args.calibration.clone(),
                    reason: format!(
                        "it was made for a {}x{} projector, and {} is {}x{}",
                        cal.stereo.projector.size[0],
                        cal.stereo.projector.size[1],
                        p.describe(),
                        size.0,
                        size.1
                    ),
                    fix: "calibrate with the projector at the resolution it will run at".into(),
                }
                .into());
            }
            Some(p)
        }
        false => None,
    };
    let model = ProjectorModel { lens, response: Response { gamma: args.gamma, ..Response::default() } };
    let flux = optics::FluxConfig::preview();
    let scene = simrig::scene_of(&rig, None, &flux)?;
    let throughput = Throughput::compute(&scene, &flux, None)?;
    let segments = match &args.segments {
        Some(p) => Some(geometry::SegmentMap::load(p, placed.target.triangles.len())?),
        None => None,
    };
    // The content, read before any work: a file that cannot be read fails here.
    let content = match (&args.content, &segments, &args.textures) {
        (Some(path), None, _) => Content::Image(Texture::load(path)?),
        (None, Some(map), Some(spec)) => {
            let mut textures: Vec<Option<Texture>> = vec![None; map.segments().len()];
            for item in spec.split(',').filter(|s| !s.trim().is_empty()) {
                let (name, what) = item
                    .split_once('=')
                    .with_context(|| format!("--textures: `{item}` is not NAME=IMAGE or NAME=#RRGGBB"))?;
                let k = map.label_named(name.trim()).with_context(|| {
                    format!("--textures: no segment `{}` (the map has: {})", name.trim(), map.segments().join(", "))
                })? as usize;
                let what = what.trim();
                textures[k] = Some(match what.strip_prefix('#') {
                    Some(hex) if hex.len() == 6 => {
                        let v = u32::from_str_radix(hex, 16)
                            .with_context(|| format!("--textures: `{what}` is not #RRGGBB"))?;
                        Texture::solid([(v >> 16) as u8, (v >> 8) as u8, v as u8])
                    }
                    _ => Texture::load(std::path::Path::new(what))?,
                });
            }
            Content::Segments(textures)
        }
        _ => bail!("give --content IMAGE, or --segments MAP with --textures NAME=IMAGE,..."),
    };
    let mut lookup = Lookup::build(&model, &placed, &rig.plate, segments.as_ref(), Some(&throughput))?;
    lookup.set_gain(Gain {
        compensation: Compensation::ProjectorAndPlate,
        reference_quantile: args.reference_quantile,
        ..Gain::default()
    })?;
    let mut frame = lookup.frame();
    match &content {
        Content::Image(t) => lookup.gather_texture(t, &mut frame)?,
        Content::Segments(textures) => {
            let contents: Vec<SegmentContent<'_>> =
                textures.iter().map(|t| t.as_ref().map_or(SegmentContent::Off, SegmentContent::Texture)).collect();
            lookup.gather_segments(&contents, &mut frame)?;
        }
    }
    base::png::write_rgb8(&staged.path().join("projector.png"), frame.width, frame.height, &frame.rgb)?;
    if let Some(path) = &args.content {
        let img = image::open(path).with_context(|| format!("reading {}", path.display()))?.to_rgb8();
        base::png::write_rgb8(
            &staged.path().join("content.png"),
            img.width() as usize,
            img.height() as usize,
            img.as_raw(),
        )?;
    }
    // The prediction: the calibrated projector (its distortion left out: the simulated
    // projector is a pinhole) lighting the proxy, through the plate.
    let sim =
        simrig::Projector::from_model(&ProjectorModel { lens: geometry::Lens::ideal(lens.pinhole), ..model }, 1.0e5)?;
    let view = optics::TargetView::of(scene.target(), 512);
    let predicted = simrig::predict_target(&scene, &sim, &simrig::ProjectorImage::from_frame(&frame), &view, &flux)?;
    let peak = predicted.pixels.iter().copied().fold(0.0f32, f32::max).max(1e-30);
    let gray: Vec<u8> = predicted.pixels.iter().map(|v| (255.0 * (v / peak).powf(1.0 / 2.2)).round() as u8).collect();
    base::png::write_gray8(&staged.path().join("target.png"), view.width, view.height, &gray)?;
    staged.commit().context("--out")?;
    println!(
        "{}: {} of {} projector pixels light the proxy; wrote {}/projector.png and target.png",
        rig.name,
        lookup.lit(),
        frame.width * frame.height,
        args.out.display()
    );
    if let Some(p) = shown.as_mut() {
        p.show(&frame)?;
        eprintln!("shown on {}; press Enter to stop", p.describe());
        let mut line = String::new();
        let _ = std::io::stdin().read_line(&mut line);
    }
    Ok(ExitCode::SUCCESS)
}

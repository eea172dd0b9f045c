//! `shadowless touch-eval`: the paper's touch accuracy study (Sec. 4.4) on frames of the
//! simulated rig ([`studies::touch_eval`], where the study is described), for each rig asked
//! for, into `touch-eval.json`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use touch::DetectorConfig;

/// Arguments of `shadowless touch-eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig files (TOML) or built-in rig names; the paper's plane and hemisphere by default.
    #[arg(long, num_args = 1.., default_values_t = ["paper-plane".to_string(), "hemisphere".to_string()])]
    rig: Vec<String>,
    /// Touches per target point.
    #[arg(long, default_value_t = 3)]
    touches: usize,
    /// Standard deviation of where the finger lands around the indicated point (mm).
    #[arg(long, default_value_t = 2.0)]
    scatter_mm: f64,
    /// Plate samples per side of the IR gather.
    #[arg(long, default_value_t = 12)]
    plate_samples: usize,
    /// Detector settings (TOML, keys of touch::DetectorConfig); the defaults otherwise.
    #[arg(long)]
    detector: Option<PathBuf>,
    /// Seeds of the finger scatter, the camera noise and the IR gather: the study runs once per
    /// seed (`--seed 1 2 3`).
    #[arg(long, num_args = 1.., default_values_t = [1u64])]
    seed: Vec<u64>,
    /// A segment map of the target (JSON, e.g. fixtures/segments/bunny.json): test points spread
    /// over each segment, hands posed clear of the rest of the target, figures per segment
    /// (pooled over the seeds).
    #[arg(long)]
    segments: Option<PathBuf>,
    /// Test points a segment, with --segments.
    #[arg(long, default_value_t = 12)]
    points_per_segment: usize,
    /// The simulated IR cameras' sensor, `ELECTRONS_PER_DN,READ_NOISE_DN` (by default the
    /// paper's camera, 10 and 1 DN): the study for another camera. The detector fits its noise
    /// model to that camera's background frames, as the live app does.
    #[arg(long)]
    sim_ir_noise: Option<String>,
    /// Also write every frame, as `RIG/frames/point-K-touch-T.png` and `point-K-hover.png`.
    #[arg(long)]
    all_frames: bool,
    /// Output folder, written as a whole (touch-eval.json, example frames and each stage of one
    /// detection).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let config = args.detector.as_deref().map(DetectorConfig::load).transpose()?.unwrap_or_default();
    let sensor = args
        .sim_ir_noise
        .as_deref()
        .map(base::camera::parse_sensor)
        .transpose()
        .map_err(|e| anyhow::anyhow!("--sim-ir-noise {e}"))?;
    let settings = studies::TouchEval {
        touches: args.touches,
        scatter_mm: args.scatter_mm,
        plate_samples: args.plate_samples,
        seed: args.seed.first().copied().unwrap_or(1),
        segments: args.segments.clone(),
        points_per_segment: args.points_per_segment,
        sensor,
    };
    settings.validate()?;
    let files = studies::Files { dir: Some(staged.path().to_owned()), all_frames: args.all_frames };
    // Every rig read and placed first: a typo in the last one is found before the first one's
    // study, not after it.
    for spec in &args.rig {
        let placed = rig::Rig::load_or_builtin(spec)?.place().with_context(|| format!("--rig {spec}"))?;
        if let Some(path) = &args.segments {
            geometry::SegmentMap::load(path, placed.target.triangles.len())
                .with_context(|| format!("--segments {} on --rig {spec}", path.display()))?;
        }
    }
    let mut rigs = Vec::new();
    let mut per_segment = Vec::new();
    for spec in &args.rig {
        let first = rigs.len();
        for &seed in &args.seed {
            let t0 = Instant::now();
            let bar = crate::mask::bar_of(&format!("touch-eval {spec} seed {seed}"), "frames");
            // Example frames and stages from the first seed's study only.
            let files = if seed == settings.seed { files.clone() } else { studies::Files::none() };
            let r = studies::touch_eval(spec, &studies::TouchEval { seed, ..settings.clone() }, &config, &files, &bar)?;
            bar.0.finish_and_clear();
            // Fused over several cameras, an error in pixels has no camera to be in.
            let px = if r.per_camera.is_empty() {
                format!(" ({:.1} +- {:.1} px)", r.mean_error_px, r.sd_error_px)
            } else {
                String::new()
            };
            let error = if r.detected == 0 {
                "no touch found, so no error".to_string()
            } else {
                format!(
                    "error {:.1} +- {:.1} mm{px}, {:.1} +- {:.1} mm from the indicated point",
                    r.mean_error_mm, r.sd_error_mm, r.mean_error_to_indicated_mm, r.sd_error_to_indicated_mm
                )
            };
            println!(
                "touch-eval on rig {} (seed {seed}): {error}; recall {:.2}; false touches {:.2} a frame; hovers reported as touches {:.2} ({:.0} s)",
                r.rig,
                r.recall,
                r.false_touches_per_frame,
                r.hover_false_positive_rate,
                t0.elapsed().as_secs_f64()
            );
            if let Some(why) = &r.calibration_rejected {
                println!("  calibrated shift not used: {why}");
            }
            if !r.per_camera.is_empty() {
                println!("  fused over {} IR cameras; each alone, on the same frames:", r.per_camera.len());
            }
            for (k, c) in r.per_camera.iter().enumerate() {
                println!(
                    "    camera {k} at {:?} mm: recall {:.2}, error {:.1} mm, false touches {:.2} a frame, hovers reported as touches {:.2}{}",
                    c.camera_position_mm.map(|v| v.round()),
                    c.recall,
                    c.mean_error_mm,
                    c.false_touches_per_frame,
                    c.hover_false_positive_rate,
                    c.calibration_rejected
                        .as_deref()
                        .map(|w| format!(" (calibrated shift not used: {w})"))
                        .unwrap_or_default()
                );
            }
            rigs.push(r);
        }
        // Per segment, pooled over the seeds.
        let studied = &rigs[first..];
        if let Some(r) = studied.first().filter(|r| !r.segments.is_empty()) {
            let samples: Vec<&reports::StudySample> = studied.iter().flat_map(|r| &r.samples).collect();
            let segments: Vec<reports::SegmentTouchEval> = r
                .segments
                .iter()
                .map(|s| reports::SegmentTouchEval::of(&s.segment, samples.iter().copied(), s.points))
                .collect();
            println!("  per segment, {} seed(s):", args.seed.len());
            for s in &segments {
                println!(
                    "    {:<10} {:>3} touches ({} seen by a camera): found {} (recall {:.2}), {} located on the segment, {} within 4 mm, median error {:.1} mm; hovers taken {:.2}; false touches {:.2} a frame",
                    s.segment,
                    s.touches,
                    s.seen_by_camera,
                    s.detected,
                    s.recall,
                    s.located_in_segment,
                    s.within_4mm,
                    s.median_error_mm,
                    s.hover_false_positive_rate,
                    s.false_touches_per_frame
                );
            }
            // Each camera alone, pooled over the seeds (rigs with several).
            for k in 0..r.per_camera.len() {
                let line: Vec<String> = r
                    .segments
                    .iter()
                    .enumerate()
                    .map(|(l, s)| {
                        let (found, of) = studied
                            .iter()
                            .filter_map(|r| r.per_camera.get(k)?.segments.get(l))
                            .fold((0, 0), |(f, n), c| (f + c.detected, n + c.touches));
                        format!("{} {found}/{of}", s.segment)
                    })
                    .collect();
                println!("    camera {k} alone: {}", line.join(", "));
            }
            per_segment.push(reports::RigSegments { rig: r.rig.clone(), seeds: args.seed.clone(), segments });
        }
    }
    let report = reports::TouchEvalReport {
        rigs,
        detector: serde_json::to_value(config)?,
        paper: serde_json::json!({"plane": {"mean_error_mm": 7.6, "sd_error_mm": 2.9, "mean_error_px": 20.8, "sd_error_px": 8.5},
                  "hemisphere": {"mean_error_px": 27.8, "sd_error_px": 13.8}}),
        touches_per_point: args.touches,
        scatter_mm: args.scatter_mm,
        plate_samples: args.plate_samples,
        seed: settings.seed,
        seeds: args.seed.clone(),
        per_segment,
        sensor: sensor.map(|(e, r)| [e, r]),
    };
    crate::sink::write_report(&staged.path().join("touch-eval.json"), &report)?;
    staged.commit().context("--out")?;
    println!("  wrote {}", args.out.join("touch-eval.json").display());
    Ok(ExitCode::SUCCESS)
}

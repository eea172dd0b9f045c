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
    /// Seed of the finger scatter and the camera noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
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
    let settings = studies::TouchEval {
        touches: args.touches,
        scatter_mm: args.scatter_mm,
        plate_samples: args.plate_samples,
        seed: args.seed,
    };
    let files = studies::Files { dir: Some(staged.path().to_owned()), all_frames: args.all_frames };
    // Every rig read and placed first: a typo in the last one is found before the first one's
    // study, not after it.
    for spec in &args.rig {
        rig::Rig::load_or_builtin(spec)?.place().with_context(|| format!("--rig {spec}"))?;
    }
    let mut rigs = Vec::new();
    for spec in &args.rig {
        let t0 = Instant::now();
        let bar = crate::mask::bar_of(&format!("touch-eval {spec}"), "frames");
        let r = studies::touch_eval(spec, &settings, &config, &files, &bar)?;
        bar.0.finish_and_clear();
        println!(
            "touch-eval on rig {}: error {:.1} +- {:.1} mm ({:.1} +- {:.1} px), {:.1} +- {:.1} mm from the indicated point; recall {:.2}; false touches {:.2} a frame; hovers reported as touches {:.2} ({:.0} s)",
            r.rig,
            r.mean_error_mm,
            r.sd_error_mm,
            r.mean_error_px,
            r.sd_error_px,
            r.mean_error_to_indicated_mm,
            r.sd_error_to_indicated_mm,
            r.recall,
            r.false_touches_per_frame,
            r.hover_false_positive_rate,
            t0.elapsed().as_secs_f64()
        );
        rigs.push(r);
    }
    let report = reports::TouchEvalReport {
        rigs,
        detector: serde_json::to_value(config)?,
        paper: serde_json::json!({"plane": {"mean_error_mm": 7.6, "sd_error_mm": 2.9, "mean_error_px": 20.8, "sd_error_px": 8.5},
                  "hemisphere": {"mean_error_px": 27.8, "sd_error_px": 13.8}}),
        touches_per_point: args.touches,
        scatter_mm: args.scatter_mm,
        plate_samples: args.plate_samples,
        seed: args.seed,
    };
    crate::sink::write_report(&staged.path().join("touch-eval.json"), &report)?;
    staged.commit().context("--out")?;
    println!("  wrote {}", args.out.join("touch-eval.json").display());
    Ok(ExitCode::SUCCESS)
}

//! `shadowless proxy`: target mesh in, printable proxy and placement report out.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use geometry::{Placement, Plate, check_placement, io};
use rig::Rig;

/// Arguments of `shadowless proxy`.
#[derive(clap::Args)]
pub struct Args {
    /// Rig file (TOML), or the name of a built-in rig (paper-plane, paper-bunny, hemisphere, square-50).
    #[arg(long, conflicts_with = "target", required_unless_present = "target")]
    rig: Option<String>,
    /// A target mesh (.obj or .stl) for a quick run without a rig file (the paper's plate).
    #[arg(long)]
    target: Option<PathBuf>,
    /// With --target: distance of the target's bounding-box centre under the plate (mm).
    #[arg(long, default_value_t = 300.0, allow_hyphen_values = true)]
    distance_mm: f64,
    /// With --target: rotation about x, y, z in degrees, e.g. `45,0,0`.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0, 0.0], allow_hyphen_values = true)]
    rotation_deg: Vec<f64>,
    /// With --target: in-plane offset from the plate's centre (mm), e.g. `10,0`.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0], allow_hyphen_values = true)]
    offset_mm: Vec<f64>,
    /// Output folder, written as a whole when the placement passes: placement.json, proxy.stl,
    /// proxy.obj, target.stl. A failed check writes nothing (exit 2).
    #[arg(long)]
    out: PathBuf,
    /// Write the proxy even when a placement check fails (and exit 0).
    #[arg(long)]
    force: bool,
}

pub fn run(args: &Args) -> Result<ExitCode> {
    let staged = base::StagedDir::new(&args.out).context("--out")?;
    let rig = match (&args.rig, &args.target) {
        (Some(spec), _) => Rig::load_or_builtin(spec)?,
        (None, Some(mesh)) => {
            anyhow::ensure!(args.rotation_deg.len() == 3, "--rotation-deg takes three angles, e.g. 45,0,0");
            anyhow::ensure!(args.offset_mm.len() == 2, "--offset-mm takes two lengths, e.g. 10,0");
            let mut placement =
                Placement::new(args.distance_mm, [args.rotation_deg[0], args.rotation_deg[1], args.rotation_deg[2]]);
            placement.offset_mm = glam::DVec2::new(args.offset_mm[0], args.offset_mm[1]);
            Rig {
                name: mesh.display().to_string(),
                origin: "--target".into(),
                plate: Plate::default(),
                target: rig::TargetSource::Mesh(mesh.clone()),
                placement,
                checks: Default::default(),
                optics: Default::default(),
                ir_camera: None,
                extra_ir_cameras: Vec::new(),
                ir_leds: None,
                devices: Default::default(),
            }
        }
        (None, None) => anyhow::bail!("give --rig RIG.toml or --target MESH"),
    };
    rig.placement.validate().context("--distance-mm / --rotation-deg / --offset-mm")?;
    let placed = rig.place()?;
    let report = check_placement(&placed.target, &placed.proxy, &rig.plate, &rig.placement, &rig.checks);

    // The folder is written as a whole, and only when the placement passed (or --force): a
    // failed check leaves an earlier run's report and meshes as they were, still matching.
    let write = report.passed || args.force;
    if write {
        let json = serde_json::to_vec_pretty(&report)?;
        base::write_atomic(&staged.path().join("placement.json"), |w| w.write_all(&json))?;
        io::write_stl(&placed.proxy, &staged.path().join("proxy.stl"))?;
        io::write_obj(&placed.proxy, &staged.path().join("proxy.obj"))?;
        io::write_stl(&placed.target, &staged.path().join("target.stl"))?;
        staged.commit().context("--out")?;
    }
    println!("rig {} ({})", rig.name, rig.origin);
    println!(
        "  target: {} triangles, area {:.0} mm^2, volume {:.0} mm^3, reference point {:.1} mm under the plate",
        report.target.triangles, report.target.area_mm2, report.target.volume_mm3, rig.placement.distance_mm
    );
    for c in &report.checks {
        println!(
            "  [{}] {:<17} {:>12.4} {} (limit {}): {}",
            if c.passed { " ok " } else { "FAIL" },
            c.name,
            c.figure,
            c.unit,
            c.limit,
            c.detail
        );
    }
    if write {
        println!("  report: {}", args.out.join("placement.json").display());
        println!("  proxy:  {} and proxy.obj; target as placed: target.stl", args.out.join("proxy.stl").display());
    }
    if report.passed {
        Ok(ExitCode::SUCCESS)
    } else if args.force {
        println!("  some checks failed; proxy written anyway (--force)");
        Ok(ExitCode::SUCCESS)
    } else {
        let err = report.as_result(&rig.checks).expect_err("a failed check");
        eprintln!("error: {err}");
        eprintln!(
            "nothing written to {} (what an earlier run wrote there is as it was); fix the placement or pass --force",
            args.out.display()
        );
        Ok(ExitCode::from(2))
    }
}

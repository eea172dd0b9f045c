//! `cargo xtask bench`: the criterion benchmarks, then end-to-end figures with the release binary
//! (written to `<workspace root>/target/bench/`), and every benchmark's median (criterion's
//! results, read from the target directory).

use std::path::Path;

use anyhow::Result;

use crate::dirs::{Bin, Dirs};
use crate::util::{cargo, human_time, machine, read_json, read_report, run, run_captured};

/// Run the benchmarks and the end-to-end jobs, and print their figures.
pub fn bench(dirs: &Dirs) -> Result<()> {
    run(cargo().args(["bench", "--package", "shadowless-benches"]))?;
    // End-to-end figures at the paper's resolution, with the release binary.
    run(cargo().args(["build", "--release", "--package", "shadowless"]))?;
    let exe = dirs.release_bin("shadowless", "shadowless");
    let out = dirs.results("bench");
    let lines = end_to_end(&dirs.root, &exe, &out)?;
    println!("\nend-to-end ({}):", machine());
    for l in &lines {
        println!("{l}");
    }
    print_medians(&dirs.criterion())
}

/// The universal mask of two rigs, the universal-mask experiment, an appearance image and an IR
/// frame, timed: one line each.
fn end_to_end(root: &Path, exe: &Bin, out: &Path) -> Result<Vec<String>> {
    let mut lines = Vec::new();
    for rig in ["paper-plane", "paper-bunny"] {
        let dir = out.join(rig);
        let t = std::time::Instant::now();
        let o = run_captured(exe.command()?.args(["mask", "--rig", rig, "--out"]).arg(&dir))?;
        let wall = t.elapsed().as_secs_f64();
        let m: reports::MaskReport = read_report(&dir.join("mask.json"))?;
        let stdout = String::from_utf8_lossy(&o.stdout);
        let peak =
            stdout.split("peak memory ").nth(1).map(|s| s.split_whitespace().take(2).collect::<Vec<_>>().join(" "));
        lines.push(format!(
            "  {rig:<12} universal mask end to end {wall:.1} s (flux {:.1} s), {:.2e} hole x element pairs/s, peak memory {}",
            m.meta.flux_seconds,
            m.meta.hole_element_pairs_per_second,
            peak.unwrap_or_else(|| "n/a".into())
        ));
    }
    let t = std::time::Instant::now();
    run_captured(
        exe.command()?
            .args(["universal", "--rig", "paper-plane", "--images"])
            .arg(root.join("fixtures/natural"))
            .arg("--out")
            .arg(out.join("universal")),
    )?;
    let u: reports::UniversalReport = read_report(&out.join("universal/universal.json"))?;
    lines.push(format!(
        "  universal-mask experiment (9 images + gray, one pass): {:.1} s; mean E universal {:.4}, optimal {:.4} (paper 0.661, 0.656)",
        t.elapsed().as_secs_f64(),
        u.mean_universal_energy,
        u.mean_optimal_energy
    ));
    // The simulation's targets: a 512 x 512 appearance image of the paper's plane, its preview,
    // and a 720 x 540 IR frame.
    let sim = |exp: &str| -> Result<std::path::PathBuf> {
        let dir = out.join(exp);
        run_captured(
            exe.command()?.args(["simulate", "--rig", "paper-plane", "--experiment", exp, "--out"]).arg(&dir),
        )?;
        Ok(dir.join(format!("{exp}.json")))
    };
    let a: reports::AppearanceReport = read_report(&sim("appearance")?)?;
    lines.push(format!(
        "  paper-plane {}^2 surface appearance image, all holes, 2 mm elements: {:.1} s (limit 60 s); preview {:.0} ms median (limit 200 ms), relative RMS difference {:.3}",
        a.size, a.seconds, a.preview.median_ms, a.preview.relative_rms_difference
    ));
    let ir: reports::IrReport = read_report(&sim("ir")?)?;
    lines.push(format!(
        "  paper-plane 720 x 540 IR frame: {:.1} s without a hand, {:.1} s with the two-finger touch (limit 10 s)",
        ir.seconds_per_frame,
        ir.frames.first().map_or(f64::NAN, |f| f.seconds)
    ));
    Ok(lines)
}

/// Every criterion benchmark's median under `dir`, sorted by name.
fn print_medians(dir: &Path) -> Result<()> {
    println!("\nbenchmark medians ({}):", machine());
    let mut rows = Vec::new();
    collect_estimates(dir, dir, &mut rows)?;
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, median_ns) in rows {
        println!("  {name:<50} {}", human_time(median_ns));
    }
    Ok(())
}

/// The median of each benchmark (its `new/estimates.json`) below `dir`, named by its path from
/// `base`.
fn collect_estimates(base: &Path, dir: &Path, rows: &mut Vec<(String, f64)>) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            let est = p.join("new/estimates.json");
            if est.is_file() {
                let v = read_json(&est)?;
                let name = p.strip_prefix(base).unwrap_or(&p).display().to_string();
                rows.push((name, v["median"]["point_estimate"].as_f64().unwrap_or(f64::NAN)));
            } else if p.file_name().is_some_and(|n| n != "report") {
                collect_estimates(base, &p, rows)?;
            }
        }
    }
    Ok(())
}

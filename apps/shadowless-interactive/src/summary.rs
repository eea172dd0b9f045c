//! What a session prints at its end (`session.json` holds the same).

use reports::SessionReport;

/// The session's log, its score against the script, its latency and where its files are.
pub(crate) fn print(r: &SessionReport, out: &std::path::Path) {
    for e in &r.script {
        // More touch-downs than fingers: the tracker lost a touch and found it again.
        let downs = if e.downs > e.fingers { format!(" ({} touch-downs)", e.downs) } else { String::new() };
        println!(
            "  {:6.2} s  scripted {}{} on {}: {}{downs}",
            e.start_s,
            if e.fingers == 2 { "two-finger " } else { "" },
            e.pose,
            e.segment.as_deref().unwrap_or("no segment"),
            match (e.pose.as_str(), e.detected, e.changed) {
                ("touch" | "drag", _, true) => "its segment changed",
                ("touch" | "drag", true, false) => "a touch was found, its segment did not change",
                ("touch" | "drag", false, _) => "not found",
                (_, _, true) => "its segment changed (a fault: a hover is no touch)",
                (_, true, false) => "a touch was reported, nothing changed",
                _ => "nothing happened, as it should",
            }
        );
    }
    for c in &r.changes {
        println!(
            "  {:6.2} s  frame {:5}  {} -> look {}{}",
            c.t_s,
            c.frame,
            c.segment,
            c.look,
            c.verdict.as_ref().map_or(String::new(), |v| format!("  ({v})"))
        );
    }
    if r.touches_scripted > 0 {
        println!(
            "scripted touches {}: {} detected, {} changed their segment; {} false changes, {} on hovers",
            r.touches_scripted, r.touches_detected, r.segment_changes_correct, r.false_changes, r.hover_changes
        );
        for s in &r.segments {
            println!("  {}: {} of {} touches changed it", s.segment, s.changes_correct, s.touches_scripted);
        }
        let during: usize = r.script.iter().map(|e| e.downs).sum();
        println!("touch-downs: {} ({} during scripted events)", r.touch_downs, during);
    }
    println!(
        "{} frames ({} dropped); latency IR frame -> projector p50 {:.2} ms, p99 {:.2} ms (detection p50 {:.2} ms, render p50 {:.2} ms)",
        r.frames, r.frames_dropped, r.latency_ms.p50, r.latency_ms.p99, r.detect_ms.p50, r.render_ms.p50
    );
    if let Some(c) = &r.compensate_ms {
        println!(
            "compensation: {} frames solved, p50 {:.2} ms, p99 {:.2} ms (the others showed the last solution)",
            c.frames, c.p50, c.p99
        );
    }
    if let Some(sh) = &r.shadow {
        println!(
            "the hand's soft shadow{}: {:.3} of the light kept there ({} view pixels over {} frames), the rest {:+.1} %",
            if sh.lifted { ", lifted" } else { "" },
            sh.light_kept,
            sh.shadow_px,
            sh.frames,
            100.0 * sh.rest_change
        );
        if let Some(c) = sh.clipped_fraction {
            println!("  of the projector pixels lifted, {:.1} % wanted more than white", 100.0 * c);
        }
    }
    let pictures: Vec<String> =
        r.animation.iter().chain(&r.video).map(|a| format!(" and {}", out.join(a).display())).collect();
    println!("wrote {}{}", out.join("session.json").display(), pictures.concat());
}

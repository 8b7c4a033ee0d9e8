//! What the replay did, printed: the map, the no-return decision, the
//! counts, the skipped lines and the warnings.

use std::io::Write;
use std::path::Path;

use cpm_tools::replay::{LogKind, Report, WallsKept};

use crate::args::Args;

/// A warning, on standard error and in the summary.
fn warn(text: &str) {
    println!("warning: {text}");
    eprintln!("cpm-replay: warning: {text}");
}

/// Print the summary of `report`.
pub fn print(args: &Args, report: &Report) {
    let g = report.map.geometry();
    println!(
        "log: {} ({:?}), map {} x {} cells of {} m, origin ({}, {})",
        args.log.display(),
        report.kind,
        report.map.width(),
        report.map.height(),
        g.cell_size(),
        g.origin_x(),
        g.origin_y()
    );
    println!("settings: {}", report.settings.label());
    if let Some(d) = &report.no_return {
        println!("no return: {d}");
        for w in &d.warnings {
            warn(&format!("no return: {w}"));
        }
    }
    println!(
        "pattern: {:.2} deg cone, {} m",
        report.beam_angle.to_degrees(),
        report.pattern_range
    );
    println!(
        "scans used: {}, beams: {} ({} echoes, {} cones free, {} no return freed up to a range, {} no return ignored, {} bad beams skipped, {} below min range), scans refused: {}, {}: {}",
        report.scans,
        report.beams,
        report.echoes,
        report.free_beams,
        report.free_up_to_beams,
        report.ignored_no_return,
        report.bad_beams,
        report.below_min_range,
        report.update_errors,
        skipped_what(report),
        report.skipped_lines
    );
    skipped(args, report);
    if let Some(b) = &report.input_break {
        warn(&format!(
            "{}: {b}; the map holds the {} scans before it",
            args.log.display(),
            report.scans
        ));
    }
    if let Some(p) = &report.paging {
        println!(
            "rolling window: {n} x {n} cells, {} moves, {} cells left it, {} paged out, {} paged in, {} dropped outside the map",
            p.moves,
            p.cells_left,
            p.paged_out,
            p.paged_in,
            p.dropped,
            n = p.window
        );
    }
    let per_scan = |s: f64| s / report.scans.max(1) as f64 * 1e3;
    println!(
        "time: {:.3} s whole replay ({:.3} s without baseline and wall tracking), update_scan {:.3} ms per scan",
        report.total_seconds,
        report.cpm_seconds(),
        per_scan(report.update_seconds)
    );
    let walls = |name: &str, w: WallsKept| {
        println!(
            "walls kept {name}: {:.3} ({} of {} ever-occupied cells; {} occupied at the end)",
            w.share(),
            w.kept,
            w.ever,
            w.occupied
        );
    };
    walls("cpm", report.walls);
    if let Some(w) = report.baseline_walls {
        walls("baseline", w);
    }
}

/// What [`Report::skipped_lines`] counts: bad lines of a log; a bag's
/// messages that did not decode and scans that got no pose.
fn skipped_what(report: &Report) -> &'static str {
    match report.kind {
        LogKind::Bag => "bag messages skipped (undecodable or without a pose)",
        _ => "lines skipped",
    }
}

/// The skipped lines: counts by reason, then the first `--list` (all with
/// `--verbose`).
fn skipped(args: &Args, report: &Report) {
    if report.skipped_total == 0 {
        return;
    }
    // A bag's "line" is the scan's number among the scan messages.
    let (unit, bad) = match report.kind {
        LogKind::Bag => ("scans", "bad messages"),
        _ => ("lines", "bad lines"),
    };
    println!(
        "not mapped: {} {unit} ({} {bad}, {} pose jumps, {} scans refused)",
        report.skipped_total,
        report.skipped_lines,
        report.pose_jumps.len(),
        report.update_errors
    );
    let shown = if args.verbose {
        report.skipped.len()
    } else {
        args.list.min(report.skipped.len())
    };
    for s in report.skipped.iter().take(shown) {
        println!("  {}: {s}", args.log.display());
    }
    if shown < report.skipped_total {
        println!(
            "  ... {} more (--verbose lists them all, --skipped-lines FILE writes them)",
            report.skipped_total - shown
        );
    }
}

/// Write every skipped line to `file`, one per line.
pub fn write_skipped(file: &Path, report: &Report) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", file.display());
    let mut out = std::io::BufWriter::new(std::fs::File::create(file).map_err(fail)?);
    for s in &report.skipped {
        writeln!(out, "{s}").map_err(fail)?;
    }
    if report.skipped_total > report.skipped.len() {
        writeln!(
            out,
            "# {} more not listed",
            report.skipped_total - report.skipped.len()
        )
        .map_err(fail)?;
    }
    out.flush().map_err(fail)
}

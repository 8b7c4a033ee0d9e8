//! The measurements of `docs/REALDATA.md`: both shared CARMEN logs, whole,
//! mapped by the paper's model, by a grid of settings and by the
//! ray-casting baseline (built in the same run), scored against the
//! published pictures (occupied-cell F1, one placement per log for all its
//! maps) and by the share of walls kept; the ray-caster with other
//! increments than the baseline's, to show how much those matter; then the
//! time per scan.
//!
//! ```sh
//! cargo run --release -p cpm-tools --example realdata -- --pictures docs --all
//! ```
//!
//! Run from the repository's root, with `../shared/data/carmen/` beside the
//! clone (or pass `--data DIR`).

use std::path::{Path, PathBuf};

use clap::Parser;
use cpm::{Clamp, Geometry, NoEcho};
use cpm_tools::eval::{self, Fit, Reference};
use cpm_tools::mapio::{self, Class, Occupancy, ProbabilityMap};
use cpm_tools::replay::{self, Options, Report, Settings};

#[derive(Debug, Parser)]
struct Args {
    /// Folder of the shared CARMEN logs and their pictures.
    #[arg(long, default_value = "../shared/data/carmen")]
    data: PathBuf,
    /// Cell sizes, metres.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.05")]
    cells: Vec<f32>,
    /// Ranges mapped, metres (the grid is run once per range).
    #[arg(long, value_delimiter = ',', default_value = "30")]
    ranges: Vec<f32>,
    /// Write `realdata-<log>-<map>.png` (paper, recommended, baseline at the
    /// first cell size) into this folder.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// Print every setting of the grid, not only the best ten.
    #[arg(long)]
    all: bool,
}

const LOGS: [&str; 2] = ["aces", "csail"];

/// The grid of the search: every setting with the paper's pattern (`K =
/// 1`), and the oversampled pattern (`K = 2`) with the best no-return
/// policy and clamp of that grid, over floors around the best.
fn grid(cell: f32, range: f32) -> Vec<Settings> {
    let mut out = Vec::new();
    let setting = |no_return, free_floor, occupied_floor, clamp, oversample| Settings {
        cell_size: cell,
        max_range: range,
        no_return,
        free_floor,
        occupied_floor,
        certainty_floor: None,
        clamp,
        oversample,
    };
    for no_return in [NoEcho::FreeToRange, NoEcho::FreeUpTo(5.0), NoEcho::Ignore] {
        for free_floor in [0.0, 0.3, 0.4, 0.45, 0.48] {
            for occupied_floor in [0.0, 0.1, 0.3, 0.36] {
                for clamp in [Clamp::PAPER, Clamp::new(0.01, 0.99).unwrap_or(Clamp::PAPER)] {
                    out.push(setting(no_return, free_floor, occupied_floor, clamp, 1));
                }
            }
        }
    }
    for free_floor in [0.45, 0.47, 0.48, 0.49] {
        for occupied_floor in [0.1, 0.3, 0.34, 0.36, 0.38] {
            out.push(setting(
                NoEcho::Ignore,
                free_floor,
                occupied_floor,
                Clamp::PAPER,
                2,
            ));
        }
    }
    out
}

/// The ray-caster with other log-odds increments `(free, occupied)`, to
/// show how much the baseline's textbook constants matter: a lone echo
/// below `map_server`'s 0.65 (+0.6), and `cpm`'s recommended increments
/// per reading (0.48 and 0.64 as log-odds). Not the baseline.
const RAY_VARIANTS: [(f32, f32); 3] = [(-0.4, 0.6), (-0.2, 0.6), (-0.080, 0.575)];

fn replay(log: &Path, settings: Settings, baseline: bool) -> Report {
    replay_with(
        log,
        &Options {
            settings,
            baseline,
            ..Options::default()
        },
    )
}

fn replay_with(log: &Path, options: &Options) -> Report {
    match replay::run(log, options, &mut |_, _| {}) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("realdata: {}: {e}", log.display());
            std::process::exit(1);
        }
    }
}

/// The setting recommended before the current one, kept to show why it
/// lost to the baseline.
const PREVIOUS: Settings = Settings {
    no_return: NoEcho::Ignore,
    free_floor: 0.45,
    occupied_floor: 0.1,
    oversample: 1,
    ..Settings::recommended_laser()
};

/// Cells `map_server` reads as free (`p` below 0.196).
fn free_cells(map: &dyn Occupancy) -> usize {
    let mut n = 0;
    for iy in 0..map.height() {
        for ix in 0..map.width() {
            n += usize::from(
                map.probability(ix, iy)
                    .is_some_and(|p| Class::of_probability(p) == Class::Free),
            );
        }
    }
    n
}

fn f1<M: Occupancy + ?Sized>(reference: &Reference, map: &M, fit: &Fit) -> f64 {
    eval::score(reference, map, fit).f1
}

struct Row {
    log: usize,
    cell: f32,
    range: f32,
    settings: Settings,
    f1: f64,
    walls: f64,
    ms_per_scan: f64,
}

/// The map cropped to the picture's world rectangle and shrunk by `k`
/// (a block is occupied if any cell is, else as free as its freest cell).
fn crop(map: &dyn Occupancy, fit: &Fit, reference: &Reference, k: usize) -> ProbabilityMap {
    let g = map.geometry();
    let cs = f64::from(g.cell_size());
    let (x0, y1) = (fit.offset_x, fit.offset_y);
    let x1 = x0 + reference.width() as f64 * fit.scale;
    let y0 = y1 - reference.height() as f64 * fit.scale;
    let k = k.max(1);
    let w = ((x1 - x0) / cs / k as f64).ceil().max(1.0) as usize;
    let h = ((y1 - y0) / cs / k as f64).ceil().max(1.0) as usize;
    let out_g =
        Geometry::new(g.cell_size() * k as f32, x0 as f32, y0 as f32).unwrap_or(map.geometry());
    let Ok(mut out) = ProbabilityMap::filled(w, h, out_g, 0.5) else {
        return ProbabilityMap::from_map(map);
    };
    let ix0 = ((x0 - f64::from(g.origin_x())) / cs).floor() as i64;
    let iy0 = ((y0 - f64::from(g.origin_y())) / cs).floor() as i64;
    for by in 0..h {
        for bx in 0..w {
            let (mut hi, mut lo) = (0.0f32, 1.0f32);
            for dy in 0..k {
                for dx in 0..k {
                    let ix = ix0 + (bx * k + dx) as i64;
                    let iy = iy0 + (by * k + dy) as i64;
                    let (Ok(ix), Ok(iy)) = (usize::try_from(ix), usize::try_from(iy)) else {
                        continue;
                    };
                    if let Some(p) = map.probability(ix, iy) {
                        hi = hi.max(p);
                        lo = lo.min(p);
                    }
                }
            }
            let p = if Class::of_probability(hi) == Class::Occupied {
                hi
            } else if lo > hi {
                0.5
            } else {
                lo
            };
            out.set(bx, by, p);
        }
    }
    out
}

fn picture(map: &dyn Occupancy, fit: &Fit, reference: &Reference, path: &Path) {
    for k in 1..=4 {
        let small = crop(map, fit, reference, k);
        if let Err(e) = mapio::write_png_file(&small, path) {
            eprintln!("realdata: {}: {e}", path.display());
            return;
        }
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        if size < 150_000 {
            println!(
                "wrote {} ({} x {} px, {} KB)",
                path.display(),
                small.width(),
                small.height(),
                size / 1000
            );
            return;
        }
    }
}

fn main() {
    let args = Args::parse();
    let first_cell = args.cells.first().copied().unwrap_or(0.1);
    let first_range = args.ranges.first().copied().unwrap_or(30.0);
    let mut rows: Vec<Row> = Vec::new();
    let mut baselines: Vec<(usize, f32, f32, f64, f64, f64)> = Vec::new();
    let mut timing: Vec<String> = Vec::new();
    let mut scores: Vec<String> = Vec::new();
    // (log, cell, range, variant, F1) of the ray-caster variants.
    let mut variants: Vec<(usize, f32, f32, usize, f64)> = Vec::new();
    for (li, name) in LOGS.iter().enumerate() {
        let log = args.data.join(format!("{name}-corrected.log.gz"));
        let reference = match Reference::open(&args.data.join(format!("{name}-corrected.png"))) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("realdata: {}: {e}", args.data.display());
                std::process::exit(1);
            }
        };
        // One placement per log: the better of the paper model's and the
        // baseline's fitted placements at the first cell size.
        let mut paper = Settings::paper();
        paper.cell_size = first_cell;
        paper.max_range = first_range;
        let r = replay(&log, paper, true);
        let fits = [
            r.map
                .view()
                .ok()
                .and_then(|v| eval::fit(&reference, &v).ok()),
            r.baseline
                .as_ref()
                .and_then(|b| eval::fit(&reference, b).ok()),
        ];
        let Some((fit, _)) = fits
            .into_iter()
            .flatten()
            .max_by(|a, b| a.1.f1.total_cmp(&b.1.f1))
        else {
            eprintln!("realdata: {name}: no placement found");
            std::process::exit(1);
        };
        println!(
            "{name}: placement {:.4} m/pixel, top-left ({:.2}, {:.2})",
            fit.scale, fit.offset_x, fit.offset_y
        );
        for &cell in &args.cells {
            for &range in &args.ranges {
                let mut rec = Settings::recommended_laser();
                rec.cell_size = cell;
                rec.max_range = range;
                // The baseline, in the run of the recommended setting.
                let r = replay(&log, rec, true);
                let Some(base) = r.baseline.as_ref() else {
                    continue;
                };
                let bw = r.baseline_walls.map(|w| w.share()).unwrap_or(0.0);
                let scans = r.scans.max(1) as f64;
                // Precision, recall, occupied pixels and free cells of the
                // previous recommendation, the recommended setting and the
                // baseline.
                let mut previous = PREVIOUS;
                previous.cell_size = cell;
                previous.max_range = range;
                let pr = replay(&log, previous, false);
                if let (Ok(v), Ok(pv)) = (r.map.view(), pr.map.view()) {
                    let maps: [(&str, &dyn Occupancy); 3] =
                        [("previous", &pv), ("recommended", &v), ("baseline", base)];
                    for (label, m) in maps {
                        let sc = eval::score(&reference, m, &fit);
                        scores.push(format!(
                            "| {name} | {cell} | {range} | {label} | {:.3} | {:.3} | {:.3} | {} | {} |",
                            sc.f1,
                            sc.precision,
                            sc.recall,
                            sc.map_pixels,
                            free_cells(m)
                        ));
                    }
                }
                baselines.push((
                    li,
                    cell,
                    range,
                    f1(&reference, base, &fit),
                    bw,
                    r.baseline_seconds / scans * 1e3,
                ));
                timing.push(format!(
                    "| {name} | {cell} | {range} | {:.3} | {:.3} | {:.3} | {:.3} |",
                    r.update_seconds / scans * 1e3,
                    r.baseline_seconds / scans * 1e3,
                    r.cpm_seconds(),
                    r.total_seconds
                ));
                if cell == first_cell
                    && range == first_range
                    && let Some(dir) = &args.pictures
                {
                    let p = |m: &str| dir.join(format!("realdata-{name}-{m}.png"));
                    if let Ok(v) = r.map.view() {
                        picture(&v, &fit, &reference, &p("recommended"));
                    }
                    picture(base, &fit, &reference, &p("baseline"));
                    let mut paper = Settings::paper();
                    paper.cell_size = cell;
                    paper.max_range = range;
                    let pr = replay(&log, paper, false);
                    if let Ok(v) = pr.map.view() {
                        picture(&v, &fit, &reference, &p("paper"));
                    }
                }
                for (vi, &log_odds) in RAY_VARIANTS.iter().enumerate() {
                    let r = replay_with(
                        &log,
                        &Options {
                            settings: rec,
                            baseline: true,
                            baseline_log_odds: log_odds,
                            ..Options::default()
                        },
                    );
                    if let Some(b) = r.baseline.as_ref() {
                        variants.push((li, cell, range, vi, f1(&reference, b, &fit)));
                    }
                }
                let mut settings = grid(cell, range);
                if !settings.contains(&rec) {
                    settings.push(rec);
                }
                for s in settings {
                    let r = replay(&log, s, false);
                    let Ok(view) = r.map.view() else { continue };
                    rows.push(Row {
                        log: li,
                        cell,
                        range,
                        settings: s,
                        f1: f1(&reference, &view, &fit),
                        walls: r.walls.share(),
                        ms_per_scan: r.update_seconds / r.scans.max(1) as f64 * 1e3,
                    });
                }
                eprintln!("realdata: {name} at {cell} m, {range} m done");
            }
        }
    }

    // Per setting (ignoring the cell size and range it ran at), the worst
    // margin over the baseline across logs, cell sizes and ranges.
    let base = |log: usize, cell: f32, range: f32| {
        baselines
            .iter()
            .find(|b| b.0 == log && b.1 == cell && b.2 == range)
            .map(|b| (b.3, b.4))
            .unwrap_or((0.0, 0.0))
    };
    let key = |s: &Settings| {
        let mut k = *s;
        k.cell_size = 0.0;
        k.max_range = 0.0;
        k
    };
    let mut keys: Vec<Settings> = Vec::new();
    for r in &rows {
        if !keys.contains(&key(&r.settings)) {
            keys.push(key(&r.settings));
        }
    }
    let mut ranked: Vec<(Settings, f64, f64, f64)> = keys
        .iter()
        .map(|k| {
            let mine: Vec<&Row> = rows.iter().filter(|r| key(&r.settings) == *k).collect();
            let worst = mine
                .iter()
                .map(|r| r.f1 - base(r.log, r.cell, r.range).0)
                .fold(f64::INFINITY, f64::min);
            let n = mine.len().max(1) as f64;
            let mean_f1 = mine.iter().map(|r| r.f1).sum::<f64>() / n;
            let mean_walls = mine.iter().map(|r| r.walls).sum::<f64>() / n;
            (*k, worst, mean_f1, mean_walls)
        })
        .collect();
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(b.3.total_cmp(&a.3)));

    println!("\n## Baseline\n");
    println!("| log | cell (m) | range (m) | F1 | walls kept | ms per scan |");
    println!("|---|---|---|---|---|---|");
    for b in &baselines {
        println!(
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} |",
            LOGS[b.0], b.1, b.2, b.3, b.4, b.5
        );
    }
    let show = |k: &Settings| {
        let mut cols = String::new();
        for (li, _) in LOGS.iter().enumerate() {
            for &cell in &args.cells {
                for &range in &args.ranges {
                    if let Some(r) = rows.iter().find(|r| {
                        r.log == li && r.cell == cell && r.range == range && key(&r.settings) == *k
                    }) {
                        cols += &format!(" {:.3} / {:.3} |", r.f1, r.walls);
                    }
                }
            }
        }
        cols
    };
    let mut header = String::from("| setting |");
    for name in LOGS {
        for &cell in &args.cells {
            for &range in &args.ranges {
                header += &format!(" {name} {cell} m, {range} m: F1 / walls |");
            }
        }
    }
    let cols = header.matches('|').count() - 1;
    println!("\n## Settings, best worst-case F1 margin over the baseline first\n");
    println!("{header} worst F1 − baseline |");
    println!("{}", "|---".repeat(cols + 1) + "|");
    for (i, (k, worst, _, _)) in ranked.iter().enumerate() {
        if i < 10
            || args.all
            || *k == key(&Settings::paper())
            || *k == key(&Settings::recommended_laser())
        {
            println!("| {} |{} {:+.3} |", k.label(), show(k), worst);
        }
    }
    println!(
        "\n## Precision and recall: the previous recommendation ({}), the recommended setting, the baseline\n",
        PREVIOUS.label()
    );
    println!(
        "| log | cell (m) | range (m) | map | F1 | precision | recall | occupied pixels | free cells |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for row in &scores {
        println!("{row}");
    }
    println!(
        "\n## The ray-caster with other increments (not the baseline), F1 and change from the baseline\n"
    );
    let mut header = String::from("| free, occupied log-odds |");
    for name in LOGS {
        for &cell in &args.cells {
            for &range in &args.ranges {
                header += &format!(" {name} {cell} m, {range} m |");
            }
        }
    }
    println!("{header}");
    println!("{}", "|---".repeat(header.matches('|').count() - 1) + "|");
    for (vi, (lf, lo)) in RAY_VARIANTS.iter().enumerate() {
        let mut row = format!("| {lf}, {lo} |");
        for (li, _) in LOGS.iter().enumerate() {
            for &cell in &args.cells {
                for &range in &args.ranges {
                    if let Some(v) = variants
                        .iter()
                        .find(|v| v.0 == li && v.1 == cell && v.2 == range && v.3 == vi)
                    {
                        row += &format!(" {:.3} ({:+.3}) |", v.4, v.4 - base(li, cell, range).0);
                    }
                }
            }
        }
        println!("{row}");
    }
    println!("\npaper model: {}", Settings::paper().label());
    println!(
        "recommended (cpm-tools default): {}",
        Settings::recommended_laser().label()
    );
    if let Some(best) = ranked.first() {
        println!(
            "best of this run: {} (worst margin {:+.3})",
            best.0.label(),
            best.1
        );
    }
    println!("\n## Time (recommended setting and baseline, same run)\n");
    println!(
        "| log | cell (m) | range (m) | cpm update_scan ms/scan | baseline ms/scan | cpm whole replay s | with baseline and tracking s |"
    );
    println!("|---|---|---|---|---|---|---|");
    for t in &timing {
        println!("{t}");
    }
    let slowest = rows.iter().map(|r| r.ms_per_scan).fold(0.0, f64::max);
    println!("\nslowest update_scan in the grid: {slowest:.3} ms per scan");
}

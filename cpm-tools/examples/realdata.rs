//! The measurements of `docs/REALDATA.md`: both shared CARMEN logs, whole,
//! mapped by the paper's model, by a small grid of settings and by the
//! ray-casting baseline (built in the same run), scored against the
//! published pictures on walls **and** free space; the recommended setting
//! chosen by cross-validation (chosen on one log, scored on the other, and
//! the reverse); then the finalists at every cell size, with the scans a
//! cell seen free needs before it reads free, and the time per scan.
//!
//! ```sh
//! cargo run --release -p cpm-tools --example realdata -- --pictures docs
//! ```
//!
//! Run from the repository's root, with `../shared/data/carmen/` beside the
//! clone (or pass `--data DIR`).
//!
//! # The goal and the rule that chooses
//!
//! Against the baseline on the same log and cell size: occupied F1 at
//! least the baseline's, the share of the picture's free pixels called free
//! within 2 points of the baseline's, and the share of its occupied pixels
//! called free no higher than the baseline's. A setting's *slack* on a log
//! is the least of the three margins in points (`100 · (F1 − F1_b)`,
//! `100 · (free − free_b) + 2`, `100 · (occ_b − occ)`): the goal holds
//! exactly when the slack is at least 0. On each log the setting of the
//! grid with the largest slack is chosen, and scored on the other log.
//!
//! When no setting of the grid meets the goal on a log, a second rule says
//! what a planner needs first: walls. Among the settings with occupied F1
//! at least the baseline's and no more of the picture's occupied pixels
//! called free than the baseline, the one that calls the most free pixels
//! free; chosen on each log and scored on the other in the same way.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use cpm::{Clamp, Geometry, Measurement, NoEcho, PatternSlice, PatternSpec};
use cpm_tools::HeapGrid;
use cpm_tools::baseline::RayMap;
use cpm_tools::eval::{Fit, Reference};
use cpm_tools::goal;
use cpm_tools::mapio::{self, Class, Occupancy, ProbabilityMap};
use cpm_tools::replay::{self, Options, Report, Settings, Sweeps};

#[derive(Debug, Parser)]
struct Args {
    /// Folder of the shared CARMEN logs and their pictures.
    #[arg(long, default_value = "../shared/data/carmen")]
    data: PathBuf,
    /// Cell size of the grid search, metres (coarse, to keep the search
    /// short).
    #[arg(long, default_value = "0.1")]
    sweep_cell: f32,
    /// Cell sizes the finalists are scored at, metres.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.05")]
    cells: Vec<f32>,
    /// Range mapped, metres.
    #[arg(long, default_value = "30")]
    range: f32,
    /// Write `realdata-<log>-<map>.png` (paper, recommended, baseline at the
    /// first cell size) into this folder.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// Print every setting of the grid, not only the best ten per log.
    #[arg(long)]
    all: bool,
}

const LOGS: [&str; 2] = ["aces", "csail"];

/// The setting recommended before this search, chosen on occupied F1 alone.
const OCCUPIED_ONLY: Settings = Settings {
    cell_size: 0.1,
    max_range: 30.0,
    no_return: NoEcho::Ignore,
    free_floor: 0.48,
    occupied_floor: 0.36,
    certainty_floor: None,
    clamp: Clamp::PAPER,
    oversample: 2,
};

/// The ray-caster with other log-odds increments `(free, occupied)`, to
/// show how much the baseline's textbook constants matter. Not the
/// baseline.
const RAY_VARIANTS: [(f32, f32); 2] = [(-0.4, 0.6), (-0.2, 0.6)];

fn replay_with(log: &Path, options: &Options) -> Report {
    match replay::run(log, options, &mut |_, _| {}) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("realdata: {}: {e}", log.display());
            std::process::exit(1);
        }
    }
}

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

/// Everything one map is scored on: the goal's scores and the walls kept.
#[derive(Debug, Clone, Copy, Default)]
struct Scores {
    goal: goal::Scores,
    walls: f64,
}

impl Scores {
    fn of<M: Occupancy + ?Sized>(reference: &Reference, map: &M, fit: &Fit, walls: f64) -> Self {
        Scores {
            goal: goal::Scores::of(reference, map, fit),
            walls,
        }
    }

    /// The second rule's walls-first test (see the module docs).
    fn keeps_walls(&self, base: &Scores) -> bool {
        self.goal.f1 >= base.goal.f1 && self.goal.occupied_free <= base.goal.occupied_free
    }

    /// The least margin over the goal, in points (see the module docs).
    fn slack(&self, base: &Scores) -> f64 {
        self.goal.slack(&base.goal)
    }

    fn columns(&self) -> String {
        format!(
            "{:.3} | {:.3} | {:.3} | {:.1}% | {:.2}% | {:.3}",
            self.goal.f1,
            self.goal.precision,
            self.goal.recall,
            100.0 * self.goal.free,
            100.0 * self.goal.occupied_free,
            self.walls
        )
    }
}

/// How many scans a cell seen free needs before it reads free.
#[derive(Debug, Clone, Copy, Default)]
struct Clearing {
    /// Median and 90th percentile, over the cells that read free at some
    /// point, of the scans that lowered the cell up to the first scan after
    /// which it reads free (`p` below 0.196).
    median: usize,
    p90: usize,
    /// Of the cells lowered by some scan, the share that read free at some
    /// point.
    read_free: f64,
    /// Cells `map_server` reads as free after the first 10 scans.
    free_after_10: usize,
}

impl Clearing {
    /// The table's three columns (blank if not measured).
    fn show(&self) -> String {
        if self.median == 0 {
            return " | | ".into();
        }
        format!(
            "{}, {} | {:.3} | {}",
            self.median, self.p90, self.read_free, self.free_after_10
        )
    }
}

/// Follows each cell's probability scan by scan.
struct Tracker {
    before: Vec<f32>,
    lowered: Vec<u32>,
    /// Scans lowered when the cell first read free (0: not yet).
    at_free: Vec<u32>,
    scans: usize,
    free_after_10: usize,
}

impl Tracker {
    fn new(len: usize) -> Self {
        Tracker {
            before: vec![0.5; len],
            lowered: vec![0; len],
            at_free: vec![0; len],
            scans: 0,
            free_after_10: 0,
        }
    }

    fn after_scan(&mut self, p: impl Fn(usize) -> f32) {
        for k in 0..self.before.len() {
            let now = p(k);
            let (Some(b), Some(l), Some(a)) = (
                self.before.get_mut(k),
                self.lowered.get_mut(k),
                self.at_free.get_mut(k),
            ) else {
                continue;
            };
            if now < *b {
                *l += 1;
            }
            if *a == 0 && Class::of_probability(now) == Class::Free {
                *a = (*l).max(1);
            }
            *b = now;
        }
        self.scans += 1;
        if self.scans == 10 {
            self.free_after_10 = self
                .before
                .iter()
                .filter(|&&p| Class::of_probability(p) == Class::Free)
                .count();
        }
    }

    fn finish(&self) -> Clearing {
        let mut counts: Vec<u32> = self.at_free.iter().copied().filter(|&a| a > 0).collect();
        counts.sort_unstable();
        let at = |q: f64| {
            let i = ((counts.len().saturating_sub(1)) as f64 * q).round() as usize;
            counts.get(i).copied().unwrap_or(0) as usize
        };
        let seen = self.lowered.iter().filter(|&&l| l > 0).count();
        Clearing {
            median: at(0.5),
            p90: at(0.9),
            read_free: counts.len() as f64 / seen.max(1) as f64,
            free_after_10: self.free_after_10,
        }
    }
}

/// Replays `log` scan by scan into a map shaped like `like` (the map of
/// the same settings from [`replay::run`]) and the baseline, following each
/// cell. The final map must equal `like` bit for bit: the same updates as
/// the replay's.
fn clearing(log: &Path, settings: Settings, like: &HeapGrid) -> (Clearing, Clearing) {
    let options = Options {
        settings,
        ..Options::default()
    };
    let fail = |what: &str| -> ! {
        eprintln!("realdata: {}: {what}", log.display());
        std::process::exit(1);
    };
    let Ok(kind) = replay::detect(log) else {
        fail("cannot read")
    };
    let Ok(sweeps) = Sweeps::open(log, kind, &options, false) else {
        fail("cannot read")
    };
    let (w, h, g) = (like.width(), like.height(), like.geometry());
    let Ok(mut map) = HeapGrid::<f32>::with_clamp(w, h, g, settings.clamp) else {
        fail("cannot size the map")
    };
    let Some(mut base) = RayMap::new(w, h, g) else {
        fail("cannot size the baseline")
    };
    let mut ours = Tracker::new(w * h);
    let mut theirs = Tracker::new(w * h);
    let mut values: Vec<f32> = Vec::new();
    let mut spec: Option<PatternSpec> = None;
    for sweep in sweeps {
        let Ok(sweep) = sweep else { continue };
        if spec.is_none() {
            // The pattern `replay::run` maps with.
            let table = replay::pattern_table(
                &settings,
                sweep.aperture,
                sweep.max_reading,
                options.min_range,
            );
            let Ok((s, v)) = table else {
                fail("cannot build the pattern")
            };
            values = v;
            spec = Some(s);
        }
        let Some(s) = spec.as_ref() else { continue };
        let Ok(mut pattern) = PatternSlice::restore(s, &values) else {
            fail("cannot restore the pattern")
        };
        if pattern
            .limit_trust(settings.free_floor, settings.occupied_floor)
            .is_err()
        {
            fail("bad floors");
        }
        let range = s.fov.max_range();
        {
            let Ok(mut view) = map.view_mut() else {
                fail("view")
            };
            if let Some((pose, start, step)) = sweep.fan {
                let _ = view.update_scan(&pattern, pose, start, step, &sweep.readings);
            } else {
                for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                    let _ = view.update(&pattern, *b, m);
                }
            }
        }
        for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
            if let Measurement::Range(r) = m {
                base.update(*b, r.min(range), r < range);
            }
        }
        let Ok(view) = map.view() else { fail("view") };
        ours.after_scan(|k| view.probability(k % w, k / w).unwrap_or(0.5));
        theirs.after_scan(|k| base.probability(k % w, k / w).unwrap_or(0.5));
    }
    let (Ok(a), Ok(b)) = (map.view(), like.view()) else {
        fail("view")
    };
    if a.cells() != b.cells() {
        fail("the scan-by-scan replay differs from replay::run");
    }
    (ours.finish(), theirs.finish())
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

/// A log, its picture and its placement.
struct Log {
    name: &'static str,
    path: PathBuf,
    reference: Reference,
    fit: Fit,
}

fn open(data: &Path, name: &'static str, cell: f32, range: f32) -> Log {
    let path = data.join(format!("{name}-corrected.log.gz"));
    let reference = match Reference::open(&data.join(format!("{name}-corrected.png"))) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("realdata: {}: {e}", data.display());
            std::process::exit(1);
        }
    };
    // One placement per log: the better of the paper model's and the
    // baseline's fitted placements at the search's cell size.
    let fit = match goal::placement(&path, &reference, cell, range) {
        Ok(Some(fit)) => fit,
        Ok(None) => {
            eprintln!("realdata: {name}: no placement found");
            std::process::exit(1);
        }
        Err(e) => {
            eprintln!("realdata: {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    println!(
        "{name}: placement {:.4} m/pixel, top-left ({:.2}, {:.2})",
        fit.scale, fit.offset_x, fit.offset_y
    );
    Log {
        name,
        path,
        reference,
        fit,
    }
}

/// The settings without their cell size and range, to compare across runs.
fn key(s: &Settings) -> Settings {
    Settings {
        cell_size: 0.0,
        max_range: 0.0,
        ..*s
    }
}

fn at(s: &Settings, cell: f32, range: f32) -> Settings {
    Settings {
        cell_size: cell,
        max_range: range,
        ..*s
    }
}

fn main() {
    let started = Instant::now();
    let args = Args::parse();
    let (cell, range) = (args.sweep_cell, args.range);
    let logs: Vec<Log> = LOGS
        .iter()
        .map(|n| open(&args.data, n, cell, range))
        .collect();

    // The baseline and the grid at the search's cell size.
    let mut base: Vec<Scores> = Vec::new();
    let mut rows: Vec<Vec<(Settings, Scores)>> = Vec::new();
    let settings = replay::search_grid(cell, range);
    let search_started = Instant::now();
    for log in &logs {
        let r = replay(&log.path, at(&OCCUPIED_ONLY, cell, range), true);
        let Some(b) = r.baseline.as_ref() else {
            eprintln!("realdata: no baseline");
            std::process::exit(1);
        };
        let bw = r.baseline_walls.map(|w| w.share()).unwrap_or(0.0);
        base.push(Scores::of(&log.reference, b, &log.fit, bw));
        let mut mine = Vec::new();
        for s in &settings {
            let r = replay(&log.path, *s, false);
            let Ok(v) = r.map.view() else { continue };
            mine.push((
                *s,
                Scores::of(&log.reference, &v, &log.fit, r.walls.share()),
            ));
        }
        eprintln!("realdata: {} searched", log.name);
        rows.push(mine);
    }
    let search_seconds = search_started.elapsed().as_secs_f64();

    println!(
        "\n## The grid at {cell} m: {} settings per log, best slack first\n",
        settings.len()
    );
    println!("slack: the least margin over the goal in points; >= 0 meets it on that log\n");
    for (li, log) in logs.iter().enumerate() {
        println!(
            "### {} (baseline: F1 {})\n",
            log.name,
            base.get(li).map(Scores::columns).unwrap_or_default()
        );
        println!(
            "| setting | F1 | precision | recall | free called free | occupied called free | walls kept | slack here | slack on the other log |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        let Some(mine) = rows.get(li) else { continue };
        let other = rows.get(1 - li);
        let mut ranked: Vec<&(Settings, Scores)> = mine.iter().collect();
        let b = base.get(li).copied().unwrap_or_default();
        let ob = base.get(1 - li).copied().unwrap_or_default();
        ranked.sort_by(|x, y| y.1.slack(&b).total_cmp(&x.1.slack(&b)));
        for (i, (s, sc)) in ranked.iter().enumerate() {
            if i >= 10 && !args.all {
                break;
            }
            let there = other
                .and_then(|o| o.iter().find(|(t, _)| key(t) == key(s)))
                .map(|(_, t)| format!("{:+.2}", t.slack(&ob)))
                .unwrap_or_default();
            println!(
                "| {} | {} | {:+.2} | {there} |",
                s.label(),
                sc.columns(),
                sc.slack(&b)
            );
        }
        println!();
    }

    // Cross-validation: chosen on one log, scored on the other.
    println!("## Cross-validation at {cell} m\n");
    println!(
        "| rule | chosen on | setting | slack there | scored on | F1 (baseline) | free called free (baseline) | occupied called free (baseline) | slack |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut chosen: Vec<(String, Settings)> = Vec::new();
    for rule in ["goal", "walls first"] {
        for (li, log) in logs.iter().enumerate() {
            let oi = 1 - li;
            let (Some(mine), Some(other), Some(b), Some(ob)) =
                (rows.get(li), rows.get(oi), base.get(li), base.get(oi))
            else {
                continue;
            };
            let pick = if rule == "goal" {
                mine.iter()
                    .max_by(|x, y| x.1.slack(b).total_cmp(&y.1.slack(b)))
            } else {
                mine.iter()
                    .filter(|x| x.1.keeps_walls(b))
                    .max_by(|x, y| x.1.goal.free.total_cmp(&y.1.goal.free))
            };
            let Some((s, sc)) = pick else {
                continue;
            };
            if let Some((_, t)) = other.iter().find(|(t, _)| key(t) == key(s)) {
                println!(
                    "| {rule} | {} | {} | {:+.2} | {} | {:.3} ({:.3}) | {:.1}% ({:.1}%) | {:.2}% ({:.2}%) | {:+.2} |",
                    log.name,
                    s.label(),
                    sc.slack(b),
                    LOGS.get(oi).unwrap_or(&""),
                    t.goal.f1,
                    ob.goal.f1,
                    100.0 * t.goal.free,
                    100.0 * ob.goal.free,
                    100.0 * t.goal.occupied_free,
                    100.0 * ob.goal.occupied_free,
                    t.slack(ob)
                );
            }
            if !chosen.iter().any(|(_, c)| key(c) == key(s)) {
                chosen.push((format!("{rule}, chosen on {}", log.name), *s));
            }
        }
    }
    println!("\nsearch: {search_seconds:.0} s\n");

    // The finalists at every cell size.
    let recommended = Settings::recommended_laser();
    let mut finalists: Vec<(String, Settings)> = vec![
        ("paper".into(), Settings::paper()),
        ("previous (occupied F1 only)".into(), OCCUPIED_ONLY),
    ];
    if key(&recommended) != key(&OCCUPIED_ONLY) {
        finalists.push(("recommended".into(), recommended));
    }
    for (label, c) in &chosen {
        if !finalists.iter().any(|(_, f)| key(f) == key(c)) {
            finalists.push((label.clone(), *c));
        }
    }
    println!("## Finalists and the baseline, whole logs, {range} m\n");
    println!(
        "| log | cell | map | F1 | precision | recall | free called free | occupied called free | walls kept | scans to read free (median, p90) | seen free that read free | free cells after 10 scans | ms per scan |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for log in &logs {
        for (ci, &c) in args.cells.iter().enumerate() {
            let mut base_row = String::new();
            for (label, s) in &finalists {
                let s = at(s, c, range);
                let r = replay(&log.path, s, true);
                let Ok(v) = r.map.view() else { continue };
                let sc = Scores::of(&log.reference, &v, &log.fit, r.walls.share());
                // Followed scan by scan at the search's cell size only (a
                // pass over the whole map per scan).
                let (ours, theirs) = if c == cell {
                    clearing(&log.path, s, &r.map)
                } else {
                    (Clearing::default(), Clearing::default())
                };
                let (ours, theirs) = (ours.show(), theirs.show());
                let scans = r.scans.max(1) as f64;
                println!(
                    "| {} | {c} | {label} | {} | {ours} | {:.3} |",
                    log.name,
                    sc.columns(),
                    r.update_seconds / scans * 1e3
                );
                if base_row.is_empty()
                    && let Some(b) = r.baseline.as_ref()
                {
                    let bw = r.baseline_walls.map(|w| w.share()).unwrap_or(0.0);
                    let bs = Scores::of(&log.reference, b, &log.fit, bw);
                    base_row = format!(
                        "| {} | {c} | baseline | {} | {theirs} | {:.3} |",
                        log.name,
                        bs.columns(),
                        r.baseline_seconds / scans * 1e3
                    );
                }
                if ci == 0
                    && let Some(dir) = &args.pictures
                {
                    let p = |m: &str| dir.join(format!("realdata-{}-{m}.png", log.name));
                    if label == "paper" {
                        picture(&v, &log.fit, &log.reference, &p("paper"));
                        if let Some(b) = r.baseline.as_ref() {
                            picture(b, &log.fit, &log.reference, &p("baseline"));
                        }
                    } else if key(&s) == key(&recommended) {
                        picture(&v, &log.fit, &log.reference, &p("recommended"));
                    }
                }
            }
            println!("{base_row}");
        }
    }

    println!("\n## The ray-caster with other increments (not the baseline), {cell} m\n");
    println!(
        "| log | free, occupied log-odds | F1 | precision | recall | free called free | occupied called free | walls kept |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for log in &logs {
        for &(lf, lo) in &RAY_VARIANTS {
            let r = replay_with(
                &log.path,
                &Options {
                    settings: at(&OCCUPIED_ONLY, cell, range),
                    baseline: true,
                    baseline_log_odds: (lf, lo),
                    ..Options::default()
                },
            );
            if let Some(b) = r.baseline.as_ref() {
                let bw = r.baseline_walls.map(|w| w.share()).unwrap_or(0.0);
                let s = Scores::of(&log.reference, b, &log.fit, bw);
                println!("| {} | {lf}, {lo} | {} |", log.name, s.columns());
            }
        }
    }
    println!("\npaper model: {}", Settings::paper().label());
    println!("recommended (cpm-tools default): {}", recommended.label());
    println!("whole run: {:.0} s", started.elapsed().as_secs_f64());
}

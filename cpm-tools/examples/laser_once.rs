//! The single-pass laser scan (`cpm::ScanFusion::OncePerCell`) on both
//! shared CARMEN logs, whole, against the per-beam path (`update_scan`) and
//! the ray-casting baseline, at the recommended laser setting
//! (`Settings::recommended_laser`, chosen by cross-validation on the
//! per-beam path) and the paper's model; scored as `examples/realdata.rs`
//! scores (occupied F1, the share of the picture's free pixels called
//! free, of its occupied pixels called free), with its goal and slack.
//! The default is chosen by cross-validation: on each log the fusion with
//! the larger slack against the baseline, scored on the other log.
//!
//! ```sh
//! cargo run --release -p cpm-tools --example laser_once
//! ```
//!
//! Run from the repository's root, with `../shared/data/carmen/` beside the
//! clone (or pass `--data DIR`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use cpm::{CellSlot, Clamp, OnePassScratch, PatternSlice, PatternSpec, ScanFusion};
use cpm_tools::HeapGrid;
use cpm_tools::eval::{Fit, Reference};
use cpm_tools::goal::{self, Scores};
use cpm_tools::replay::{self, Options, Report, Settings, Sweeps};

#[derive(Debug, Parser)]
struct Args {
    /// Folder of the shared CARMEN logs and their pictures.
    #[arg(long, default_value = "../shared/data/carmen")]
    data: PathBuf,
    /// Cell sizes, metres.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.05")]
    cells: Vec<f32>,
    /// Range mapped, metres.
    #[arg(long, default_value = "30")]
    range: f32,
    /// Also search `examples/realdata.rs`'s grid of 120 settings at this
    /// cell size for each fusion, and cross-validate setting and fusion.
    #[arg(long)]
    search: Option<f32>,
}

fn describe(s: &Settings) -> String {
    format!(
        "{:?} free {:.2} occ {:.2} clamp {} x{}",
        s.no_return,
        s.free_floor,
        s.occupied_floor,
        if s.clamp == Clamp::PAPER {
            "paper"
        } else {
            "0.01"
        },
        s.oversample
    )
}

/// The setting of the grid with the largest slack (the first of equals).
fn best_of(rows: &[(Scores, f64)]) -> usize {
    let mut out = 0;
    let mut top = f64::NEG_INFINITY;
    for (k, (_, sl)) in rows.iter().enumerate() {
        if *sl > top {
            top = *sl;
            out = k;
        }
    }
    out
}

const LOGS: [&str; 2] = ["aces", "csail"];

fn fail(what: &str) -> ! {
    eprintln!("laser_once: {what}");
    std::process::exit(1);
}

fn replay(log: &Path, settings: Settings, baseline: bool) -> Report {
    let options = Options {
        settings,
        baseline,
        ..Options::default()
    };
    replay::run(log, &options, &mut |_, _| {}).unwrap_or_else(|e| fail(&e.to_string()))
}

/// A log, its picture and the placement `examples/realdata.rs` finds at
/// 10 cm: the better of the paper model's and the baseline's fits.
fn open(args: &Args, name: &str) -> (PathBuf, Reference, Fit) {
    let path = args.data.join(format!("{name}-corrected.log.gz"));
    let reference = Reference::open(&args.data.join(format!("{name}-corrected.png")))
        .unwrap_or_else(|e| fail(&e.to_string()));
    let fit = goal::placement(&path, &reference, 0.1, args.range)
        .unwrap_or_else(|e| fail(&e.to_string()))
        .unwrap_or_else(|| fail("no placement"));
    (path, reference, fit)
}

/// The log replayed scan by scan with `fusion`'s rule into a map shaped
/// like `like`; the seconds spent in the scans.
fn map_log(log: &Path, settings: Settings, like: &HeapGrid, once: bool) -> (HeapGrid, f64, usize) {
    let options = Options {
        settings,
        ..Options::default()
    };
    let kind = replay::detect(log).unwrap_or_else(|_| fail("cannot read"));
    let sweeps = Sweeps::open(log, kind, &options, false).unwrap_or_else(|_| fail("cannot read"));
    let (w, h, g) = (like.width(), like.height(), like.geometry());
    let mut map = HeapGrid::<f32>::with_clamp(w, h, g, settings.clamp)
        .unwrap_or_else(|_| fail("cannot size the map"));
    let mut index = vec![0u32; w * h];
    let mut list = vec![CellSlot::EMPTY; w * h];
    let mut values: Vec<f32> = Vec::new();
    let mut spec: Option<PatternSpec> = None;
    let (mut seconds, mut fused) = (0.0, 0usize);
    for sweep in sweeps {
        let Ok(sweep) = sweep else { continue };
        if spec.is_none() {
            // The pattern `replay::run` maps with.
            let (s, v) = replay::pattern_table(
                &settings,
                sweep.aperture,
                sweep.max_reading,
                options.min_range,
            )
            .unwrap_or_else(|e| fail(&e.to_string()));
            values = v;
            spec = Some(s);
        }
        let Some(s) = spec.as_ref() else { continue };
        let mut pattern = PatternSlice::restore(s, &values).unwrap_or_else(|_| fail("pattern"));
        pattern
            .limit_trust(settings.free_floor, settings.occupied_floor)
            .unwrap_or_else(|_| fail("bad floors"));
        let mut view = map.view_mut().unwrap_or_else(|_| fail("view"));
        let t = Instant::now();
        if let Some((pose, start, step)) = sweep.fan {
            let fusion = if once {
                ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut list))
            } else {
                ScanFusion::PerBeam
            };
            if let Ok(u) =
                view.update_scan_with(&pattern, pose, (start, step), &sweep.readings, fusion)
            {
                fused += u.updated;
            }
        } else {
            for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                if let Ok(u) = view.update(&pattern, *b, m) {
                    fused += u.updated;
                }
            }
        }
        seconds += t.elapsed().as_secs_f64();
    }
    (map, seconds, fused)
}

fn main() {
    let args = Args::parse();
    let started = Instant::now();
    println!(
        "{:<6} {:>5} {:<18} {:>7} {:>7} {:>7} {:>7} {:>9} {:>12}",
        "log", "cell", "map", "F1", "free", "occ.fr", "slack", "ms/scan", "fuses/scan"
    );
    // slack[cell][log][fusion]
    let mut slack = vec![[[0.0f64; 2]; 2]; args.cells.len()];
    for (li, name) in LOGS.iter().enumerate() {
        let (path, reference, fit) = open(&args, name);
        for (ci, &cell) in args.cells.iter().enumerate() {
            for (label, base_settings) in [
                ("recommended", Settings::recommended_laser()),
                ("paper", Settings::paper()),
            ] {
                let settings = Settings {
                    cell_size: cell,
                    max_range: args.range,
                    ..base_settings
                };
                let r = replay(&path, settings, true);
                let b = r.baseline.as_ref().unwrap_or_else(|| fail("no baseline"));
                let base = Scores::of(&reference, b, &fit);
                if label == "recommended" {
                    println!(
                        "{name:<6} {:>5} {:<18} {:>7.3} {:>6.1}% {:>6.1}% {:>7} {:>9} {:>12}",
                        format!("{}cm", (cell * 100.0).round()),
                        "baseline",
                        base.f1,
                        100.0 * base.free,
                        100.0 * base.occupied_free,
                        "",
                        "",
                        ""
                    );
                }
                for (fi, once) in [false, true].into_iter().enumerate() {
                    let (map, seconds, fused) = map_log(&path, settings, &r.map, once);
                    let v = map.view().unwrap_or_else(|_| fail("view"));
                    if !once {
                        let like = r.map.view().unwrap_or_else(|_| fail("view"));
                        if v.cells() != like.cells() {
                            fail("the per-beam replay differs from replay::run");
                        }
                    }
                    let s = Scores::of(&reference, &v, &fit);
                    let k = s.slack(&base);
                    if label == "recommended" {
                        slack[ci][li][fi] = k;
                    }
                    println!(
                        "{name:<6} {:>5} {:<18} {:>7.3} {:>6.1}% {:>6.1}% {:>+7.1} {:>9.2} {:>12.0}",
                        format!("{}cm", (cell * 100.0).round()),
                        format!("{label} {}", if once { "once" } else { "per beam" }),
                        s.f1,
                        100.0 * s.free,
                        100.0 * s.occupied_free,
                        k,
                        1e3 * seconds / r.scans.max(1) as f64,
                        fused as f64 / r.scans.max(1) as f64,
                    );
                }
            }
        }
    }
    // Cross-validation: chosen on one log (larger slack), scored on the other.
    for (ci, &cell) in args.cells.iter().enumerate() {
        for (train, test) in [(0, 1), (1, 0)] {
            let s = slack[ci][train];
            let pick = usize::from(s[1] > s[0]);
            let name = ["per beam", "once"][pick];
            println!(
                "cross-validation {}cm: chosen on {} ({name}: {:+.1} vs {:+.1}), scored on {}: {name} {:+.1}, the other {:+.1}",
                (cell * 100.0).round(),
                LOGS[train],
                s[pick],
                s[1 - pick],
                LOGS[test],
                slack[ci][test][pick],
                slack[ci][test][1 - pick],
            );
        }
    }
    if let Some(cell) = args.search {
        search(&args, cell);
    }
    println!("done in {:.0} s", started.elapsed().as_secs_f64());
}

/// The grid for each fusion on each log; cross-validation of the setting
/// for each fusion, and of the fusion with its setting.
fn search(args: &Args, cell: f32) {
    let settings = replay::search_grid(cell, args.range);
    // table[log][fusion][setting]
    let mut table = vec![vec![Vec::new(); 2]; 2];
    for (li, name) in LOGS.iter().enumerate() {
        let (path, reference, fit) = open(args, name);
        let like = replay(
            &path,
            Settings {
                cell_size: cell,
                max_range: args.range,
                ..Settings::recommended_laser()
            },
            true,
        );
        let b = like
            .baseline
            .as_ref()
            .unwrap_or_else(|| fail("no baseline"));
        let base = Scores::of(&reference, b, &fit);
        for s in &settings {
            for (fi, once) in [false, true].into_iter().enumerate() {
                let (map, _, _) = map_log(&path, *s, &like.map, once);
                let v = map.view().unwrap_or_else(|_| fail("view"));
                let sc = Scores::of(&reference, &v, &fit);
                table[li][fi].push((sc, sc.slack(&base)));
            }
        }
        eprintln!("laser_once: {name} searched");
        for (fi, fusion) in ["per beam", "once"].iter().enumerate() {
            let k = best_of(&table[li][fi]);
            let Some(&(sc, sl)) = table[li][fi].get(k) else {
                fail("empty grid")
            };
            println!(
                "search {}cm {name}: best {fusion}: {} F1 {:.3} free {:.1}% occ.fr {:.1}% slack {:+.1}",
                (cell * 100.0).round(),
                describe(&settings[k]),
                sc.f1,
                100.0 * sc.free,
                100.0 * sc.occupied_free,
                sl
            );
        }
    }
    let best = |li: usize, fis: &[usize]| -> (usize, usize) {
        let mut out = (0, 0);
        let mut top = f64::NEG_INFINITY;
        for &fi in fis {
            for (k, (_, sl)) in table[li][fi].iter().enumerate() {
                if *sl > top {
                    top = *sl;
                    out = (fi, k);
                }
            }
        }
        out
    };
    for (train, test) in [(0, 1), (1, 0)] {
        for (fis, what) in [
            (&[0][..], "per beam"),
            (&[1][..], "once"),
            (&[0, 1][..], "either"),
        ] {
            let (fi, k) = best(train, fis);
            let (sc, sl) = table[test][fi][k];
            println!(
                "search cross-validation {}cm, {what}: chosen on {}: {} {}, scored on {}: F1 {:.3} free {:.1}% occ.fr {:.1}% slack {:+.1}",
                (cell * 100.0).round(),
                LOGS[train],
                ["per beam", "once"][fi],
                describe(&settings[k]),
                LOGS[test],
                sc.f1,
                100.0 * sc.free,
                100.0 * sc.occupied_free,
                sl
            );
        }
    }
}

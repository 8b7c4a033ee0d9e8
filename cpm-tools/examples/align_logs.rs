//! The measurements of `docs/FRAMES.md` on real logs: each shared CARMEN log
//! is split into two robots (its first and second half of scans); robot A
//! maps in the log's frame, robot B in a frame of its own, placed by a
//! random rigid transform (any heading, a translation up to the log map's
//! size on each axis). The transform is estimated from the two maps alone
//! (`cpm_tools::align::estimate`), B is merged into the team map through it
//! (`GridViewMut::merge_transformed`), and the team map is scored against
//! the published picture beside the map of the whole log in one frame.
//!
//! ```sh
//! cargo run --release -p cpm-tools --example align_logs -- --trials 100
//! ```
//!
//! Run from the repository's root, with `../shared/data/carmen/` beside the
//! clone (or pass `--data DIR`).

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use cpm::{
    FieldOfView, Geometry, GridViewMut, Measurement, NoEcho, PatternSlice, PatternSpec, Pose,
};
use cpm_tools::align::{Params, Refusal, estimate};
use cpm_tools::eval::{self, Reference};
use cpm_tools::mapio::{Class, Occupancy};
use cpm_tools::replay::{LogKind, Options, Settings, Sweep, Sweeps};
use cpm_tools::{Bounds, HeapGrid};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Parser)]
struct Args {
    /// Folder of the shared CARMEN logs and their pictures.
    #[arg(long, default_value = "../shared/data/carmen")]
    data: PathBuf,
    /// Random transforms per log.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Seed of the transforms.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Cell size of robot A's map and of the team map, metres.
    #[arg(long, default_value_t = 0.1)]
    cell: f32,
    /// Cell size of robot B's map, metres (another than A's: a rescaled
    /// merge).
    #[arg(long, default_value_t = 0.1)]
    cell_b: f32,
    /// Print every estimate.
    #[arg(long)]
    verbose: bool,
}

const LOGS: [&str; 2] = ["aces", "csail"];

/// An accepted estimate is a false merge beyond this error at the centre
/// of B's walls, metres, or heading error, degrees.
const WRONG_M: f32 = 0.5;
const WRONG_DEG: f32 = 2.0;

/// The pose of frame `t`'s points in the frame `t` is placed in, inverted:
/// `inverse(t) ∘ t` is the identity.
fn inverse(t: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(-(c * t.x + s * t.y), s * t.x - c * t.y, -t.theta)
}

fn apply(t: Pose, (x, y): (f32, f32)) -> (f32, f32) {
    let (s, c) = t.theta.sin_cos();
    (c * x - s * y + t.x, s * x + c * y + t.y)
}

fn compose(t: Pose, p: Pose) -> Pose {
    let (x, y) = apply(t, (p.x, p.y));
    Pose::new(x, y, p.theta + t.theta)
}

fn turn(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// The sweeps seen from frame `t`'s inverse: poses of the log frame
/// expressed in a frame placed at `t` in it.
fn moved(sweeps: &[Sweep], t: Pose) -> Vec<Sweep> {
    let inv = inverse(t);
    sweeps
        .iter()
        .map(|s| Sweep {
            line: s.line,
            timestamp: s.timestamp,
            pose: compose(inv, s.pose),
            beams: s.beams.iter().map(|b| compose(inv, *b)).collect(),
            readings: s.readings.clone(),
            fan: s.fan.map(|(p, a, i)| (compose(inv, p), a, i)),
            aperture: s.aperture,
            max_reading: s.max_reading,
        })
        .collect()
}

/// Map `sweeps` with the recommended laser setting at `cell` metres on a
/// grid of their own bounds (1 m margin), or on `geometry` if given.
fn map(
    sweeps: &[Sweep],
    cell: f32,
    on: Option<(Geometry, usize, usize)>,
) -> Result<HeapGrid, Box<dyn std::error::Error>> {
    let settings = Settings {
        cell_size: cell,
        ..Settings::recommended_laser()
    };
    let first = sweeps.first().ok_or("no scans")?;
    let range = settings.max_range.min(first.max_reading);
    let (geometry, w, h) = match on {
        Some(g) => g,
        None => {
            let mut bounds = Bounds::new();
            for s in sweeps {
                for (b, m) in s.beams.iter().zip(&s.readings) {
                    let reach = match *m {
                        Measurement::Range(r) if r.is_finite() && r >= 0.0 => r.min(range),
                        _ => 0.0,
                    };
                    bounds.add_beam(*b, 0.0, reach);
                }
            }
            bounds.grid(cell, 1.0)?
        }
    };
    let fov = FieldOfView::new(range, first.aperture, Options::default().min_range)?
        .with_no_echo(NoEcho::Ignore)?
        .with_no_return_at(first.max_reading.max(range))?;
    let spec = PatternSpec::new(fov, cell, settings.oversample);
    let mut values = vec![0.0f32; spec.capacity()];
    PatternSlice::build(&spec, &mut values)?;
    let mut pattern = PatternSlice::restore(&spec, &values)?;
    pattern.limit_trust(settings.free_floor, settings.occupied_floor)?;
    let mut grid = HeapGrid::with_clamp(w, h, geometry, settings.clamp)?;
    {
        let mut view = grid.view_mut()?;
        for s in sweeps {
            if let Some((pose, start, inc)) = s.fan {
                // A scan refused by the core changes nothing; count none.
                let _ = view.update_scan(&pattern, pose, start, inc, &s.readings);
            }
        }
    }
    Ok(grid)
}

/// Mean of the occupied cells' centres, in the map's frame.
fn wall_centre(m: &HeapGrid) -> (f32, f32) {
    let g = m.geometry();
    let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0usize);
    for iy in 0..m.height() {
        for ix in 0..m.width() {
            if m.probability(ix, iy).map(Class::of_probability) == Some(Class::Occupied) {
                sx += f64::from(g.origin_x()) + (ix as f64 + 0.5) * f64::from(g.cell_size());
                sy += f64::from(g.origin_y()) + (iy as f64 + 0.5) * f64::from(g.cell_size());
                n += 1;
            }
        }
    }
    let n = n.max(1) as f64;
    ((sx / n) as f32, (sy / n) as f32)
}

/// A team map on `shape`: A's map at the identity, B's through `frame`.
fn team(
    shape: (Geometry, usize, usize),
    a: &HeapGrid,
    b: &HeapGrid,
    frame: Pose,
) -> Result<HeapGrid, Box<dyn std::error::Error>> {
    let mut t = HeapGrid::with_clamp(shape.1, shape.2, shape.0, Settings::default().clamp)?;
    {
        let mut v: GridViewMut<'_> = t.view_mut()?;
        v.merge_transformed(&a.view()?, Pose::new(0.0, 0.0, 0.0))?;
        v.merge_transformed(&b.view()?, frame)?;
    }
    Ok(t)
}

/// CPU seconds this thread has run (Linux: `/proc/thread-self/stat`, in
/// clock ticks of 10 ms), so that a shared machine's load does not count;
/// `None` elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the command's closing parenthesis; utime and stime are
    // the 14th and 15th of the line.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn percentile(v: &mut [f32], q: f32) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_unstable_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let params = Params::default();
    let started = Instant::now();
    println!(
        "{} random transforms per log, seed {}, A at {} m, B at {} m, team map at {} m\n",
        args.trials, args.seed, args.cell, args.cell_b, args.cell
    );
    let mut summary = Vec::new();
    let mut quality = Vec::new();
    for (k, name) in LOGS.iter().enumerate() {
        let log = args.data.join(format!("{name}-corrected.log.gz"));
        let picture = args.data.join(format!("{name}-corrected.png"));
        let sweeps: Vec<Sweep> = Sweeps::open(&log, LogKind::Carmen, &Options::default(), false)?
            .collect::<Result<_, _>>()?;
        let half = sweeps.len() / 2;
        let (first, second) = sweeps.split_at(half);
        // The whole log in one frame: the reference of the team map.
        let whole = map(&sweeps, args.cell, None)?;
        let shape = (whole.geometry(), whole.width(), whole.height());
        let reference = Reference::open(&picture)?;
        let (fit, single) = eval::fit(&reference, &whole)?;
        let a = map(first, args.cell, None)?;
        // B in the log frame, to place the "true transform" team map.
        let b_log = map(second, args.cell_b, None)?;
        let true_team = team(shape, &a, &b_log, Pose::new(0.0, 0.0, 0.0))?;
        let true_f1 = eval::score(&reference, &true_team, &fit).f1;
        let size = (shape.1.max(shape.2) as f32) * args.cell;
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed.wrapping_add(k as u64));
        let (mut ok, mut wrong) = (0usize, 0usize);
        let mut refusals: Vec<Refusal> = Vec::new();
        let (mut dts, mut dhs, mut secs, mut f1s) = (vec![], vec![], vec![], vec![]);
        let mut nodes = Vec::new();
        let mut bytes = 0usize;
        let mut cpu_total = 0.0f64;
        for _ in 0..args.trials {
            let truth = Pose::new(
                rng.random_range(-size..size),
                rng.random_range(-size..size),
                rng.random_range(0.0..std::f32::consts::TAU),
            );
            let b = map(&moved(second, truth), args.cell_b, None)?;
            let t = Instant::now();
            let cpu = cpu_seconds();
            let got = estimate(&a, &b, &params);
            secs.push(t.elapsed().as_secs_f32());
            if let (Some(c0), Some(c1)) = (cpu, cpu_seconds()) {
                cpu_total += c1 - c0;
            }
            if args.verbose {
                eprintln!(
                    "{name}: {:.2} s: {got:?} (truth {truth:?})",
                    t.elapsed().as_secs_f32()
                );
            }
            match got {
                Ok(e) => {
                    let c = wall_centre(&b);
                    let (p, q) = (apply(e.frame, c), apply(truth, c));
                    let dt = (p.0 - q.0).hypot(p.1 - q.1);
                    let dh = turn(e.frame.theta, truth.theta).to_degrees();
                    nodes.push(e.nodes as f32);
                    bytes = bytes.max(e.bytes);
                    if dt > WRONG_M || dh > WRONG_DEG {
                        wrong += 1;
                        eprintln!(
                            "{name}: false merge: {e:?} against {truth:?} ({dt:.2} m, {dh:.2}°)"
                        );
                    } else {
                        ok += 1;
                        dts.push(dt);
                        dhs.push(dh);
                        f1s.push(
                            eval::score(&reference, &team(shape, &a, &b, e.frame)?, &fit).f1 as f32,
                        );
                    }
                }
                Err(r) => refusals.push(r),
            }
        }
        let n = args.trials as f32;
        let kinds = |f: fn(&Refusal) -> bool| refusals.iter().filter(|r| f(r)).count();
        summary.push(format!(
            "| {name} | {} | {:.0}% | {:.0}% | {:.0}% ({} ambiguous, {} too little overlap, {} disagree, {} other) | {:.3} / {:.3} / {:.3} | {:.2} / {:.2} / {:.2} | {:.2} / {:.2} | {:.2} | {:.0} | {:.1} |",
            args.trials,
            100.0 * ok as f32 / n,
            100.0 * wrong as f32 / n,
            100.0 * refusals.len() as f32 / n,
            kinds(|r| matches!(r, Refusal::Ambiguous { .. })),
            kinds(|r| matches!(r, Refusal::TooLittleOverlap { .. })),
            kinds(|r| matches!(r, Refusal::Disagree { .. })),
            kinds(|r| !matches!(r, Refusal::Ambiguous { .. } | Refusal::TooLittleOverlap { .. } | Refusal::Disagree { .. })),
            percentile(&mut dts.clone(), 0.5),
            percentile(&mut dts.clone(), 0.95),
            percentile(&mut dts, 1.0),
            percentile(&mut dhs.clone(), 0.5),
            percentile(&mut dhs.clone(), 0.95),
            percentile(&mut dhs, 1.0),
            percentile(&mut secs.clone(), 0.5),
            percentile(&mut secs, 1.0),
            cpu_total / n as f64,
            percentile(&mut nodes, 0.5),
            bytes as f64 / 1e6,
        ));
        quality.push(format!(
            "| {name} | {:.3} | {:.3} | {:.3} / {:.3} |",
            single.f1,
            true_f1,
            percentile(&mut f1s.clone(), 0.5),
            percentile(&mut f1s, 0.0),
        ));
    }
    println!(
        "| log | transforms | merged right | false merges | refused | translation error at B's walls' centre, m (median / 95th / max) | heading error, ° (median / 95th / max) | wall s per estimate (median / max) | CPU s per estimate (mean) | nodes (median) | MB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for s in &summary {
        println!("{s}");
    }
    println!(
        "\nF1 of occupied cells against the published map (the fit of the whole-log map for all):\n"
    );
    println!(
        "| log | whole log, one frame | A + B merged at the true transform | A + B merged at the estimate (median / worst) |"
    );
    println!("|---|---|---|---|");
    for q in &quality {
        println!("{q}");
    }
    println!(
        "\nfalse merge: an accepted estimate more than {WRONG_M} m (at the centre of B's walls) or {WRONG_DEG}° off; ran in {:.0} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

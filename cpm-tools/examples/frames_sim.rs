//! The measurements of `docs/FRAMES.md` in the simulator: the five-robot
//! team with robots 2-5 in their own frames (their start poses, not told to
//! the leader), over many seeds. Per seed, the leader of
//! `cpm_tools::sim::frames` places each robot or keeps it apart; a placed
//! robot is *wrong* if its frame is more than 0.5 m (at the centre of its
//! map's walls) or 2° off, the real-log table's false merge. The team map's
//! F1 (occupied cells against the ground truth) is printed beside the
//! shared-frame team map's (same seed, same readings) and robot 1's.
//!
//! ```sh
//! cargo run --release -p cpm-tools --example frames_sim -- --seeds 24 --wander
//! ```
//!
//! Options: `--seeds N` (seeds 1..=N, default 24), `--wander`,
//! `--seconds S` (default 120), `--body-radius R` (0 turns the
//! collision check off), `--free M2` (`Params::min_free_overlap`),
//! `--verbose` (one row per robot).

use cpm::Pose;
use cpm::quality::{Quality, Thresholds, assess};
use cpm_tools::mapio::{Class, Occupancy};
use cpm_tools::sim::frames::{FramedTeam, FramesConfig, Placement};
use cpm_tools::sim::scenario::{Config, Simulation};
use cpm_tools::sim::world::World;

fn apply(t: Pose, (x, y): (f32, f32)) -> (f32, f32) {
    let (s, c) = t.theta.sin_cos();
    (c * x - s * y + t.x, s * x + c * y + t.y)
}

fn turn(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// Mean of a map's occupied cells' centres, in its frame.
fn wall_centre<M: Occupancy>(m: &M) -> (f32, f32) {
    let g = m.geometry();
    let (mut x, mut y, mut n) = (0.0f64, 0.0f64, 0.0f64);
    for iy in 0..m.height() {
        for ix in 0..m.width() {
            if m.probability(ix, iy).map(Class::of_probability) == Some(Class::Occupied) {
                x += f64::from(g.origin_x() + (ix as f32 + 0.5) * g.cell_size());
                y += f64::from(g.origin_y() + (iy as f32 + 0.5) * g.cell_size());
                n += 1.0;
            }
        }
    }
    ((x / n.max(1.0)) as f32, (y / n.max(1.0)) as f32)
}

fn f1(q: &Quality) -> f32 {
    match (q.precision(), q.recall()) {
        (Some(p), Some(r)) if p + r > 0.0 => 2.0 * p * r / (p + r),
        _ => 0.0,
    }
}

fn quantile(v: &mut [f32], q: f32) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse::<f32>().ok())
    };
    let seeds = value("--seeds").unwrap_or(24.0) as u64;
    let seconds = value("--seconds").unwrap_or(120.0);
    let wander = args.iter().any(|a| a == "--wander");
    let verbose = args.iter().any(|a| a == "--verbose");
    let base = FramesConfig::default();
    let body_radius = value("--body-radius").unwrap_or(base.body_radius);
    let mut align = base.align;
    if let Some(f) = value("--free") {
        align.min_free_overlap = f;
    }
    let (mut placed, mut wrong, mut tried) = (0usize, 0usize, 0usize);
    let (mut dts, mut dhs, mut whens) = (Vec::new(), Vec::new(), Vec::new());
    let mut refusals = std::collections::BTreeMap::<String, usize>::new();
    let (mut f_one, mut f_shared, mut f_unknown) = (Vec::new(), Vec::new(), Vec::new());
    let t = Thresholds::DEFAULT;
    let started = std::time::Instant::now();
    for seed in 1..=seeds {
        let config = Config {
            seed,
            wander,
            ..Config::default()
        };
        let mut known = Simulation::new(config, World::paper_arena())?;
        known.run_until(seconds)?;
        known.exchange()?;
        let truth = known.truth();
        let framed = FramesConfig {
            seed,
            wander,
            body_radius,
            align,
            ..base
        };
        let mut team = FramedTeam::new(framed, World::paper_arena())?;
        team.run_until(seconds)?;
        f_one.push(f1(&assess(&known.robot_map(0)?, &truth, t)?));
        f_shared.push(f1(&assess(&known.team_map()?, &truth, t)?));
        f_unknown.push(f1(&assess(&team.team_map()?, &truth, t)?));
        for (i, m) in team.members().iter().enumerate().skip(1) {
            tried += 1;
            match m.placement {
                Placement::Placed { at, estimate } => {
                    let c = wall_centre(&team.robot_map(i)?);
                    let (a, b) = (apply(estimate.frame, c), apply(m.frame, c));
                    let dt = (a.0 - b.0).hypot(a.1 - b.1);
                    let dh = turn(estimate.frame.theta, m.frame.theta).to_degrees();
                    placed += 1;
                    let bad = dt > 0.5 || dh > 2.0;
                    if bad {
                        wrong += 1;
                    } else {
                        dts.push(dt);
                        dhs.push(dh);
                        whens.push(at);
                    }
                    if verbose || bad {
                        println!(
                            "seed {seed} robot {}: placed at {at:.0} s, {dt:.3} m / {dh:.2}° off{}",
                            i + 1,
                            if bad { " WRONG" } else { "" }
                        );
                    }
                }
                Placement::Apart(r) => {
                    let kind = r.map_or("not tried".to_string(), |r| {
                        format!("{r:?}")
                            .split([' ', '(', '{'])
                            .next()
                            .unwrap_or("")
                            .to_string()
                    });
                    if verbose {
                        println!("seed {seed} robot {}: kept apart ({kind})", i + 1);
                    }
                    *refusals.entry(kind).or_default() += 1;
                }
                Placement::Candidate { .. } => {
                    *refusals.entry("unconfirmed candidate".into()).or_default() += 1;
                }
                Placement::Reference => {}
            }
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    let min = |v: &[f32]| v.iter().copied().fold(f32::INFINITY, f32::min);
    println!(
        "\n{} seeds, {seconds:.0} s, {}; ran in {:.0} s\n",
        seeds,
        if wander {
            "wandering"
        } else {
            "scripted loops"
        },
        started.elapsed().as_secs_f64()
    );
    println!(
        "| robots to place | placed right | wrong placements | kept apart (last refusal) | translation error at the robot's walls' centre, m (median / max) | heading error, ° (median / max) | placed at, s (median) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let kept: Vec<String> = refusals.iter().map(|(k, v)| format!("{v} {k}")).collect();
    let right = placed - wrong;
    println!(
        "| {tried} | {right} | {wrong} | {} ({}) | {} | {} | {} |",
        tried - placed,
        kept.join(", "),
        if dts.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.3} / {:.3}",
                quantile(&mut dts.clone(), 0.5),
                dts.iter().copied().fold(0.0, f32::max)
            )
        },
        if dhs.is_empty() {
            "-".to_string()
        } else {
            format!(
                "{:.2} / {:.2}",
                quantile(&mut dhs.clone(), 0.5),
                dhs.iter().copied().fold(0.0, f32::max)
            )
        },
        if whens.is_empty() {
            "-".to_string()
        } else {
            format!("{:.0}", quantile(&mut whens, 0.5))
        },
    );
    println!(
        "\n| map | F1 of occupied cells against the truth (mean / worst over seeds) |\n|---|---|"
    );
    println!("| robot 1 | {:.3} / {:.3} |", mean(&f_one), min(&f_one));
    println!(
        "| team, shared frame | {:.3} / {:.3} |",
        mean(&f_shared),
        min(&f_shared)
    );
    println!(
        "| team, unknown frames | {:.3} / {:.3} |",
        mean(&f_unknown),
        min(&f_unknown)
    );
    Ok(())
}

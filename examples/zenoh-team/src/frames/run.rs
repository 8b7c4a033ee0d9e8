//! `run --unknown-frames`: spawn the leader and the robots, check the team
//! map and every placement against the in-process `FramedTeam` of the same
//! seed, and print the placements and the maps' quality.

use std::error::Error;
use std::path::PathBuf;
use std::time::Duration;

use cpm::quality::{Quality, Thresholds, assess};
use cpm_tools::sim::frames::{FramedTeam, Placement};
use cpm_tools::sim::scenario::{Config, Simulation};
use cpm_tools::sim::world::World;
use serde_json::Value;

use super::{cells_of, config};
use crate::run::{common, launch, port, quality_columns, read_map, same_bits};
use crate::team::{Plan, map_hash};

/// How one unknown-frames run is set up.
#[derive(Debug, Clone)]
pub struct Setup {
    /// What every process agrees on.
    pub plan: Plan,
    /// Robots wander instead of driving their scripted loops.
    pub wander: bool,
    /// Seconds between the leader's attempts to place robots.
    pub align_period: f32,
    /// Simulated seconds per wall-clock second.
    pub speedup: f64,
    /// Loopback TCP port of the leader, or `None` for a free one.
    pub port: Option<u16>,
    /// Folder for the team map.
    pub out: PathBuf,
    /// Wall-clock limit of the run.
    pub timeout: Duration,
}

fn kind(p: &Placement) -> (&'static str, Option<f32>) {
    match p {
        Placement::Reference => ("reference", None),
        Placement::Apart(_) => ("apart", None),
        Placement::Candidate { at, .. } => ("candidate", Some(*at)),
        Placement::Placed { at, .. } => ("placed", Some(*at)),
    }
}

fn row(name: &str, q: &Quality) -> String {
    format!("| {name} | {} |\n", quality_columns(q))
}

/// One run; returns its Markdown tables.
pub fn run(setup: &Setup) -> Result<String, Box<dyn Error>> {
    let plan = setup.plan;
    let port = port(setup.port)?;
    let out = setup.out.join(format!(
        "unknown-frames-{}-robots{}",
        plan.robots,
        if setup.wander { "-wander" } else { "" }
    ));
    let mut args = common(&plan, port, setup.speedup, setup.timeout);
    args.push("--mode=frames".into());
    args.push(format!("--wander={}", setup.wander));
    args.push(format!("--align-period={}", setup.align_period));
    let got = launch(plan.robots, 1, &args, &out, setup.timeout)?;

    // The in-process run of the same plan.
    let c = config(&plan, setup.wander, setup.align_period);
    let mut team = FramedTeam::new(c, World::paper_arena())?;
    team.run_until(plan.seconds() as f32)?;
    let reference = cells_of(&team.team_map()?);
    let zenoh = read_map(&out.join("team.f32"), reference.len())?;
    let max_diff = same_bits(&zenoh, &reference)?;
    let seats = got.leader["seats"].as_array().ok_or("no seats")?;
    let reports = got.leader["robots"].as_array().ok_or("no robot reports")?;
    if seats.len() != plan.robots || reports.len() != plan.robots {
        return Err("the leader did not report every robot".into());
    }
    for (i, ((m, s), r)) in team.members().iter().zip(seats).zip(reports).enumerate() {
        let (k, at) = kind(&m.placement);
        let zk = s["placement"]["kind"].as_str().unwrap_or("?");
        let zat = s["placement"]["at"].as_f64().map(|v| v as f32);
        if zk != k || zat != at || s["attempts"].as_u64() != Some(m.attempts as u64) {
            return Err(format!(
                "robot {}: placed {zk} at {zat:?} after {} attempts over Zenoh, {k} at {at:?} after {} in process",
                i + 1,
                s["attempts"],
                m.attempts
            )
            .into());
        }
        if !same_path(&s["path"], &m.path) {
            return Err(format!(
                "robot {}: the leader's path over Zenoh ({} positions, first {}) is not the in-process one ({} positions, first {:?})",
                i + 1,
                s["path"].as_array().map_or(0, Vec::len),
                s["path"][0],
                m.path.len(),
                m.path.first()
            )
            .into());
        }
        if let Placement::Placed { estimate, .. } | Placement::Candidate { estimate, .. } =
            &m.placement
        {
            let e = &s["placement"]["estimate"];
            let f = estimate.frame;
            let bits = [f.x, f.y, f.theta].map(|v| Some(u64::from(v.to_bits())));
            if [0, 1, 2].map(|k| e["bits"][k].as_u64()) != bits {
                return Err(format!(
                    "robot {}: estimated frame {e} over Zenoh, {f:?} in process",
                    i + 1
                )
                .into());
            }
        }
        let own = map_hash(&cells_of(&team.robot_map(i)?)).to_string();
        if r["map_hash"].as_str() != Some(own.as_str()) {
            return Err(format!("robot {}'s map differs from the in-process one", i + 1).into());
        }
    }

    // The shared-frame team of the same seed, for the scores.
    let mut known = Simulation::new(
        Config {
            robots: plan.robots,
            seed: plan.seed,
            exchange_period: plan.exchange_cycles as f32 / 5.0,
            wander: setup.wander,
            ..Config::default()
        },
        World::paper_arena(),
    )?;
    known.run_until(plan.seconds() as f32)?;
    known.exchange()?;
    let truth = known.truth();
    let t = Thresholds::DEFAULT;
    let zview = cpm::GridView::from_slice(
        &zenoh,
        team.team_map()?.width(),
        team.team_map()?.height(),
        team.team_map()?.geometry(),
        cpm::Clamp::PAPER,
    )?;

    let mut s = String::new();
    s.push_str(&format!(
        "{} robots, {:.0} s, seed {}{}; robot 1's frame is the team's, robots 2-{} in their own (their start poses); the leader tries to place robots every {} s\n\n",
        plan.robots,
        plan.seconds(),
        plan.seed,
        if setup.wander { ", wandering" } else { ", scripted loops" },
        plan.robots,
        setup.align_period
    ));
    s.push_str("| robot | frame (truth) | over Zenoh: placed at | estimate | start position error | heading error | attempts | time per attempt | in process |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for (i, (m, seat)) in team.members().iter().zip(seats).enumerate() {
        let f = m.frame;
        let truth_s = format!("({:.2}, {:.2}, {:.1}°)", f.x, f.y, f.theta.to_degrees());
        let p = &seat["placement"];
        let attempts = seat["attempts"].as_u64().unwrap_or(0);
        let per = if attempts == 0 {
            "-".to_string()
        } else {
            format!(
                "{:.2} s",
                seat["align_s"].as_f64().unwrap_or(f64::NAN) / attempts as f64
            )
        };
        let same = match kind(&m.placement) {
            ("reference", _) => "reference".to_string(),
            ("placed", Some(at)) => format!("placed at {at:.0} s (same)"),
            ("candidate", _) => "kept apart, candidate (same)".to_string(),
            _ => "kept apart (same)".to_string(),
        };
        let g = |v: &Value| v.as_f64().unwrap_or(f64::NAN) as f32;
        match p["kind"].as_str() {
            Some("reference") => s.push_str(&format!(
                "| {} | {truth_s} | reference | - | - | - | - | - | {same} |\n",
                i + 1
            )),
            Some("placed") => {
                let e = &p["estimate"];
                let (x, y, th) = (g(&e["x"]), g(&e["y"]), g(&e["theta"]));
                let dh = (th - f.theta).rem_euclid(std::f32::consts::TAU);
                let dh = dh.min(std::f32::consts::TAU - dh).to_degrees();
                s.push_str(&format!(
                    "| {} | {truth_s} | {:.0} s | ({x:.2}, {y:.2}, {:.1}°), score {:.2}, runner-up {:.2}, agreement {:.2} | {:.3} m | {dh:.2}° | {attempts} | {per} | {same} |\n",
                    i + 1,
                    g(&p["at"]),
                    th.to_degrees(),
                    g(&e["score"]),
                    g(&e["runner_up"]),
                    g(&e["agreement"]),
                    (x - f.x).hypot(y - f.y),
                ));
            }
            Some("candidate") => s.push_str(&format!(
                "| {} | {truth_s} | kept apart (unconfirmed candidate at {:.0} s) | - | - | - | {attempts} | {per} | {same} |\n",
                i + 1,
                g(&p["at"])
            )),
            _ => s.push_str(&format!(
                "| {} | {truth_s} | kept apart | {} | - | - | {attempts} | {per} | {same} |\n",
                i + 1,
                p["why"].as_str().unwrap_or("-")
            )),
        }
    }
    s.push_str("\n| map | coverage | accuracy | obstacle precision | obstacle recall | Brier |\n");
    s.push_str("|---|---|---|---|---|---|\n");
    s.push_str(&row("robot 1", &assess(&known.robot_map(0)?, &truth, t)?));
    s.push_str(&row(
        "team, shared frame (in process)",
        &assess(&known.team_map()?, &truth, t)?,
    ));
    s.push_str(&row(
        "team, unknown frames, in process",
        &assess(&team.team_map()?, &truth, t)?,
    ));
    s.push_str(&row(
        "**team, unknown frames, over Zenoh**",
        &assess(&zview, &truth, t)?,
    ));
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let wire: f64 = reports.iter().map(|r| f(&r["wire_bytes"])).sum();
    let up: f64 = got.robots.iter().map(|r| f(&r["tcp"]["sent"])).sum();
    let n = plan.robots as f64;
    s.push_str(&format!(
        "\nmax |Δ| Zenoh vs in process: {max_diff} (bit for bit, asserted; placements, their times and frames, attempts, robot maps and the leader's copies of the robots' paths asserted equal); {} wire packets, {:.0} wire B/robot/s, {:.0} TCP robot→leader B/robot/s; {} processes, {:.1} s wall\n",
        got.leader["packets"],
        wire / n / plan.seconds(),
        up / n / plan.seconds(),
        got.processes,
        got.wall
    ));
    Ok(s)
}

/// Whether a leader's reported path (f32 bits) is `path`, bit for bit.
pub fn same_path(got: &Value, path: &[(f32, f32)]) -> bool {
    got.as_array().is_some_and(|g| {
        g.len() == path.len()
            && g.iter().zip(path).all(|(p, &(x, y))| {
                p[0].as_u64() == Some(u64::from(x.to_bits()))
                    && p[1].as_u64() == Some(u64::from(y.to_bits()))
            })
    })
}

//! The unknown-frames mode's processes over any [`Transport`]: robots
//! ([`FramedRobot`]s) send their shape and position, then at every
//! exchange their changes as wire packets, their position (in their own
//! frames) and a mark; the leader ([`Placer`]) takes them
//! in rounds, places the robots and fuses the placed ones. Zenoh's links
//! are reliable and ordered per robot, so no acks are needed here (the
//! fixed mode shows the ack bookkeeping).

use std::error::Error;
use std::path::Path;
use std::time::{Duration, Instant};

use cpm_tools::sim::frames::Placement;
use cpm_tools::sim::render::Image;

use super::{FramedRobot, Placer, SHAPE, cells_of, config, mark};
use crate::clock::{process_cpu_ns, tcp_count};
use crate::session::{RobotLink, pace, report_until_bye, serve, wait_start};
use crate::team::{Plan, map_hash};
use crate::transport::{Kind, Transport, ZenohTransport};

/// What the leader of the unknown-frames mode ends with.
pub struct Outcome {
    /// Its report (JSON).
    pub report: serde_json::Value,
    /// The team map, in robot 1's frame.
    pub team: Vec<f32>,
    /// Its width (cells).
    pub width: usize,
}

/// A placement as JSON.
fn placement_json(p: &Placement) -> serde_json::Value {
    let est = |e: &cpm_tools::align::Estimate| {
        serde_json::json!({
            "x": e.frame.x, "y": e.frame.y, "theta": e.frame.theta,
            "score": e.score, "runner_up": e.runner_up, "agreement": e.agreement,
            "shared_free": e.shared_free,
            "bits": [e.frame.x.to_bits(), e.frame.y.to_bits(), e.frame.theta.to_bits()],
        })
    };
    match p {
        Placement::Reference => serde_json::json!({ "kind": "reference" }),
        Placement::Apart(r) => serde_json::json!({
            "kind": "apart",
            "why": r.map_or("not tried".to_string(), |r| r.to_string()),
        }),
        Placement::Candidate { at, estimate } => {
            serde_json::json!({ "kind": "candidate", "at": at, "estimate": est(estimate) })
        }
        Placement::Placed { at, estimate } => {
            serde_json::json!({ "kind": "placed", "at": at, "estimate": est(estimate) })
        }
    }
}

/// The leader over any [`Transport`].
pub fn lead<T: Transport>(
    plan: &Plan,
    align_period: f32,
    link: &mut T,
    timeout: Duration,
) -> Result<Outcome, Box<dyn Error>> {
    let c = config(plan, false, align_period);
    let align_cycles = ((align_period * 5.0).round() as u64).max(1);
    let mut placer = Placer::new(plan.robots, &c, align_cycles);
    let served = serve(plan.robots, link, timeout, |from, body| {
        placer.take(usize::from(from.robot), body)?;
        Ok(None)
    })?;
    if !placer.done() {
        return Err("the robots reported before their last exchange was in".into());
    }
    let team = placer.team().ok_or("robot 1 never sent its map's shape")?;
    let view = team.view()?;
    let cells = cells_of(&view);
    let seats: Vec<serde_json::Value> = placer
        .seats
        .iter()
        .map(|s| {
            serde_json::json!({
                "placement": placement_json(&s.placement),
                "attempts": s.attempts,
                "align_s": s.align_time.as_secs_f64(),
                // As f32 bits: exact through the report's text.
                "path": s.path.iter().map(|&(x, y)| [x.to_bits(), y.to_bits()]).collect::<Vec<_>>(),
            })
        })
        .collect();
    let report = serde_json::json!({
        "packets": placer.packets,
        "rounds": placer.rounds,
        "rejected": served.rejected + placer.rejected,
        "process_cpu_ns": served.process_cpu_ns,
        "seats": seats,
        "robots": served.reports,
        "team_hash": map_hash(&cells).to_string(),
    });
    Ok(Outcome {
        report,
        team: cells,
        width: view.width(),
    })
}

/// The leader's Zenoh session on `port`; writes `team.f32` and `team.png`
/// (robot 1's frame) to `out`.
pub fn lead_zenoh(
    plan: &Plan,
    align_period: f32,
    port: u16,
    out: &Path,
    timeout: Duration,
    ready: impl FnOnce(),
) -> Result<serde_json::Value, Box<dyn Error>> {
    let mut link = ZenohTransport::leader(port)?;
    ready();
    let outcome = lead(plan, align_period, &mut link, timeout)?;
    std::thread::sleep(Duration::from_millis(200));
    link.close();
    std::fs::create_dir_all(out)?;
    let raw: Vec<u8> = outcome.team.iter().flat_map(|c| c.to_le_bytes()).collect();
    std::fs::write(out.join("team.f32"), raw)?;
    let h = outcome.team.len() / outcome.width.max(1);
    let g = cpm_tools::sim::world::World::paper_geometry();
    let view = cpm::GridView::from_slice(&outcome.team, outcome.width, h, g, cpm::Clamp::PAPER)?;
    Image::from_map(&view, 3).save_png(out.join("team.png"))?;
    Ok(outcome.report)
}

/// Robots `ids` over any [`Transport`], one opened by `open` per robot.
pub fn map<T: Transport>(
    ids: &[u8],
    plan: &Plan,
    wander: bool,
    speedup: f64,
    timeout: Duration,
    mut open: impl FnMut(u8) -> Result<T, Box<dyn Error>>,
) -> Result<serde_json::Value, Box<dyn Error>> {
    let deadline = Instant::now() + timeout;
    let c = config(plan, wander, 10.0);
    let shared = super::shared(&c)?;
    let mut links = ids
        .iter()
        .map(|&k| Ok(RobotLink::new(k, open(k)?)))
        .collect::<Result<Vec<_>, Box<dyn Error>>>()?;
    let mut team = ids
        .iter()
        .map(|&k| FramedRobot::new(&c, &shared, k, plan.packet))
        .collect::<Result<Vec<_>, _>>()?;
    let t0 = wait_start(&mut links, |_| Vec::new(), deadline)?;
    let cpu0 = process_cpu_ns();
    for (r, l) in team.iter().zip(links.iter_mut()) {
        let mut m = vec![SHAPE];
        m.extend_from_slice(&r.shape.encode());
        l.send(Kind::Update, &m)?;
        l.send(Kind::Update, &r.position())?;
    }
    let period = Duration::from_secs_f64(0.2 / speedup);
    let mut late_max = Duration::ZERO;
    let send_all = |r: &mut FramedRobot, l: &mut RobotLink<T>, cycle: u64, last: bool| {
        r.exchange(|p| l.send(Kind::Update, p))?;
        l.send(Kind::Update, &r.position())?;
        l.send(Kind::Update, &mark(cycle, last))?;
        l.pump();
        Ok::<_, Box<dyn Error>>(())
    };
    for cycle in 1..=plan.cycles {
        late_max = late_max.max(pace(t0, period, cycle));
        for r in team.iter_mut() {
            r.cycle(&shared)?;
        }
        if cycle.is_multiple_of(plan.exchange_cycles) {
            for (r, l) in team.iter_mut().zip(links.iter_mut()) {
                send_all(r, l, cycle, false)?;
            }
        }
        if Instant::now() > deadline {
            return Err(format!("timeout at cycle {cycle} of {}", plan.cycles).into());
        }
    }
    for (r, l) in team.iter_mut().zip(links.iter_mut()) {
        send_all(r, l, plan.cycles, true)?;
    }
    let wall = t0.elapsed();
    let mut reports = Vec::new();
    for r in &team {
        let hash = map_hash(&cells_of(&r.map().view()?));
        reports.push(serde_json::json!({
            "id": r.id, "cycles": r.cycles, "packets": r.packets, "wire_bytes": r.wire_bytes,
            "map_hash": hash.to_string(),
            "frame": [r.frame.x, r.frame.y, r.frame.theta],
        }));
    }
    report_until_bye(&mut links, &reports, deadline)?;
    let cpu = process_cpu_ns() - cpu0;
    let tcp = tcp_count();
    for l in links {
        l.link.close();
    }
    Ok(serde_json::json!({
        "ids": ids,
        "cpu_ns": cpu,
        "tcp": { "sent": tcp.sent, "received": tcp.received },
        "wall_s": wall.as_secs_f64(),
        "late_max_ms": late_max.as_secs_f64() * 1e3,
    }))
}

/// Robots `ids`, each with its own Zenoh session to the leader on `port`.
pub fn map_zenoh(
    ids: &[u8],
    plan: &Plan,
    wander: bool,
    port: u16,
    speedup: f64,
    timeout: Duration,
) -> Result<serde_json::Value, Box<dyn Error>> {
    map(ids, plan, wander, speedup, timeout, |k| {
        ZenohTransport::robot(k, port)
    })
}

//! The rolling mode's processes: the leader (`cpm_leader::leader::Leader`
//! in memory, every robot packet handed to `Leader::receive`, its reply sent
//! back) and the robots ([`Roamer`]s, every packet a round trip), over any
//! [`Transport`].

use std::error::Error;
use std::path::Path;
use std::time::{Duration, Instant};

use cpm_leader::frame::CellIx;
use cpm_leader::leader::Leader;
use cpm_leader::store::MemStore;
use cpm_tools::sim::render::Image;

use super::{CLAMP, Floor, Roamer, drive, team_cells};
use crate::clock::{process_cpu_ns, quantile, tcp_count, thread_cpu_ns};
use crate::session::{RobotLink, pace, report_until_bye, serve, wait_start};
use crate::team::{Plan, map_hash};
use crate::transport::{Transport, ZenohTransport};

/// What the rolling leader ends with.
pub struct Outcome {
    /// Its report (JSON).
    pub report: serde_json::Value,
    /// The team map over the floor's full-size grid.
    pub team: Vec<f32>,
    /// The leader itself (its tiles, for the exports).
    pub leader: Leader<MemStore>,
}

/// The rolling leader over any [`Transport`].
pub fn lead<T: Transport>(
    plan: &Plan,
    link: &mut T,
    timeout: Duration,
) -> Result<Outcome, Box<dyn Error>> {
    let floor = Floor::new()?;
    let mut leader = Leader::open(MemStore::default(), floor.frame, CLAMP)?;
    let mut cpu = Vec::new();
    let mut delay = Vec::new();
    let served = serve(plan.robots, link, timeout, |from, body| {
        let t0 = thread_cpu_ns();
        let reply = leader.receive(body)?;
        cpu.push(thread_cpu_ns() - t0);
        delay.push(crate::clock::now_ns().saturating_sub(from.sent));
        // Every packet is answered, with an empty message if the leader
        // has no reply: the robot waits for it.
        Ok(Some(reply.unwrap_or_default()))
    })?;
    let team = team_cells(&floor, &leader)?;
    let s = leader.stats();
    let q = |v: &mut Vec<u64>| {
        let mean = v.iter().sum::<u64>() as f64 / v.len().max(1) as f64;
        serde_json::json!({ "mean": mean, "p50": quantile(v, 0.5), "p99": quantile(v, 0.99), "max": quantile(v, 1.0) })
    };
    let report = serde_json::json!({
        "packets": cpu.len(),
        "rejected": served.rejected,
        "applied": s.applied, "records": s.records, "duplicates": s.duplicates,
        "page_ins": s.page_ins, "reply_bytes": s.bytes,
        "tiles": leader.map().tiles(), "tile_bytes": leader.map().bytes(),
        "handler_cpu_ns": q(&mut cpu),
        "delay_ns": q(&mut delay),
        "process_cpu_ns": served.process_cpu_ns,
        "robots": served.reports,
        "team_hash": map_hash(&team).to_string(),
    });
    Ok(Outcome {
        report,
        team,
        leader,
    })
}

/// The rolling leader's Zenoh session on `port`; writes the team map to
/// `out` (`team.f32`, `team.png`, `team.pgm` + `team.yaml`).
pub fn lead_zenoh(
    plan: &Plan,
    port: u16,
    out: &Path,
    timeout: Duration,
    ready: impl FnOnce(),
) -> Result<serde_json::Value, Box<dyn Error>> {
    let mut link = ZenohTransport::leader(port)?;
    ready();
    let outcome = lead(plan, &mut link, timeout)?;
    std::thread::sleep(Duration::from_millis(200));
    link.close();
    let floor = Floor::new()?;
    std::fs::create_dir_all(out)?;
    let raw: Vec<u8> = outcome.team.iter().flat_map(|c| c.to_le_bytes()).collect();
    std::fs::write(out.join("team.f32"), raw)?;
    Image::from_map(&floor.view(&outcome.team)?, 2).save_png(out.join("team.png"))?;
    outcome.leader.map().write_map_server(
        CellIx::new(0, 0),
        floor.width,
        floor.height,
        out,
        "team",
    )?;
    Ok(outcome.report)
}

/// Robots `ids` over any [`Transport`], one opened by `open` per robot.
pub fn roam<T: Transport>(
    ids: &[u8],
    plan: &Plan,
    speedup: f64,
    timeout: Duration,
    mut open: impl FnMut(u8) -> Result<T, Box<dyn Error>>,
) -> Result<serde_json::Value, Box<dyn Error>> {
    let deadline = Instant::now() + timeout;
    let floor = Floor::new()?;
    let mut links = ids
        .iter()
        .map(|&k| Ok(RobotLink::new(k, open(k)?)))
        .collect::<Result<Vec<_>, Box<dyn Error>>>()?;
    let mut team = ids
        .iter()
        .map(|&k| Roamer::new(&floor, plan, k, false))
        .collect::<Result<Vec<_>, _>>()?;
    let t0 = wait_start(&mut links, |_| Vec::new(), deadline)?;
    let cpu0 = process_cpu_ns();
    let period = Duration::from_secs_f64(0.2 / speedup);
    let mut late_max = Duration::ZERO;
    let mut trips = 0u64;
    drive(
        &floor,
        plan,
        &mut team,
        |id, p| {
            let l = links
                .iter_mut()
                .find(|l| l.id == id)
                .ok_or("no link for the robot")?;
            trips += 1;
            l.round_trip(p, deadline)
        },
        |c| {
            late_max = late_max.max(pace(t0, period, c));
            if Instant::now() > deadline {
                return Err(format!("timeout at cycle {c} of {}", plan.cycles).into());
            }
            Ok(())
        },
    )?;
    let wall = t0.elapsed();
    let reports: Vec<serde_json::Value> = team.iter().map(Roamer::report).collect();
    report_until_bye(&mut links, &reports, deadline)?;
    let cpu = process_cpu_ns() - cpu0;
    let tcp = tcp_count();
    for l in links {
        l.link.close();
    }
    Ok(serde_json::json!({
        "ids": ids,
        "cpu_ns": cpu,
        "round_trips": trips,
        "tcp": { "sent": tcp.sent, "received": tcp.received },
        "wall_s": wall.as_secs_f64(),
        "late_max_ms": late_max.as_secs_f64() * 1e3,
    }))
}

/// Robots `ids`, each with its own Zenoh session to the leader on `port`.
pub fn roam_zenoh(
    ids: &[u8],
    plan: &Plan,
    port: u16,
    speedup: f64,
    timeout: Duration,
) -> Result<serde_json::Value, Box<dyn Error>> {
    roam(ids, plan, speedup, timeout, |k| {
        ZenohTransport::robot(k, port)
    })
}

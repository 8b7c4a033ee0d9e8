//! `run`: the leader and the robot processes of one team on this machine,
//! their reports, the check against the single-process run, one row of
//! the table.

use std::error::Error;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use cpm::quality::{Quality, Thresholds, assess};
use cpm_tools::sim::scenario::truth;
use serde_json::Value;

use crate::team::{Arena, Plan, RobotReport, check_against_simulator, in_process, map_hash};

/// How one run is set up beyond the [`Plan`].
#[derive(Debug, Clone)]
pub struct Setup {
    /// What every process agrees on.
    pub plan: Plan,
    /// Simulated seconds per wall-clock second.
    pub speedup: f64,
    /// Robots per robot process.
    pub per_process: usize,
    /// Loopback TCP port of the leader, or `None` to pick a free one.
    pub port: Option<u16>,
    /// Folder for the team map.
    pub out: PathBuf,
    /// Wall-clock limit of the whole run.
    pub timeout: Duration,
}

/// What one run measured: one row of the table.
#[derive(Debug, Clone)]
pub struct Row {
    pub robots: usize,
    pub stagger: bool,
    pub processes: usize,
    pub per_process: usize,
    pub speedup: f64,
    pub seconds: f64,
    pub wall: f64,
    pub packets: u64,
    pub wire_per_robot_s: f64,
    pub tcp_up_per_robot_s: f64,
    pub tcp_down_per_robot_s: f64,
    pub segments_up_per_robot_s: f64,
    pub handler_us_mean: f64,
    pub handler_us_p50: f64,
    pub process_us_per_packet: f64,
    pub delay_ms: [f64; 3],
    pub callback_ms_p50: f64,
    pub robots_cpu_share: f64,
    pub late_max_ms: f64,
    pub max_diff: f32,
    pub differing: f64,
    pub simulator: Option<bool>,
    pub coverage: f32,
    pub accuracy: f32,
}

fn free_port() -> Result<u16, Box<dyn Error>> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

/// Lines of a child's standard output, read by a thread.
fn lines(child: &mut Child) -> Result<Receiver<String>, Box<dyn Error>> {
    let stdout = child.stdout.take().ok_or("no stdout")?;
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Ok(rx)
}

/// The `REPORT` line of an ended process. Its reader thread may still be
/// reading the pipe after the process is gone, so wait for the line or for
/// the end of the pipe.
fn report(rx: &Receiver<String>) -> Result<Value, Box<dyn Error>> {
    while let Ok(line) = rx.recv_timeout(Duration::from_secs(10)) {
        if let Some(json) = line.strip_prefix("REPORT ") {
            return Ok(serde_json::from_str(json)?);
        }
    }
    Err("a process ended without its report".into())
}

/// The command-line arguments every process of a run gets (the plan, the
/// port, the pacing and the timeout).
pub fn common(plan: &Plan, port: u16, speedup: f64, timeout: Duration) -> Vec<String> {
    vec![
        format!("--robots={}", plan.robots),
        format!("--seed={}", plan.seed),
        format!("--cycles={}", plan.cycles),
        format!("--exchange-cycles={}", plan.exchange_cycles),
        format!("--packet={}", plan.packet),
        format!("--stagger={}", plan.stagger),
        format!("--port={port}"),
        format!("--speedup={speedup}"),
        format!("--timeout={}", timeout.as_secs_f64()),
    ]
}

/// What [`launch`] collected from one team's processes.
pub struct Launched {
    /// The leader's `REPORT`.
    pub leader: Value,
    /// Each robot process's `REPORT`.
    pub robots: Vec<Value>,
    /// Robot processes.
    pub processes: usize,
    /// Wall-clock seconds from the leader's start to the last exit.
    pub wall: f64,
}

/// Spawn the leader (`leader <args> --out <out>`) and the robot processes
/// (`robot <args> --id k ...`, `per_process` robots each), wait for all of
/// them (killing the rest at `timeout` or at the first failure) and read
/// their reports.
pub fn launch(
    robots_n: usize,
    per_process: usize,
    args: &[String],
    out: &Path,
    timeout: Duration,
) -> Result<Launched, Box<dyn Error>> {
    let exe = std::env::current_exe()?;
    let started = Instant::now();
    let mut leader = Command::new(&exe)
        .arg("leader")
        .args(args)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .spawn()?;
    let leader_out = lines(&mut leader)?;
    match leader_out.recv_timeout(Duration::from_secs(30)) {
        Ok(l) if l == "READY" => {}
        other => {
            let _ = leader.kill();
            let _ = leader.wait();
            return Err(format!("the leader did not start: {other:?}").into());
        }
    }
    let mut robots = Vec::new();
    let ids: Vec<usize> = (0..robots_n).collect();
    for chunk in ids.chunks(per_process.max(1)) {
        let mut cmd = Command::new(&exe);
        cmd.arg("robot").args(args);
        for k in chunk {
            cmd.arg(format!("--id={k}"));
        }
        let mut child = cmd.stdout(Stdio::piped()).spawn()?;
        let rx = lines(&mut child)?;
        robots.push((child, rx));
    }
    let processes = robots.len();

    // Wait for every process, killing the rest at the timeout.
    let limit = timeout + Duration::from_secs(10);
    let mut failed = Vec::new();
    let mut children: Vec<&mut Child> = std::iter::once(&mut leader)
        .chain(robots.iter_mut().map(|(c, _)| c))
        .collect();
    loop {
        let mut running = 0;
        for c in children.iter_mut() {
            match c.try_wait()? {
                Some(status) if !status.success() => failed.push(format!("{} {status}", c.id())),
                Some(_) => {}
                None => running += 1,
            }
        }
        if running == 0 || !failed.is_empty() {
            break;
        }
        if started.elapsed() > limit {
            failed.push("wall-clock timeout".into());
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    if !failed.is_empty() {
        for c in children.iter_mut() {
            if c.try_wait()?.is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        return Err(format!("the run failed: {}", failed.join(", ")).into());
    }
    let wall = started.elapsed().as_secs_f64();
    let leader_report = report(&leader_out)?;
    let robot_reports = robots
        .iter()
        .map(|(_, rx)| report(rx))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Launched {
        leader: leader_report,
        robots: robot_reports,
        processes,
        wall,
    })
}

/// The loopback port of a run: the one given or a free one.
pub fn port(given: Option<u16>) -> Result<u16, Box<dyn Error>> {
    match given {
        Some(p) => Ok(p),
        None => free_port(),
    }
}

/// Run one team: spawn, wait, check, measure.
pub fn run(setup: &Setup) -> Result<Row, Box<dyn Error>> {
    let plan = setup.plan;
    let port = port(setup.port)?;
    let out = setup.out.join(format!("{}-robots", plan.robots));
    let args = common(&plan, port, setup.speedup, setup.timeout);
    let Launched {
        leader: leader_report,
        robots: robot_reports,
        processes,
        wall,
    } = launch(plan.robots, setup.per_process, &args, &out, setup.timeout)?;

    // The single-process run of the same plan, and the checks.
    let arena = Arena::paper()?;
    let (reference, mappers) = in_process(&arena, &plan)?;
    let simulator = check_against_simulator(&plan, &reference)?;
    let team = read_map(&out.join("team.f32"), arena.cells())?;
    let reports: Vec<RobotReport> = leader_report["robots"]
        .as_array()
        .ok_or("no robot reports")?
        .iter()
        .filter_map(RobotReport::from_json)
        .collect();
    if reports.len() != plan.robots {
        return Err(format!("{} robot reports of {}", reports.len(), plan.robots).into());
    }
    let slot_hashes: Vec<u64> = leader_report["slot_hashes"]
        .as_array()
        .ok_or("no slot hashes")?
        .iter()
        .filter_map(|h| h.as_str()?.parse().ok())
        .collect();
    if slot_hashes.len() != plan.robots {
        return Err("the leader did not report every slot".into());
    }
    for ((r, m), slot) in reports.iter().zip(&mappers).zip(&slot_hashes) {
        if *slot != map_hash(&m.map) {
            return Err(
                format!("the leader's copy of robot {}'s map is not that map", r.id).into(),
            );
        }
        if r.map_hash != map_hash(&m.map) || r.cycles != plan.cycles {
            return Err(format!("robot {}'s map differs from the single-process run", r.id).into());
        }
        if !r.acked_is_map || r.acks != r.packets {
            return Err(format!("robot {} ended with unacknowledged changes", r.id).into());
        }
    }
    let max_diff = max_abs_diff(&team, &reference);
    let differing = team
        .iter()
        .zip(&reference)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .count() as f64
        / team.len() as f64;
    if max_diff.is_nan() || max_diff > 1e-7 {
        return Err(
            format!("the team map differs from the single-process run by {max_diff}").into(),
        );
    }
    if simulator == Some(false) {
        return Err("the single-process run differs from cpm_tools' Simulation".into());
    }
    let starts: Vec<_> = mappers.iter().map(|m| m.path()[0]).collect();
    let truth = truth(
        &arena.world,
        arena.geometry,
        arena.width,
        arena.height,
        &starts,
    );
    let q = assess(&arena.view(&team)?, &truth, Thresholds::DEFAULT)?;

    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let n = plan.robots as f64;
    let seconds = plan.seconds();
    let wire: u64 = reports.iter().map(|r| r.wire_bytes).sum();
    let tcp = |k: &str| robot_reports.iter().map(|r| f(&r["tcp"][k])).sum::<f64>();
    let robots_cpu: f64 = robot_reports.iter().map(|r| f(&r["cpu_ns"])).sum();
    let robots_wall = robot_reports
        .iter()
        .map(|r| f(&r["wall_s"]))
        .fold(0.0, f64::max);
    let late = robot_reports
        .iter()
        .map(|r| f(&r["late_max_ms"]))
        .fold(0.0, f64::max);
    let packets = leader_report["packets"].as_u64().unwrap_or(0);
    let ms = |k: &str, q: &str| f(&leader_report[k][q]) / 1e6;
    Ok(Row {
        robots: plan.robots,
        stagger: plan.stagger,
        processes,
        per_process: setup.per_process,
        speedup: setup.speedup,
        seconds,
        wall,
        packets,
        wire_per_robot_s: wire as f64 / n / seconds,
        tcp_up_per_robot_s: tcp("sent") / n / seconds,
        tcp_down_per_robot_s: tcp("received") / n / seconds,
        segments_up_per_robot_s: tcp("segments_out") / n / seconds,
        handler_us_mean: f(&leader_report["handler_cpu_ns"]["mean"]) / 1e3,
        handler_us_p50: f(&leader_report["handler_cpu_ns"]["p50"]) / 1e3,
        process_us_per_packet: f(&leader_report["process_cpu_ns"]) / 1e3 / packets.max(1) as f64,
        delay_ms: [
            ms("delay_fused_ns", "p50"),
            ms("delay_fused_ns", "p99"),
            ms("delay_fused_ns", "max"),
        ],
        callback_ms_p50: ms("delay_callback_ns", "p50"),
        robots_cpu_share: robots_cpu / 1e9 / robots_wall.max(1e-9),
        late_max_ms: late,
        max_diff,
        differing,
        simulator,
        coverage: q.coverage().unwrap_or(f32::NAN),
        accuracy: q.accuracy().unwrap_or(f32::NAN),
    })
}

/// The map a leader wrote (`team.f32`: `cells` f32 LE).
pub fn read_map(path: &Path, cells: usize) -> Result<Vec<f32>, Box<dyn Error>> {
    let bytes = std::fs::read(path)?;
    if bytes.len() != 4 * cells {
        return Err(format!("{} is not a map of {cells} cells", path.display()).into());
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// The largest `|a - b|` over two maps' cells (NaN-blind: `f32::max`).
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max)
}

/// Whether the Zenoh team map is the in-process one bit for bit; the
/// largest difference (0 when it is).
pub fn same_bits(zenoh: &[f32], reference: &[f32]) -> Result<f32, Box<dyn Error>> {
    let max_diff = max_abs_diff(zenoh, reference);
    if !zenoh
        .iter()
        .zip(reference)
        .all(|(a, b)| a.to_bits() == b.to_bits())
    {
        return Err(
            format!("the Zenoh team map is not the in-process one (max |Δ| {max_diff})").into(),
        );
    }
    Ok(max_diff)
}

fn pct(v: Option<f32>) -> String {
    v.map_or("-".into(), |v| format!("{:.1}%", 100.0 * v))
}

/// A map's quality as five table columns: coverage, accuracy, obstacle
/// precision, obstacle recall, Brier.
pub fn quality_columns(q: &Quality) -> String {
    format!(
        "{} | {} | {} | {} | {}",
        pct(q.coverage()),
        pct(q.accuracy()),
        pct(q.precision()),
        pct(q.recall()),
        q.brier().map_or("-".into(), |b| format!("{b:.4}"))
    )
}

/// The Markdown tables of `rows`: what was measured, then how the run went.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str("| robots | update packets | cpm wire B/robot/s | TCP robot→leader B/robot/s (segments/robot/s) | TCP leader→robot B/robot/s | leader CPU µs/packet: handler (mean, median) | leader CPU µs/packet: whole process | delay send→fused ms (median, p99, max) | max \\|Δ\\| vs single process | cells differing | coverage | accuracy |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {}{} | {} | {:.0} | {:.0} ({:.1}) | {:.0} | {:.1}, {:.1} | {:.1} | {:.2}, {:.2}, {:.2} | {}{} | {:.4}% | {:.1}% | {:.1}% |\n",
            r.robots,
            if r.stagger { " staggered" } else { "" },
            r.packets,
            r.wire_per_robot_s,
            r.tcp_up_per_robot_s,
            r.segments_up_per_robot_s,
            r.tcp_down_per_robot_s,
            r.handler_us_mean,
            r.handler_us_p50,
            r.process_us_per_packet,
            r.delay_ms[0],
            r.delay_ms[1],
            r.delay_ms[2],
            r.max_diff,
            match r.simulator {
                Some(true) => " (and = `Simulation`)",
                _ => "",
            },
            100.0 * r.differing,
            100.0 * r.coverage,
            100.0 * r.accuracy,
        ));
    }
    s.push_str("\n| robots | processes × robots | speed-up | simulated s | wall s | robot processes' CPU (cores) | robots' worst lag behind schedule ms | send→Zenoh callback ms (median) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} × {} | {} | {:.0} | {:.1} | {:.2} | {:.1} | {:.2} |\n",
            r.robots,
            r.processes,
            r.per_process,
            r.speedup,
            r.seconds,
            r.wall,
            r.robots_cpu_share,
            r.late_max_ms,
            r.callback_ms_p50,
        ));
    }
    s
}

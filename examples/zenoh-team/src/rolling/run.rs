//! `run --rolling`: spawn the rolling leader and robots, check the team
//! map against the in-process run of the same plan, measure, draw.

use std::error::Error;

use cpm::quality::{Quality, Thresholds, assess};
use cpm_tools::sim::render::{Image, robot_colour};
use cpm_tools::sim::scenario::truth;
use serde_json::Value;

use super::{Floor, full_team, in_process, starts, team_cells};
use crate::run::{Setup, common, launch, port, quality_columns, read_map, same_bits};

/// What one rolling run measured.
#[derive(Debug, Clone)]
pub struct Row {
    robots: usize,
    processes: usize,
    seconds: f64,
    wall: f64,
    zenoh: Quality,
    in_process: Quality,
    full: Quality,
    max_diff: f32,
    full_apart: usize,
    known: usize,
    protocol_per_robot_s: f64,
    tcp_up_per_robot_s: f64,
    tcp_down_per_robot_s: f64,
    packets: u64,
    page_ins: u64,
    tiles: u64,
    tile_mib: f64,
    handler_us: f64,
    delay_ms: [f64; 2],
    late_max_ms: f64,
}

/// One rolling run.
pub fn run(setup: &Setup) -> Result<Row, Box<dyn Error>> {
    let plan = setup.plan;
    let port = port(setup.port)?;
    let out = setup.out.join(format!("rolling-{}-robots", plan.robots));
    let mut args = common(&plan, port, setup.speedup, setup.timeout);
    args.push("--mode=rolling".into());
    let got = launch(plan.robots, setup.per_process, &args, &out, setup.timeout)?;

    // The in-process run of the same plan and the checks.
    let floor = Floor::new()?;
    let (leader, team) = in_process(&floor, &plan)?;
    let reference = team_cells(&floor, &leader)?;
    let zenoh = read_map(&out.join("team.f32"), floor.cells())?;
    let max_diff = same_bits(&zenoh, &reference)?;
    let reports = got.leader["robots"]
        .as_array()
        .ok_or("no robot reports")?
        .clone();
    if reports.len() != plan.robots {
        return Err(format!("{} robot reports of {}", reports.len(), plan.robots).into());
    }
    for (r, m) in reports.iter().zip(&team) {
        let s = m.stats();
        let u = |k: &str| r[k].as_u64();
        let mine = [
            u("id"),
            u("cycles"),
            u("bytes"),
            u("packets"),
            u("leaves"),
            u("paged_in"),
            u("blocked"),
        ];
        let want = [
            Some(u64::from(m.id)),
            Some(m.cycles),
            Some(s.bytes),
            Some(s.packets),
            Some(s.leaves),
            Some(s.paged_in),
            Some(s.blocked),
        ];
        if mine != want || r["quiet"].as_bool() != Some(true) {
            return Err(format!(
                "robot {}: the Zenoh robot's protocol counts {mine:?} differ from the in-process run's {want:?} or it did not end quiet",
                m.id
            )
            .into());
        }
    }
    let full = full_team(&floor, &team);
    let (mut apart, mut known) = (0usize, 0usize);
    for (&a, &b) in reference.iter().zip(&full) {
        if a == 0.5 && b == 0.5 {
            continue;
        }
        known += 1;
        apart += usize::from((a - b).abs() > 1e-5);
    }

    let truth_cells = truth(
        &floor.world,
        floor.geometry,
        floor.width,
        floor.height,
        &starts(&plan),
    );
    let t = Thresholds::DEFAULT;
    let q = |cells: &[f32]| -> Result<Quality, cpm::Error> {
        assess(&floor.view(cells)?, &truth_cells, t)
    };

    // Pictures: the truth, the Zenoh team map with the paths, the full-map
    // team map.
    let scale = 2;
    let mut rolling = Image::from_map(&floor.view(&zenoh)?, scale);
    for (i, r) in team.iter().enumerate() {
        rolling.draw_path(r.robot.path(), floor.geometry, scale, robot_colour(i));
    }
    let full_img = Image::from_map(&floor.view(&full)?, scale);
    let occupied = floor
        .world
        .occupied_cells(floor.geometry, floor.width, floor.height);
    let truth_img = Image::from_truth(&occupied, floor.width, floor.height, scale)
        .ok_or("ground truth of the wrong size")?;
    Image::side_by_side(
        &[
            truth_img.labelled("ground truth"),
            rolling.labelled("team map over Zenoh, 64 x 64 rolling robots (paths)"),
            full_img.labelled("team map, full-size robot maps (in process)"),
        ],
        8,
    )
    .save_png(out.join("building.png"))?;

    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let n = plan.robots as f64;
    let seconds = plan.seconds();
    let protocol: u64 = team.iter().map(|m| m.stats().bytes).sum();
    let tcp = |k: &str| got.robots.iter().map(|r| f(&r["tcp"][k])).sum::<f64>();
    let late = got
        .robots
        .iter()
        .map(|r| f(&r["late_max_ms"]))
        .fold(0.0, f64::max);
    let l = &got.leader;
    Ok(Row {
        robots: plan.robots,
        processes: got.processes,
        seconds,
        wall: got.wall,
        zenoh: q(&zenoh)?,
        in_process: q(&reference)?,
        full: q(&full)?,
        max_diff,
        full_apart: apart,
        known,
        protocol_per_robot_s: protocol as f64 / n / seconds,
        tcp_up_per_robot_s: tcp("sent") / n / seconds,
        tcp_down_per_robot_s: tcp("received") / n / seconds,
        packets: l["packets"].as_u64().unwrap_or(0),
        page_ins: l["page_ins"].as_u64().unwrap_or(0),
        tiles: l["tiles"].as_u64().unwrap_or(0),
        tile_mib: f(&l["tile_bytes"]) / 1048576.0,
        handler_us: f(&l["handler_cpu_ns"]["mean"]) / 1e3,
        delay_ms: [
            f(&l["delay_ns"]["p50"]) / 1e6,
            f(&l["delay_ns"]["p99"]) / 1e6,
        ],
        late_max_ms: late,
    })
}

/// The Markdown tables of `rows`.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    s.push_str("| robots | team map | coverage | accuracy | obstacle precision | obstacle recall | Brier |\n");
    s.push_str("|---|---|---|---|---|---|---|\n");
    for r in rows {
        for (name, q) in [
            ("**over Zenoh**, 64 × 64 rolling robots", &r.zenoh),
            ("in process, 64 × 64 rolling robots", &r.in_process),
            ("in process, full-size robot maps", &r.full),
        ] {
            s.push_str(&format!(
                "| {} | {name} | {} |\n",
                r.robots,
                quality_columns(q)
            ));
        }
    }
    s.push_str("\n| robots | max \\|Δ\\| Zenoh vs in process | cells > 1e-5 apart, rolling vs full-size (of known) | protocol B/robot/s | TCP robot→leader B/robot/s | TCP leader→robot B/robot/s | packets to the leader | page-ins | leader tiles (MiB) | leader µs/packet (mean) | delay send→applied ms (median, p99) | processes | simulated s | wall s | worst lag ms |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} (bit for bit) | {} of {} | {:.0} | {:.0} | {:.0} | {} | {} | {} ({:.1}) | {:.1} | {:.2}, {:.2} | {} | {:.0} | {:.1} | {:.1} |\n",
            r.robots,
            r.max_diff,
            r.full_apart,
            r.known,
            r.protocol_per_robot_s,
            r.tcp_up_per_robot_s,
            r.tcp_down_per_robot_s,
            r.packets,
            r.page_ins,
            r.tiles,
            r.tile_mib,
            r.handler_us,
            r.delay_ms[0],
            r.delay_ms[1],
            r.processes,
            r.seconds,
            r.wall,
            r.late_max_ms,
        ));
    }
    s
}

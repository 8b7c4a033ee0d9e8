//! Five robots explore a 48 m × 32 m office floor, each holding only a
//! 64 × 64 window of 1-byte cells (6.4 m × 6.4 m at 10 cm), paging what
//! leaves to a durable team leader and paging it back in when they return.
//!
//! ```text
//! cargo run --release -p cpm-leader --example building            # 600 s, seed 1
//! cargo run --release -p cpm-leader --example building -- --help
//! ```
//!
//! The same run feeds every reading also into a full-size map of each
//! robot (the whole floor, same 1-byte cells), whose team map is Eq. 6 over
//! the five: the table puts the two team maps side by side against the
//! ground truth, says how far apart they are cell by cell, and gives the
//! bytes each robot sent and what the leader's database cost. Pictures go
//! to `--out`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Parser;
use cpm::exchange::team_probability;
use cpm::quality::{Quality, Thresholds, assess};
use cpm::{
    Cell, Clamp, FieldOfView, Geometry, GridView, GridViewMut, P8, Pattern, Pose, RC_TANK_MOUNTS,
    Rig, pattern_capacity,
};
use cpm_leader::frame::{CellIx, Frame};
use cpm_leader::leader::Leader;
use cpm_leader::robot::{RobotConfig, RobotEnd};
use cpm_leader::store::{MemStore, RedbStore, Store};
use cpm_tools::mapio::Occupancy;
use cpm_tools::sim::office;
use cpm_tools::sim::render::{Image, robot_colour};
use cpm_tools::sim::robot::{Drive, Robot};
use cpm_tools::sim::scenario::truth;
use cpm_tools::sim::sonar::SonarModel;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CELL: f32 = 0.1;
const MARGIN: f32 = 0.4;
const WIN: usize = 64;
const CAPACITY: usize = pattern_capacity(&FieldOfView::POLAROID_6500, CELL, 1);

/// Roaming robots with 64 × 64 windows map an office floor.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Seconds to simulate (5 sonar cycles per second).
    #[arg(long, default_value_t = 600.0)]
    seconds: f32,
    /// Seed of the sonar noise and of the robots' wandering.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seconds between exchanges with the leader.
    #[arg(long, default_value_t = 2.0)]
    exchange_period: f32,
    /// Keep the leader's state in memory instead of a redb file.
    #[arg(long)]
    memory: bool,
    /// Folder for the pictures, the map_server files and the database.
    #[arg(long, default_value = "building-map")]
    out: PathBuf,
    /// Pixels per cell in the pictures.
    #[arg(long, default_value_t = 2)]
    scale: usize,
    /// Share of packets lost in each direction (0 to 1; the last exchange,
    /// after the run, is lossless).
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Seconds of every minute during which the link is down (nothing gets
    /// through), from the minute's start.
    #[arg(long, default_value_t = 0.0)]
    outage: f32,
    /// The robots' cells: p8 (1 byte, the Millibot case) or f32.
    #[arg(long, default_value = "p8")]
    cells: String,
    /// Robots wander (avoiding obstacles with their own window) instead of
    /// touring their rooms.
    #[arg(long)]
    wander: bool,
}

struct Outcome {
    quality: Quality,
    cells: Vec<f32>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    std::fs::create_dir_all(&args.out)?;
    let f32_cells = match args.cells.as_str() {
        "p8" => false,
        "f32" => true,
        other => return Err(format!("--cells {other}: p8 or f32").into()),
    };
    if args.memory {
        if f32_cells {
            run::<f32, _>(&args, MemStore::default(), None)
        } else {
            run::<P8, _>(&args, MemStore::default(), None)
        }
    } else {
        let db = args.out.join("leader.redb");
        // A fresh file: the figures are of this run.
        let _ = std::fs::remove_file(&db);
        let store = RedbStore::open(&db)?;
        if f32_cells {
            run::<f32, _>(&args, store, Some(db))
        } else {
            run::<P8, _>(&args, store, Some(db))
        }
    }
}

fn commits<S: Store + 'static>(store: &S) -> u64 {
    let any: &dyn std::any::Any = store;
    if let Some(s) = any.downcast_ref::<RedbStore>() {
        s.commits
    } else if let Some(s) = any.downcast_ref::<MemStore>() {
        s.commits
    } else {
        0
    }
}

fn run<C: Cell, S: Store + 'static>(
    args: &Args,
    store: S,
    db: Option<PathBuf>,
) -> Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    let world = office::building()?;
    let clamp = Clamp::PAPER;
    let geometry = Geometry::new(CELL, -MARGIN, -MARGIN)?;
    let cells = |e: f32| ((e + 2.0 * MARGIN) / CELL - 1e-3).ceil() as usize;
    let (width, height) = (cells(world.width()), cells(world.height()));
    let frame = Frame::new(CELL, -MARGIN, -MARGIN)?;
    let sonar = SonarModel::paper();
    let mut pattern: Box<Pattern<CAPACITY>> = Box::new(Pattern::empty());
    pattern.build(&sonar.fov(), CELL, 1)?;
    let rig = Rig::rc_tank(&*pattern);

    // The five robots of the office floor: its starts, the twelve rooms
    // dealt to them in turn.
    let team = office::STARTS.len();
    let starts: Vec<Pose> = (0..team).map(|i| office::robot(i, team).0).collect();
    let mut robots: Vec<Robot> = (0..team)
        .map(|i| {
            let (start, drive) = office::robot(i, team);
            Robot::new(start, if args.wander { Drive::Wander } else { drive })
        })
        .collect::<Result<_, _>>()?;
    let mut rngs: Vec<ChaCha8Rng> = (0..team)
        .map(|i| ChaCha8Rng::seed_from_u64(args.seed ^ (0x9e37_79b9_7f4a_7c15u64 * (i as u64 + 1))))
        .collect();
    let config = RobotConfig {
        timeout_ms: 100,
        max_records: 256,
        max_want_cells: 256,
    };
    let mut windows: Vec<RobotEnd<C, WIN, WIN>> = starts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let c = frame.cell_of(p.x, p.y);
            let corner = CellIx::new(c.x - WIN as i32 / 2, c.y - WIN as i32 / 2);
            RobotEnd::new(i as u8, 1, frame, clamp, corner, config)
        })
        .collect::<Result<_, _>>()?;
    let mut full: Vec<Vec<C>> = (0..team)
        .map(|_| {
            let mut m = vec![C::UNKNOWN; width * height];
            GridViewMut::from_slice(&mut m, width, height, geometry, clamp).map(|mut v| {
                v.clear();
            })?;
            Ok::<_, cpm::Error>(m)
        })
        .collect::<Result<_, _>>()?;
    let mut leader = Leader::open(store, frame, clamp)?;
    let mut leader_time = Duration::ZERO;

    let cycles = (args.seconds * 5.0).round() as u64;
    let period = ((args.exchange_period * 5.0).round() as u64).max(1);
    let mut now_ms = 0u32;
    if !(0.0..1.0).contains(&args.loss) {
        return Err(format!("--loss {}: a share in [0, 1)", args.loss).into());
    }
    let mut air = ChaCha8Rng::seed_from_u64(args.seed ^ 0xa1);
    let mut lost = 0u64;
    // Until the robot has nothing to send; each round one timeout later, so
    // that lost packets are sent again.
    let mut exchange = |windows: &mut Vec<RobotEnd<C, WIN, WIN>>,
                        leader: &mut Leader<S>,
                        now_ms: &mut u32,
                        time: &mut Duration,
                        loss: f64|
     -> Result<(), Box<dyn std::error::Error>> {
        for w in windows.iter_mut() {
            for _ in 0..100_000 {
                *now_ms = now_ms.wrapping_add(config.timeout_ms + 1);
                let packets = w.poll(*now_ms);
                if packets.is_empty() && !w.in_flight() {
                    break;
                }
                for p in packets {
                    if air.random_bool(loss) {
                        lost += 1;
                        continue;
                    }
                    let t0 = Instant::now();
                    let reply = leader.receive(&p)?;
                    *time += t0.elapsed();
                    if let Some(r) = reply {
                        if air.random_bool(loss) {
                            lost += 1;
                            continue;
                        }
                        w.receive(&r);
                    }
                }
            }
        }
        Ok(())
    };
    let mut air2 = ChaCha8Rng::seed_from_u64(args.seed ^ 0xa2);
    for cycle in 0..cycles {
        now_ms = now_ms.wrapping_add(200);
        let down = (cycle as f32 / 5.0) % 60.0 < args.outage;
        for (i, robot) in robots.iter_mut().enumerate() {
            let pose = robot.pose();
            let rng = &mut rngs[i];
            let readings: [f32; 8] =
                core::array::from_fn(|s| sonar.read(&world, pose.compose(RC_TANK_MOUNTS[s]), rng));
            let win = &mut windows[i];
            // The robot stays in the window's middle 16 × 16 cells: a 2 m
            // sonar cone from a sensor 0.2 m off the centre fits.
            if win.follow(pose.x, pose.y, 24) && !down {
                // Ask for the cells that entered at once (a radio round
                // trip, well within the 200 ms sonar cycle).
                for _ in 0..64 {
                    let Some(p) = win.want_now(now_ms) else { break };
                    if air2.random_bool(args.loss) {
                        break;
                    }
                    let t0 = Instant::now();
                    let reply = leader.receive(&p)?;
                    leader_time += t0.elapsed();
                    match reply {
                        Some(r) if !air2.random_bool(args.loss) && win.receive(&r) => {}
                        _ => break,
                    }
                }
            }
            win.view_mut().update_rig(&rig, pose, &readings)?;
            GridViewMut::from_slice(&mut full[i], width, height, geometry, clamp)?
                .update_rig(&rig, pose, &readings)?;
            let front = readings.get(..5).unwrap_or(&[]);
            let view = win.view();
            robot.step(&world, Some(&view), front, rng);
        }
        if (cycle + 1) % period == 0 && !down {
            exchange(
                &mut windows,
                &mut leader,
                &mut now_ms,
                &mut leader_time,
                args.loss,
            )?;
        }
    }
    exchange(
        &mut windows,
        &mut leader,
        &mut now_ms,
        &mut leader_time,
        0.0,
    )?;
    let seconds = cycles as f32 / 5.0;
    let elapsed = started.elapsed();

    // The two team maps on the same cells.
    let truth_cells = truth(&world, geometry, width, height, &starts);
    let t = Thresholds::DEFAULT;
    let region = leader.map().region(CellIx::new(0, 0), width, height)?;
    let mut rolling = Vec::with_capacity(width * height);
    for iy in 0..height {
        for ix in 0..width {
            rolling.push(region.probability(ix, iy).unwrap_or(0.5));
        }
    }
    let mut fixed = vec![0.5f32; width * height];
    for (k, p) in fixed.iter_mut().enumerate() {
        *p = clamp.held(team_probability(full.iter().map(|m| m[k].read(&clamp))));
    }
    let assessed = |cells: Vec<f32>| -> Result<Outcome, cpm::Error> {
        let view = GridView::from_slice(&cells, width, height, geometry, clamp)?;
        let quality = assess(&view, &truth_cells, t)?;
        Ok(Outcome { quality, cells })
    };
    let (a, b) = (assessed(rolling)?, assessed(fixed)?);

    let class = |p: f32| {
        if p >= t.occupied_at {
            2
        } else if p <= t.free_at {
            0
        } else {
            1
        }
    };
    // A 1-byte cell's step: 0.5/127 on each side of 0.5.
    let step = 0.5f32 / 127.0;
    let mut over_tol = 0usize;
    let (mut worst, mut sum, mut known, mut differ) = (0f32, 0f64, 0usize, 0usize);
    let (mut over1, mut over2) = (0usize, 0usize);
    for (&x, &y) in a.cells.iter().zip(&b.cells) {
        if x == 0.5 && y == 0.5 {
            continue;
        }
        let d = (x - y).abs();
        worst = worst.max(d);
        sum += f64::from(d);
        known += 1;
        differ += usize::from(class(x) != class(y));
        over1 += usize::from(d > step * 1.001);
        over_tol += usize::from(d > 1e-5);
        over2 += usize::from(d > 2.0 * step * 1.001);
    }

    println!(
        "office floor {:.0} m × {:.0} m, {} robots {} {seconds:.0} s, sonar rig of 8, 10 cm cells, seed {}",
        world.width(),
        world.height(),
        robots.len(),
        if args.wander {
            "wandering"
        } else {
            "touring rooms"
        },
        args.seed
    );
    println!(
        "robot maps: 64 × 64 cells of {b} byte(s) (rolling) against the whole floor in {b}-byte cells (full)\n",
        b = C::BYTES
    );
    println!("| team map | coverage | accuracy | obstacle precision | obstacle recall | Brier |");
    println!("|---|---|---|---|---|---|");
    row("rolling 64 × 64 windows, paged", &a.quality);
    row("full-size robot maps", &b.quality);
    println!(
        "\nper cell (either map known, {known} cells): |rolling − full| max {worst:.4}, mean {:.5}; class differs in {differ} ({:.2} %)",
        sum / known.max(1) as f64,
        100.0 * differ as f64 / known.max(1) as f64
    );
    println!(
        "cells more than 1e-5 apart: {over_tol}; more than one 1-byte step ({step:.4}): {over1}; more than two: {over2}"
    );
    println!(
        "\n| robot | bytes sent / s | packets | leave records | cells paged in | cells entered blocked | path (m) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (i, (w, r)) in windows.iter().zip(&robots).enumerate() {
        let s = w.stats();
        let path: f32 = r
            .path()
            .windows(2)
            .map(|p| (p[1].x - p[0].x).hypot(p[1].y - p[0].y))
            .sum();
        println!(
            "| {} | {:.0} | {} | {} | {} | {} | {path:.0} |",
            i + 1,
            s.bytes as f32 / seconds,
            s.packets,
            s.leaves,
            s.paged_in,
            s.blocked
        );
    }
    let ls = leader.stats();
    let explored = leader.map().region(CellIx::new(0, 0), width, height)?;
    let mut explored_cells = 0usize;
    for iy in 0..height {
        for ix in 0..width {
            if explored.probability(ix, iy) != Some(0.5) {
                explored_cells += 1;
            }
        }
    }
    let m2 = explored_cells as f64 * f64::from(CELL * CELL);
    println!(
        "\nleader: {} tiles of 64 × 64 ({:.1} MiB in memory), {} updates applied ({} records), {} page-ins, replies {:.0} B/s in all",
        leader.map().tiles(),
        leader.map().bytes() as f64 / 1048576.0,
        ls.applied,
        ls.records,
        ls.page_ins,
        ls.bytes as f32 / seconds
    );
    let n = commits(leader.store());
    if let Some(db) = &db {
        let bytes = std::fs::metadata(db)?.len();
        println!(
            "durable leader (redb, one transaction per update): {n} commits in {:.2} s of leader time = {:.0} commits/s; {:.1} MiB on disk for {m2:.0} m² explored = {:.0} B/m²",
            leader_time.as_secs_f64(),
            n as f64 / leader_time.as_secs_f64().max(1e-9),
            bytes as f64 / 1048576.0,
            bytes as f64 / m2.max(1e-9)
        );
    } else {
        println!(
            "leader in memory: {n} commits in {:.2} s of leader time",
            leader_time.as_secs_f64()
        );
    }
    if args.outage > 0.0 {
        println!(
            "link down for the first {:.0} s of every minute during the run",
            args.outage
        );
    }
    if args.loss > 0.0 {
        println!(
            "link: {:.0} % of packets lost each way during the run ({lost} lost), none in the last exchange",
            100.0 * args.loss
        );
    }
    println!("run time {:.1} s", elapsed.as_secs_f64());

    // Pictures and the map_server export.
    let scale = args.scale.max(1);
    let pic = |cells: &[f32]| -> Result<Image, cpm::Error> {
        Ok(Image::from_map(
            &GridView::from_slice(cells, width, height, geometry, clamp)?,
            scale,
        ))
    };
    let mut rolling = pic(&a.cells)?;
    for (i, r) in robots.iter().enumerate() {
        rolling.draw_path(r.path(), geometry, scale, robot_colour(i));
    }
    let fixed = pic(&b.cells)?;
    let occupied = world.occupied_cells(geometry, width, height);
    let truth_img = Image::from_truth(&occupied, width, height, scale)
        .ok_or("ground truth of the wrong size")?;
    rolling.save_png(args.out.join("team-rolling.png"))?;
    fixed.save_png(args.out.join("team-full.png"))?;
    let figure = Image::side_by_side(
        &[
            truth_img.labelled("ground truth"),
            rolling.labelled("team map, 64 x 64 rolling robots (paths)"),
            fixed.labelled("team map, full-size robot maps"),
        ],
        8,
    );
    figure.save_png(args.out.join("building.png"))?;
    leader
        .map()
        .write_map_server(CellIx::new(0, 0), width, height, &args.out, "team")?;
    println!(
        "wrote {}/building.png, team-rolling.png, team-full.png, team.pgm, team.yaml",
        args.out.display()
    );
    Ok(())
}

fn row(name: &str, q: &Quality) {
    let f = |v: Option<f32>| v.map_or("-".into(), |v| format!("{:.1} %", 100.0 * v));
    println!(
        "| {name} | {} | {} | {} | {} | {} |",
        f(q.coverage()),
        f(q.accuracy()),
        f(q.precision()),
        f(q.recall()),
        q.brier().map_or("-".into(), |b| format!("{b:.4}"))
    );
}

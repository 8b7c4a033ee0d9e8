//! The paper's experiment (§4.1, Fig. 4): five RC-tank robots with 8 sonars
//! each map an arena of polygonal obstacles; a team leader fuses their maps.
//!
//! ```text
//! cargo run --release --example team                 # the paper's setting
//! cargo run --release --example team -- --help       # robots, seconds, seed, multipath, ...
//! cargo run --release --example team -- --unknown-frames  # no shared frame
//! cargo run --release --example team -- --mcap-out team.mcap   # the team map's growth, for Foxglove
//! ```
//!
//! With `--unknown-frames` every robot but the first maps in its own
//! odometry frame; the leader places each robot's map from the maps alone
//! (`cpm_tools::align`) once they overlap enough, and keeps it apart until
//! then (`cpm_tools::sim::frames`).
//!
//! Prints the map quality of every robot and of the team map against the
//! ground truth, and writes PNG pictures (ground truth, each robot's map, the
//! team map, and a side-by-side figure like the paper's Fig. 4).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use cpm::Clamp;
use cpm::quality::{Quality, Thresholds, assess};
use cpm_tools::sim::render::{Image, robot_colour};
use cpm_tools::sim::scenario::{Config, Simulation};
use cpm_tools::sim::world::World;

/// Five simulated robots map a world together (CPM, paper §4.1).
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Robots in the team (1 to 5).
    #[arg(long, default_value_t = 5)]
    robots: usize,
    /// Seconds to simulate (5 sonar cycles per second).
    #[arg(long, default_value_t = 120.0)]
    seconds: f32,
    /// Seed of the sonar noise, multipath errors and tracker error.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Share of sonar readings replaced by a multipath error (0 to 1).
    #[arg(long, default_value_t = 0.0)]
    multipath: f32,
    /// Cell size in metres (at least 0.02).
    #[arg(long, default_value_t = 0.1)]
    cell_size: f32,
    /// Add the paper's tracker error (about 5 cm and 5°) to the poses.
    #[arg(long)]
    tracker_error: bool,
    /// Robots wander, avoiding obstacles with their own map, instead of
    /// driving scripted loops.
    #[arg(long)]
    wander: bool,
    /// Seconds between map exchanges with the team leader.
    #[arg(long, default_value_t = 2.0)]
    exchange_period: f32,
    /// Cap one reading's certainty at this Occup0 floor (0 to 0.5; opt-in,
    /// not in the paper).
    #[arg(long)]
    certainty_floor: Option<f32>,
    /// Lower clamp bound of the maps (the paper: 1e-6).
    #[arg(long, default_value_t = 1e-6)]
    clamp: f32,
    /// Metres of map beyond the arena on each side (0.4: the faces of the
    /// arena's walls lie on cell boundaries; 0.35: mid-cell).
    #[arg(long, default_value_t = 0.4)]
    margin: f32,
    /// Folder for the PNG files.
    #[arg(long, default_value = "team-map")]
    out: PathBuf,
    /// Pixels per cell in the pictures.
    #[arg(long, default_value_t = 3)]
    scale: usize,
    /// Robots 2 to 5 map in their own frames (their start poses, which the
    /// leader is not told); the leader estimates each frame from the maps.
    #[arg(long)]
    unknown_frames: bool,
    /// With --unknown-frames: seconds between the leader's attempts to
    /// place the robots it has not placed yet.
    #[arg(long, default_value_t = 10.0)]
    align_period: f32,
    /// Also write the leader's team map as it grows, as an MCAP file
    /// (nav_msgs/OccupancyGrid on /map, map_msgs/OccupancyGridUpdate on
    /// /map_updates, foxglove.Grid on /map_grid; simulated time).
    #[arg(long)]
    mcap_out: Option<PathBuf>,
    /// Whole team maps per simulated second in --mcap-out.
    #[arg(long, default_value_t = 0.5)]
    map_rate: f64,
    /// Updates per simulated second in --mcap-out between whole maps (the
    /// team map changes at each exchange).
    #[arg(long, default_value_t = 5.0)]
    update_rate: f64,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> Result<(), Box<dyn std::error::Error>> {
    if !(args.seconds.is_finite() && args.seconds >= 0.0) {
        return Err(format!(
            "seconds must be a non-negative number, not {}",
            args.seconds
        )
        .into());
    }
    let config = Config {
        robots: args.robots,
        seed: args.seed,
        cell_size: args.cell_size,
        multipath_rate: args.multipath,
        tracker_error: args.tracker_error,
        exchange_period: args.exchange_period,
        clamp: Clamp::symmetric(args.clamp)
            .map_err(|e| format!("--clamp {}: {e} (the lower bound, in (0, 0.5))", args.clamp))?,
        certainty_floor: args.certainty_floor,
        wander: args.wander,
        reference: false,
        margin: args.margin,
    };
    if args.unknown_frames {
        return unknown_frames(&args, config);
    }
    let started = Instant::now();
    let mut sim = Simulation::new(config, World::paper_arena())?;
    match &args.mcap_out {
        None => sim.run_until(args.seconds)?,
        Some(path) => {
            // The same cycles as one run_until, with the team map recorded
            // after every 0.2 s of simulated time.
            let rates = cpm_tools::mcap_out::Rates::from_hz(args.map_rate, args.update_rate);
            let mut recorder = cpm_tools::mcap_out::Recorder::create(path, rates)?;
            let mut t = 0.0f32;
            while t < args.seconds {
                t = (t + 0.2).min(args.seconds);
                sim.run_until(t)?;
                recorder.observe(f64::from(sim.seconds()), &sim.team_map()?)?;
            }
            sim.exchange()?;
            let w = recorder.finish(f64::from(sim.seconds()), &sim.team_map()?)?;
            println!(
                "wrote: {} ({} team maps, {} updates)",
                path.display(),
                w.maps,
                w.updates
            );
        }
    }
    // A last exchange, so that the team map holds every reading.
    sim.exchange()?;
    let elapsed = started.elapsed();

    let (geometry, width, height) = sim.shape();
    let t = Thresholds::DEFAULT;
    // The ground truth once, for every map assessed below.
    let truth = sim.truth();
    println!(
        "{} robot{}, {:.0} s ({} cycles of 8 sonars), {}×{} cells of {} cm, seed {}, multipath {:.0}%{}",
        sim.members().len(),
        if sim.members().len() == 1 { "" } else { "s" },
        sim.seconds(),
        sim.cycles(),
        width,
        height,
        geometry.cell_size() * 100.0,
        args.seed,
        args.multipath * 100.0,
        if args.tracker_error {
            ", tracker error 5 cm / 5°"
        } else {
            ""
        },
    );
    println!(
        "map quality against ground truth (known: p <= {} free, p >= {} occupied):\n",
        t.free_at, t.occupied_at
    );
    println!(
        "| map | coverage | accuracy | obstacle precision | obstacle recall | Brier | log-loss (bit) | cells sent |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (i, m) in sim.members().iter().enumerate() {
        let q = assess(&sim.robot_map(i)?, &truth, t)?;
        row(&format!("robot {}", i + 1), &q, &m.cells_sent.to_string());
    }
    let q = assess(&sim.team_map()?, &truth, t)?;
    row("**team**", &q, "");
    println!(
        "\nsimulated in {:.2} s wall time ({} sonar readings)",
        elapsed.as_secs_f64(),
        sim.members().iter().map(|m| m.readings).sum::<usize>()
    );

    std::fs::create_dir_all(&args.out)?;
    if args.scale == 0 {
        return Err("--scale must be at least 1 (pixels per cell)".into());
    }
    let scale = args.scale;
    let occupied = sim.world().occupied_cells(geometry, width, height);
    let mut truth = Image::from_truth(&occupied, width, height, scale)
        .ok_or("ground truth of the wrong size")?;
    let mut team = Image::from_map(&sim.team_map()?, scale);
    let mut robots = Vec::new();
    for (i, m) in sim.members().iter().enumerate() {
        let mut img = Image::from_map(&sim.robot_map(i)?, scale);
        for pic in [&mut img, &mut team, &mut truth] {
            pic.draw_path(m.robot.path(), geometry, scale, robot_colour(i));
        }
        robots.push(img);
    }
    let mut written = Vec::new();
    let mut save = |img: &Image, name: &str| -> std::io::Result<()> {
        let path = args.out.join(name);
        img.save_png(&path)?;
        written.push(path);
        Ok(())
    };
    save(&truth, "truth.png")?;
    for (i, img) in robots.iter().enumerate() {
        save(img, &format!("robot-{}.png", i + 1))?;
    }
    save(&team, "team.png")?;
    // Fig. 4: ground truth, every robot's map, the team map.
    let mut panels = vec![truth.labelled("ground truth")];
    for (i, img) in robots.iter().enumerate() {
        panels.push(img.labelled(&format!("robot {}", i + 1)));
    }
    panels.push(team.labelled("team map"));
    let columns = if panels.len() > 4 {
        panels.len().div_ceil(2)
    } else {
        panels.len()
    };
    save(&Image::tiled(&panels, columns, 4 * scale), "figure.png")?;
    println!("\nwrote:");
    for p in &written {
        println!("  {}", p.display());
    }
    Ok(())
}

/// The team without a shared frame, beside the team with one (same seed,
/// same readings).
fn unknown_frames(args: &Args, config: Config) -> Result<(), Box<dyn std::error::Error>> {
    use cpm_tools::sim::frames::{FramedTeam, FramesConfig, Placement};
    if !(args.align_period.is_finite() && args.align_period > 0.0) {
        return Err("--align-period must be a positive number of seconds".into());
    }
    let started = Instant::now();
    let mut known = Simulation::new(config.clone(), World::paper_arena())?;
    known.run_until(args.seconds)?;
    known.exchange()?;
    let framed_config = FramesConfig {
        robots: config.robots,
        seed: config.seed,
        cell_size: config.cell_size,
        tracker_error: config.tracker_error,
        exchange_period: config.exchange_period,
        align_period: args.align_period,
        margin: config.margin,
        wander: config.wander,
        ..FramesConfig::default()
    };
    let mut team = FramedTeam::new(framed_config, World::paper_arena())?;
    team.run_until(args.seconds)?;
    let elapsed = started.elapsed();
    let t = Thresholds::DEFAULT;
    let truth = known.truth();
    println!(
        "{} robots, {:.0} s, seed {}, robot 1's frame is the team's; robots 2-{} in their own (their start poses)\n",
        team.members().len(),
        team.seconds(),
        args.seed,
        team.members().len()
    );
    println!(
        "| robot | frame (truth) | placed at | estimate | start position error | heading error | attempts | time per attempt |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (i, m) in team.members().iter().enumerate() {
        let f = m.frame;
        let truth_s = format!("({:.2}, {:.2}, {:.1}°)", f.x, f.y, f.theta.to_degrees());
        let per = if m.attempts == 0 {
            "-".to_string()
        } else {
            format!("{:.2} s", m.align_time.as_secs_f64() / m.attempts as f64)
        };
        match m.placement {
            Placement::Reference => {
                println!("| {} | {truth_s} | reference | - | - | - | - | - |", i + 1)
            }
            Placement::Candidate { at, estimate } => println!(
                "| {} | {truth_s} | kept apart (unconfirmed candidate at {at:.0} s: ({:.2}, {:.2}, {:.1}°)) | - | - | - | {} | {per} |",
                i + 1,
                estimate.frame.x,
                estimate.frame.y,
                estimate.frame.theta.to_degrees(),
                m.attempts
            ),
            Placement::Apart(r) => println!(
                "| {} | {truth_s} | kept apart | {} | - | - | {} | {per} |",
                i + 1,
                r.map_or("not tried".to_string(), |r| r.to_string()),
                m.attempts
            ),
            Placement::Placed { at, estimate } => {
                let e = estimate.frame;
                let dh = (e.theta - f.theta).rem_euclid(std::f32::consts::TAU);
                let dh = dh.min(std::f32::consts::TAU - dh).to_degrees();
                // Where the estimate puts the robot's start (its frame's
                // origin), against where it was.
                let start_error = (e.x - f.x).hypot(e.y - f.y);
                println!(
                    "| {} | {truth_s} | {at:.0} s | ({:.2}, {:.2}, {:.1}°), score {:.2}, runner-up {:.2}, agreement {:.2} | {:.3} m | {dh:.2}° | {} | {per} |",
                    i + 1,
                    e.x,
                    e.y,
                    e.theta.to_degrees(),
                    estimate.score,
                    estimate.runner_up,
                    estimate.agreement,
                    start_error,
                    m.attempts
                );
            }
        }
    }
    println!(
        "\nmap quality against ground truth (known: p <= {} free, p >= {} occupied):\n",
        t.free_at, t.occupied_at
    );
    println!(
        "| map | coverage | accuracy | obstacle precision | obstacle recall | Brier | log-loss (bit) | cells sent |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    row("robot 1", &assess(&known.robot_map(0)?, &truth, t)?, "");
    row(
        "team, shared frame",
        &assess(&known.team_map()?, &truth, t)?,
        "",
    );
    row(
        "**team, unknown frames**",
        &assess(&team.team_map()?, &truth, t)?,
        "",
    );
    println!(
        "\nsimulated both in {:.2} s wall time",
        elapsed.as_secs_f64()
    );
    std::fs::create_dir_all(&args.out)?;
    let img = Image::from_map(&team.team_map()?, args.scale.max(1));
    let path = args.out.join("team-unknown-frames.png");
    img.save_png(&path)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn row(name: &str, q: &Quality, sent: &str) {
    let pct = |x: Option<f32>| x.map_or("-".into(), |v| format!("{:.1}%", 100.0 * v));
    let num = |x: Option<f32>, d: usize| x.map_or("-".into(), |v| format!("{v:.d$}"));
    println!(
        "| {name} | {} | {} | {} | {} | {} | {} | {sent} |",
        pct(q.coverage()),
        pct(q.accuracy()),
        pct(q.precision()),
        pct(q.recall()),
        num(q.brier(), 4),
        num(q.log_loss(), 3),
    );
}

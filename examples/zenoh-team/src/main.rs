//! A `cpm` team over a real network: a leader process and robot processes
//! exchange wire packets through Zenoh on loopback TCP. See the README.
//!
//! ```text
//! cargo run --release --manifest-path examples/zenoh-team/Cargo.toml -- run --robots 5 --seconds 60
//! cargo run --release --manifest-path examples/zenoh-team/Cargo.toml -- run --table
//! cargo run --release --manifest-path examples/zenoh-team/Cargo.toml -- run --rolling --table
//! cargo run --release --manifest-path examples/zenoh-team/Cargo.toml -- run --unknown-frames --wander
//! ```

mod clock;
mod floor;
mod frames;
mod leader;
mod robot;
mod rolling;
mod run;
mod session;
mod team;
mod transport;

#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};

use crate::team::{Plan, RATE_HZ};

/// A cpm team over Zenoh on loopback TCP.
#[derive(Parser, Debug)]
#[command(version)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Spawn the leader and the robot processes, wait, check the team map
    /// against a single-process run and print the measurements.
    Run(RunArgs),
    /// The leader (spawned by `run`).
    Leader {
        #[command(flatten)]
        common: Common,
        /// Folder for the team map.
        #[arg(long)]
        out: PathBuf,
    },
    /// One or more robots, each with its own Zenoh session (spawned by `run`).
    Robot {
        #[command(flatten)]
        common: Common,
        /// A robot of this process (0-based; repeat for several).
        #[arg(long = "id", required = true)]
        ids: Vec<u8>,
    },
}

/// What the leader and robot processes are told by `run`.
#[derive(Args, Debug, Clone)]
struct Common {
    #[arg(long)]
    robots: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sonar cycles per robot (5 per simulated second).
    #[arg(long)]
    cycles: u64,
    #[arg(long, default_value_t = 10)]
    exchange_cycles: u64,
    #[arg(long, default_value_t = 1024)]
    packet: usize,
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    stagger: bool,
    #[arg(long)]
    port: u16,
    #[arg(long, default_value_t = 10.0)]
    speedup: f64,
    /// Wall-clock seconds before the process gives up.
    #[arg(long)]
    timeout: f64,
    /// fixed (the paper's arena, shared frame), rolling (roaming robots
    /// with 64 × 64 windows on the office floor), frames (robots in
    /// unknown frames).
    #[arg(long, default_value = "fixed")]
    mode: String,
    /// frames: robots wander instead of driving their loops.
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    wander: bool,
    /// frames: seconds between the leader's attempts to place robots.
    #[arg(long, default_value_t = 10.0)]
    align_period: f32,
}

#[derive(Args, Debug, Clone)]
struct RunArgs {
    /// Robots in the team (up to 5: the paper's scripted loops; more: wandering).
    #[arg(long, default_value_t = 5)]
    robots: usize,
    /// Simulated seconds each robot maps (5 sonar cycles per second)
    /// [default: 60; 600 with --rolling; 120 with --unknown-frames].
    #[arg(long)]
    seconds: Option<f64>,
    /// Simulated seconds per wall-clock second.
    #[arg(long)]
    speedup: Option<f64>,
    /// Robots per robot process [default: 1 up to 20 robots, else 25].
    #[arg(long)]
    per_process: Option<usize>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds between exchanges.
    #[arg(long, default_value_t = 2.0)]
    exchange_period: f64,
    /// Bytes of one wire packet at most.
    #[arg(long, default_value_t = 1024)]
    packet: usize,
    /// Robot k exchanges k cycles after robot 0 (mod the exchange period)
    /// instead of every robot in the same cycle.
    #[arg(long)]
    stagger: bool,
    /// The leader's TCP port on 127.0.0.1 [default: a free one].
    #[arg(long)]
    port: Option<u16>,
    /// Folder for the team maps.
    #[arg(long, default_value = "zenoh-team-out")]
    out: PathBuf,
    /// Wall-clock limit of one run, seconds [default: 3 × simulated time /
    /// speed-up + 60].
    #[arg(long)]
    timeout: Option<f64>,
    /// Run 5, 20 and 100 robots (with --rolling: 5 and 20) and print one
    /// table.
    #[arg(long)]
    table: bool,
    /// Robots that roam the 48 m × 32 m office floor holding only a
    /// 64 × 64 window of 1-byte cells each, paging what leaves to the
    /// leader's tiled team map (cpm-leader's protocol over Zenoh).
    #[arg(long)]
    rolling: bool,
    /// Robots 2-5 map in their own frames (their start poses, which the
    /// leader is not told); the leader places each from the maps once they
    /// overlap enough and keeps it apart until then (at most 5 robots).
    #[arg(long)]
    unknown_frames: bool,
    /// With --unknown-frames: robots wander instead of driving the
    /// paper's scripted loops.
    #[arg(long)]
    wander: bool,
    /// With --unknown-frames: seconds between the leader's attempts to
    /// place the robots not placed yet.
    #[arg(long, default_value_t = 10.0)]
    align_period: f32,
}

/// The speed-up when none is given: the 5-robot run takes 6 s of wall time
/// per minute mapped, and so does every team size (see the README).
const DEFAULT_SPEEDUP: f64 = 10.0;

fn plan(
    robots: usize,
    seed: u64,
    cycles: u64,
    exchange_cycles: u64,
    packet: usize,
    stagger: bool,
) -> Plan {
    Plan {
        stagger,
        robots,
        seed,
        cycles,
        exchange_cycles: exchange_cycles.max(1),
        packet,
    }
}

impl Common {
    /// The plan a leader or robot process was started with.
    fn plan(&self) -> Plan {
        plan(
            self.robots,
            self.seed,
            self.cycles,
            self.exchange_cycles,
            self.packet,
            self.stagger,
        )
    }
}

/// `--timeout` seconds as a `Duration`: an error, not a panic, for a
/// negative, infinite or NaN value.
fn timeout(seconds: f64) -> Result<Duration, Box<dyn std::error::Error>> {
    Duration::try_from_secs_f64(seconds).map_err(|_| {
        format!("--timeout must be a non-negative number of seconds, not {seconds}").into()
    })
}

fn main() -> ExitCode {
    match go(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn go(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Cmd::Leader { common: c, out } => {
            let limit = timeout(c.timeout)?;
            let ready = || println!("READY");
            let report = match c.mode.as_str() {
                "fixed" => leader::run_zenoh(&c.plan(), c.port, &out, limit, ready)?,
                "rolling" => rolling::net::lead_zenoh(&c.plan(), c.port, &out, limit, ready)?,
                "frames" => {
                    frames::net::lead_zenoh(&c.plan(), c.align_period, c.port, &out, limit, ready)?
                }
                m => return Err(format!("--mode {m}: fixed, rolling or frames").into()),
            };
            println!("REPORT {report}");
        }
        Cmd::Robot { common: c, ids } => {
            let limit = timeout(c.timeout)?;
            let report = match c.mode.as_str() {
                "fixed" => robot::run_zenoh(&ids, &c.plan(), c.port, c.speedup, limit)?,
                "rolling" => rolling::net::roam_zenoh(&ids, &c.plan(), c.port, c.speedup, limit)?,
                "frames" => {
                    frames::net::map_zenoh(&ids, &c.plan(), c.wander, c.port, c.speedup, limit)?
                }
                m => return Err(format!("--mode {m}: fixed, rolling or frames").into()),
            };
            println!("REPORT {report}");
        }
        Cmd::Run(a) if a.rolling => run_rolling(&a)?,
        Cmd::Run(a) if a.unknown_frames => run_frames(&a)?,
        Cmd::Run(a) => {
            let seconds = a.seconds.unwrap_or(60.0);
            if !(seconds.is_finite() && seconds > 0.0) {
                return Err("--seconds must be positive".into());
            }
            let teams = if a.table {
                vec![5, 20, 100]
            } else {
                vec![a.robots]
            };
            if teams.iter().any(|&n| n == 0 || n > 256) {
                return Err("--robots must be 1 to 256 (robot ids are one byte)".into());
            }
            let command: Vec<String> = std::env::args().skip(1).collect();
            let started = Instant::now();
            let mut rows = Vec::new();
            for n in teams {
                let speedup = a.speedup.unwrap_or(DEFAULT_SPEEDUP);
                if !(speedup.is_finite() && speedup > 0.0) {
                    return Err("--speedup must be positive".into());
                }
                let cycles = (seconds * RATE_HZ).round() as u64;
                let exchange_cycles = (a.exchange_period * RATE_HZ).round() as u64;
                let limit = timeout(a.timeout.unwrap_or(3.0 * seconds / speedup + 60.0))?;
                let setup = run::Setup {
                    plan: plan(n, a.seed, cycles, exchange_cycles, a.packet, a.stagger),
                    speedup,
                    per_process: a.per_process.unwrap_or(if n <= 20 { 1 } else { 25 }),
                    port: a.port,
                    out: a.out.clone(),
                    timeout: limit,
                };
                eprintln!("running {n} robots ...");
                let row = run::run(&setup)?;
                eprintln!("  done in {:.1} s", row.wall);
                rows.push(row);
            }
            println!(
                "`zenoh-team {}`, {:.0} s in all:\n",
                command.join(" "),
                started.elapsed().as_secs_f64()
            );
            print!("{}", run::table(&rows));
            println!(
                "\nThe team maps agree with the single-process runs (asserted: max |Δ| <= 1e-7); team maps in {}/.",
                a.out.display()
            );
        }
    }
    Ok(())
}

/// `run --rolling`: 5 and 20 robots with `--table`, else `--robots`.
fn run_rolling(a: &RunArgs) -> Result<(), Box<dyn std::error::Error>> {
    let seconds = a.seconds.unwrap_or(600.0);
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err("--seconds must be positive".into());
    }
    let teams = if a.table { vec![5, 20] } else { vec![a.robots] };
    if teams.iter().any(|&n| n == 0 || n > 256) {
        return Err("--robots must be 1 to 256 (robot ids are one byte)".into());
    }
    let speedup = a.speedup.unwrap_or(DEFAULT_SPEEDUP);
    if !(speedup.is_finite() && speedup > 0.0) {
        return Err("--speedup must be positive".into());
    }
    let command: Vec<String> = std::env::args().skip(1).collect();
    let started = Instant::now();
    let mut rows = Vec::new();
    for n in teams {
        let cycles = (seconds * RATE_HZ).round() as u64;
        let exchange_cycles = (a.exchange_period * RATE_HZ).round() as u64;
        let setup = run::Setup {
            plan: plan(n, a.seed, cycles, exchange_cycles, a.packet, false),
            speedup,
            per_process: a.per_process.unwrap_or(if n <= 20 { 1 } else { 25 }),
            port: a.port,
            out: a.out.clone(),
            timeout: timeout(a.timeout.unwrap_or(3.0 * seconds / speedup + 60.0))?,
        };
        eprintln!("running {n} rolling robots ...");
        rows.push(rolling::run::run(&setup)?);
    }
    println!(
        "`zenoh-team {}`, {:.0} s in all:\n",
        command.join(" "),
        started.elapsed().as_secs_f64()
    );
    print!("{}", rolling::run::table(&rows));
    println!(
        "\nThe team maps over Zenoh equal the in-process runs bit for bit (asserted), and every robot's protocol counts equal its in-process twin's (asserted). Pictures in {}/rolling-<N>-robots/.",
        a.out.display()
    );
    Ok(())
}

/// `run --unknown-frames`: the paper's team (up to 5 robots) in unknown
/// frames.
fn run_frames(a: &RunArgs) -> Result<(), Box<dyn std::error::Error>> {
    let seconds = a.seconds.unwrap_or(120.0);
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err("--seconds must be positive".into());
    }
    if !(1..=5).contains(&a.robots) {
        return Err("--unknown-frames: --robots must be 1 to 5 (the paper's team)".into());
    }
    if !(a.align_period.is_finite() && a.align_period > 0.0) {
        return Err("--align-period must be a positive number of seconds".into());
    }
    let speedup = a.speedup.unwrap_or(DEFAULT_SPEEDUP);
    if !(speedup.is_finite() && speedup > 0.0) {
        return Err("--speedup must be positive".into());
    }
    let command: Vec<String> = std::env::args().skip(1).collect();
    let started = Instant::now();
    let cycles = (seconds * RATE_HZ).round() as u64;
    let exchange_cycles = (a.exchange_period * RATE_HZ).round() as u64;
    let setup = frames::run::Setup {
        plan: plan(a.robots, a.seed, cycles, exchange_cycles, a.packet, false),
        wander: a.wander,
        align_period: a.align_period,
        speedup,
        port: a.port,
        out: a.out.clone(),
        timeout: timeout(a.timeout.unwrap_or(3.0 * seconds / speedup + 120.0))?,
    };
    eprintln!("running {} robots in unknown frames ...", a.robots);
    let tables = frames::run::run(&setup)?;
    println!(
        "`zenoh-team {}`, {:.0} s in all:\n",
        command.join(" "),
        started.elapsed().as_secs_f64()
    );
    print!("{tables}");
    Ok(())
}

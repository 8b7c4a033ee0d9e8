//! `cpm-replay`: map a CARMEN log, a sonar log or a ROS 2 bag (rosbag2
//! MCAP) with `cpm` and write the map as PNG and as a ROS `map_server` PGM +
//! YAML pair, and with `--mcap-out` its growth as an MCAP file.

#![forbid(unsafe_code)]

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, ValueEnum};
use cpm::{Clamp, NoEcho};
use cpm_tools::carmen::{BadBeams, FlaserAngles};
use cpm_tools::mcap_out::{Rates, Recorder};
use cpm_tools::replay::{self, Options, Settings, WallsKept};
use cpm_tools::rosbag::{self, PoseSource};
use cpm_tools::{Policy, eval, mapio};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// `--no-return`: `ignore`, `free` or `free-up-to=<metres>`.
fn parse_no_return(s: &str) -> Result<NoEcho, String> {
    match s {
        "ignore" => Ok(NoEcho::Ignore),
        "free" => Ok(NoEcho::FreeToRange),
        _ => {
            let d = s
                .strip_prefix("free-up-to=")
                .ok_or_else(|| format!("expected ignore, free or free-up-to=<m>, got {s:?}"))?;
            let d: f32 = d.parse().map_err(|e| format!("{d:?}: {e}"))?;
            cpm::FieldOfView::POLAROID_6500
                .with_no_echo(NoEcho::FreeUpTo(d))
                .map(|f| f.no_echo())
                .map_err(|e| format!("free-up-to={d}: {e}"))
        }
    }
}

/// `--clamp`: `paper` or `LO,HI`.
fn parse_clamp(s: &str) -> Result<Clamp, String> {
    if s == "paper" {
        return Ok(Clamp::PAPER);
    }
    let (lo, hi) = s
        .split_once(',')
        .ok_or_else(|| format!("expected paper or LO,HI, got {s:?}"))?;
    let num = |x: &str| x.trim().parse::<f32>().map_err(|e| format!("{x:?}: {e}"));
    Clamp::new(num(lo)?, num(hi)?).map_err(|e| format!("clamp {s}: {e}"))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AnglesArg {
    /// The fan symmetric about the heading (180 beams: -89.5..+89.5 deg).
    Symmetric,
    /// The first FLASER beam at -90 degrees (180 beams: -90..+89 deg).
    Edge,
}

/// Replay a CARMEN laser log, a cpm sonar log or a ROS 2 bag (an .mcap
/// file or a rosbag2 folder; told apart by content, .gz read
/// transparently) into a cpm occupancy map.
///
/// The sensor model defaults to the setting recommended for a 2-D laser
/// (no return ignored, free floor 0.48, occupied floor 0.36, paper
/// clamp, pattern oversampled twice, 0.1 m, 30 m); --paper
/// starts from the paper's model instead (no return frees the cone, no
/// floors). Each flag below overrides one value of that starting point.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The log file.
    log: PathBuf,
    /// Start from the paper's model instead of the recommended laser
    /// setting.
    #[arg(long)]
    paper: bool,
    /// Cell size, metres [default: 0.1].
    #[arg(long)]
    cell_size: Option<f32>,
    /// Longest range mapped, metres [default: 30].
    #[arg(long)]
    max_range: Option<f32>,
    /// What a "no return" reading (at or above the log's maximum) does:
    /// ignore, free (the whole cone, to --max-range) or free-up-to=M (metres)
    /// [default: ignore; --paper: free].
    #[arg(long, value_parser = parse_no_return)]
    no_return: Option<NoEcho>,
    /// A free reading puts a cell at no less than this, in [0, 0.5)
    /// [default: 0.48; --paper: 0].
    #[arg(long)]
    free_floor: Option<f32>,
    /// An occupied reading puts a cell at no more than 1 - this, in
    /// [0, 0.5) [default: 0.36; --paper: 0].
    #[arg(long)]
    occupied_floor: Option<f32>,
    /// Raise every pattern entry's Occup0 to at least this (0 < F < 0.5)
    /// [default: none].
    #[arg(long)]
    certainty_floor: Option<f32>,
    /// The map's bounds: paper ([1e-6, 1 - 1e-6]) or LO,HI [default:
    /// paper].
    #[arg(long, value_parser = parse_clamp)]
    clamp: Option<Clamp>,
    /// The pattern's oversampling factor K, 1 to 8 (1: the paper's SOP)
    /// [default: 2; --paper: 1].
    #[arg(long)]
    oversample: Option<u32>,
    /// Map only the first N scans.
    #[arg(long)]
    limit: Option<usize>,
    /// The maximum reading of the log ("no return"), metres; default from
    /// the log, else 50.
    #[arg(long)]
    max_reading: Option<f32>,
    /// Beam layout of FLASER lines.
    #[arg(long, value_enum, default_value_t = AnglesArg::Symmetric)]
    flaser_angles: AnglesArg,
    /// Stop at the first bad line instead of skipping it.
    #[arg(long)]
    strict: bool,
    /// Call a line with a NaN, infinite or negative reading bad, instead of
    /// skipping that beam only.
    #[arg(long)]
    reject_bad_beams: bool,
    /// Also map with the ray-casting baseline and, with --reference, score
    /// both.
    #[arg(long)]
    baseline: bool,
    /// A published picture of the map (PNG) to score the maps against
    /// (occupied-cell F1).
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Also write the map's growth as an MCAP file: nav_msgs/OccupancyGrid
    /// on /map, map_msgs/OccupancyGridUpdate on /map_updates,
    /// foxglove.Grid on /map_grid.
    #[arg(long)]
    mcap_out: Option<PathBuf>,
    /// Whole maps per second of log time in --mcap-out (0: after every
    /// scan).
    #[arg(long, default_value_t = 1.0)]
    map_rate: f64,
    /// Updates per second of log time in --mcap-out between whole maps (0:
    /// after every scan).
    #[arg(long, default_value_t = 10.0)]
    update_rate: f64,
    /// Bags: the LaserScan or Range topic to map [default: the first
    /// LaserScan topic, else every Range topic].
    #[arg(long)]
    scan_topic: Option<String>,
    /// Bags: where poses come from (auto: TF if the bag has /tf, else
    /// odometry).
    #[arg(long, value_enum, default_value_t = PosesArg::Auto)]
    poses: PosesArg,
    /// Bags: the frame the map is in [default: the top of each scan's
    /// frame chain].
    #[arg(long)]
    fixed_frame: Option<String>,
    /// Bags: longest gap between two pose samples interpolated across,
    /// seconds.
    #[arg(long, default_value_t = 1.0)]
    max_pose_gap: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PosesArg {
    /// TF if the bag has a moving TF topic, else odometry.
    Auto,
    /// The TF tree (/tf, /tf_static).
    Tf,
    /// nav_msgs/Odometry, with /tf_static for the sensor's mount.
    Odom,
}

impl Args {
    fn settings(&self) -> Settings {
        let mut s = if self.paper {
            Settings::paper()
        } else {
            Settings::recommended_laser()
        };
        s.cell_size = self.cell_size.unwrap_or(s.cell_size);
        s.max_range = self.max_range.unwrap_or(s.max_range);
        s.no_return = self.no_return.unwrap_or(s.no_return);
        s.free_floor = self.free_floor.unwrap_or(s.free_floor);
        s.occupied_floor = self.occupied_floor.unwrap_or(s.occupied_floor);
        s.certainty_floor = self.certainty_floor.or(s.certainty_floor);
        s.clamp = self.clamp.unwrap_or(s.clamp);
        s.oversample = self.oversample.unwrap_or(s.oversample);
        s
    }
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cpm-replay: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> Result<(), Box<dyn std::error::Error>> {
    let options = Options {
        settings: args.settings(),
        limit: args.limit,
        policy: if args.strict {
            Policy::Stop
        } else {
            Policy::Skip
        },
        carmen: cpm_tools::carmen::Options {
            max_reading: args.max_reading,
            flaser_angles: match args.flaser_angles {
                AnglesArg::Symmetric => FlaserAngles::Symmetric,
                AnglesArg::Edge => FlaserAngles::Edge,
            },
            bad_beams: if args.reject_bad_beams {
                BadBeams::RejectLine
            } else {
                BadBeams::Skip
            },
        },
        rosbag: rosbag::Options {
            scan_topic: args.scan_topic.clone(),
            poses: match args.poses {
                PosesArg::Auto => PoseSource::Auto,
                PosesArg::Tf => PoseSource::Tf,
                PosesArg::Odom => PoseSource::Odometry,
            },
            fixed_frame: args.fixed_frame.clone(),
            max_pose_gap: args.max_pose_gap,
        },
        baseline: args.baseline,
        ..Options::default()
    };
    let bar = ProgressBar::new(0);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scans {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let (report, recorded) = match &args.mcap_out {
        None => (replay::run(&args.log, &options, &mut progress)?, None),
        Some(path) => {
            let rates = Rates::from_hz(args.map_rate, args.update_rate);
            let mut recorder = Recorder::create(path, rates)?;
            let (mut failed, mut last) = (None, 0.0f64);
            let report =
                replay::run_observed(&args.log, &options, &mut progress, &mut |s, map| {
                    last = last.max(s.stamp);
                    if failed.is_none() {
                        failed = recorder.observe(s.stamp, map).err();
                    }
                })?;
            if let Some(e) = failed {
                return Err(e.into());
            }
            let written = recorder.finish(last, &report.map.view()?)?;
            (report, Some((path, written)))
        }
    };
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out)?;
    let png = args.out.join("map.png");
    mapio::write_png_file(&report.map, &png)?;
    let (pgm, yaml) = mapio::write_ros_map(&report.map, &args.out, "map")?;
    let g = report.map.geometry();
    println!(
        "log: {} ({:?}), map {} x {} cells of {} m, origin ({}, {})",
        args.log.display(),
        report.kind,
        report.map.width(),
        report.map.height(),
        g.cell_size(),
        g.origin_x(),
        g.origin_y()
    );
    println!("settings: {}", report.settings.label());
    println!(
        "pattern: {:.2} deg cone, {} m",
        report.beam_angle.to_degrees(),
        report.pattern_range
    );
    println!(
        "scans used: {}, beams: {} ({} echoes, {} cones free, {} no return freed up to a range, {} no return ignored, {} bad beams skipped, {} below min range), scans refused: {}, lines skipped: {}",
        report.scans,
        report.beams,
        report.echoes,
        report.free_beams,
        report.free_up_to_beams,
        report.ignored_no_return,
        report.bad_beams,
        report.below_min_range,
        report.update_errors,
        report.skipped_lines
    );
    let per_scan = |s: f64| s / report.scans.max(1) as f64 * 1e3;
    println!(
        "time: {:.3} s whole replay ({:.3} s without baseline and wall tracking), update_scan {:.3} ms per scan",
        report.total_seconds,
        report.cpm_seconds(),
        per_scan(report.update_seconds)
    );
    let walls = |name: &str, w: WallsKept| {
        println!(
            "walls kept {name}: {:.3} ({} of {} ever-occupied cells; {} occupied at the end)",
            w.share(),
            w.kept,
            w.ever,
            w.occupied
        );
    };
    walls("cpm", report.walls);
    if let Some(w) = report.baseline_walls {
        walls("baseline", w);
    }
    if let Some((path, w)) = recorded {
        println!(
            "wrote: {} ({} maps on /map and /map_grid, {} updates on /map_updates)",
            path.display(),
            w.maps,
            w.updates
        );
    }
    println!("wrote: {}", png.display());
    println!("wrote: {}", pgm.display());
    println!("wrote: {}", yaml.display());
    if let Some(base) = &report.baseline {
        let path = args.out.join("baseline.png");
        mapio::write_png_file(base, &path)?;
        println!(
            "baseline: {:.3} ms per scan",
            per_scan(report.baseline_seconds)
        );
        println!("wrote: {}", path.display());
    }
    if let Some(reference) = &args.reference {
        let published = eval::Reference::open(reference)?;
        let view = report.map.view()?;
        let (mut fit, own) = eval::fit(&published, &view)?;
        // Both maps come from the same poses, so the picture has one true
        // placement: take whichever map's search found the better one and
        // score both there.
        if let Some(base) = &report.baseline {
            let (bfit, bscore) = eval::fit(&published, base)?;
            if bscore.f1 > own.f1 {
                fit = bfit;
            }
        }
        println!(
            "fit of {}: {:.4} m/pixel, top-left corner at ({:.2}, {:.2})",
            reference.display(),
            fit.scale,
            fit.offset_x,
            fit.offset_y
        );
        let show = |name: &str, s: eval::Score| {
            println!(
                "F1 {name}: {:.3} (precision {:.3}, recall {:.3}; {} map pixels, {} picture pixels)",
                s.f1, s.precision, s.recall, s.map_pixels, s.reference_pixels
            );
        };
        show("cpm", eval::score(&published, &view, &fit));
        if let Some(base) = &report.baseline {
            show("baseline", eval::score(&published, base, &fit));
        }
    }
    Ok(())
}

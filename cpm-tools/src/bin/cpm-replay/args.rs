//! The command line: flags, grouped by what they touch, and their
//! conversion to [`Options`]. Flags of one input format are in that
//! format's group; a further format adds its group and one arm in
//! [`Args::options`].

use std::path::PathBuf;

use clap::{Parser, ValueEnum};
use cpm::{Clamp, NoEcho};
use cpm_tools::Policy;
use cpm_tools::carmen::{self, BadBeams, FlaserAngles};
use cpm_tools::replay::{Options, Settings};
use cpm_tools::rosbag::{self, PoseSource};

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

/// `--bounds`: `X0,Y0,X1,Y1` metres, X0 < X1 and Y0 < Y1.
fn parse_bounds(s: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x0, y0, x1, y1] if x0 < x1 && y0 < y1 && v.iter().all(|x| x.is_finite()) => {
            Ok([x0, y0, x1, y1])
        }
        _ => Err(format!(
            "expected X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1, got {s:?}"
        )),
    }
}

/// `--max-speed`: a positive number of m/s, or `inf`.
fn parse_speed(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{s:?}: {e}"))?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "the maximum speed must be positive (or inf), got {s}"
        ))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AnglesArg {
    /// The fan symmetric about the heading (180 beams: -89.5..+89.5 deg).
    Symmetric,
    /// The first FLASER beam at -90 degrees (180 beams: -90..+89 deg).
    Edge,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PosesArg {
    /// TF if the bag has a moving TF topic, else odometry.
    Auto,
    /// The TF tree (/tf, /tf_static).
    Tf,
    /// nav_msgs/Odometry, with /tf_static for the sensor's mount.
    Odom,
}

const AFTER_HELP: &str = "\
Damaged logs. Nothing read is lost and everything left out is said:
  - a bad line is skipped and listed with its line number and reason (the
    summary lists the first --list N and counts the rest; --verbose lists
    all, --skipped-lines FILE writes all to FILE);
  - a scan whose pose lies farther from the last kept scan than
    --max-speed x (time between them, counted as 1 s at least and 10 s at
    most) is skipped with its pose and never sizes the map; 5 consistent
    scans after a jump are a real move and are kept;
  - an input that breaks off (truncated or corrupt .gz, half-written last
    line) is mapped up to the break: the map is written as usual with a
    warning naming the file, the line and the byte offset.

No return. Which readings mean \"the laser saw nothing\" is decided from
the data: a value that repeats exactly (at least 3 times and 1 reading in
1000) and holds twice as many readings as all values within 0.5 m of it
together is a code; the highest such value, unless it holds over half the
readings, is the laser's no-return code. A header limit (PARAM
robot_front_laser_max) is a range, not a code: it is used as one only when
the data has no code and the readings at or above it take at most two
values. The summary says what was decided and why, and warns when the
choice looks doubtful. --max-reading overrides the decision; --no-return
says what a no return does.

Scoring. --reference searches rotation (modulo 90 degrees from the walls'
directions, then the four quarter-turns, then +-1 degree), scale and
offset, and prints occupied-cell and free-space agreement; it warns when
the best placement found scores too low to mean anything.

Exit status: 0 the map was written; 1 an error (nothing written, the
message names the file); 2 a bad command line; 3 under --strict, the map
was written but the input broke off or scans were skipped for pose jumps.";

/// Replay a CARMEN laser log, a cpm sonar log or a ROS 2 bag (an .mcap
/// file or a rosbag2 folder; told apart by content, .gz read
/// transparently) into a cpm occupancy map.
///
/// The sensor model defaults to the setting recommended for a 2-D laser
/// (no return ignored, free floor 0.47, occupied floor 0.36, paper
/// clamp, pattern oversampled twice, 0.1 m, 30 m); --paper
/// starts from the paper's model instead (no return frees the cone, no
/// floors). Each flag below overrides one value of that starting point.
#[derive(Debug, Parser)]
#[command(version, after_help = AFTER_HELP)]
pub struct Args {
    /// The log file.
    pub log: PathBuf,
    /// Start from the paper's model instead of the recommended laser
    /// setting.
    #[arg(long, help_heading = "Sensor model")]
    pub paper: bool,
    /// Cell size, metres [default: 0.1].
    #[arg(long, help_heading = "Sensor model")]
    pub cell_size: Option<f32>,
    /// Longest range mapped, metres [default: 30].
    #[arg(long, help_heading = "Sensor model")]
    pub max_range: Option<f32>,
    /// What a "no return" reading does: ignore, free (the whole cone, to
    /// --max-range) or free-up-to=M (metres) [default: ignore; --paper:
    /// free].
    #[arg(long, value_parser = parse_no_return, help_heading = "Sensor model")]
    pub no_return: Option<NoEcho>,
    /// A free reading puts a cell at no less than this, in [0, 0.5)
    /// [default: 0.47; --paper: 0].
    #[arg(long, help_heading = "Sensor model")]
    pub free_floor: Option<f32>,
    /// An occupied reading puts a cell at no more than 1 - this, in
    /// [0, 0.5) [default: 0.36; --paper: 0].
    #[arg(long, help_heading = "Sensor model")]
    pub occupied_floor: Option<f32>,
    /// Raise every pattern entry's Occup0 to at least this (0 < F < 0.5)
    /// [default: none].
    #[arg(long, help_heading = "Sensor model")]
    pub certainty_floor: Option<f32>,
    /// The map's bounds: paper ([1e-6, 1 - 1e-6]) or LO,HI [default:
    /// paper].
    #[arg(long, value_parser = parse_clamp, help_heading = "Sensor model")]
    pub clamp: Option<Clamp>,
    /// The pattern's oversampling factor K, 1 to 8 (1: the paper's SOP)
    /// [default: 2; --paper: 1].
    #[arg(long, help_heading = "Sensor model")]
    pub oversample: Option<u32>,
    /// Map only the first N scans (of those kept).
    #[arg(long, help_heading = "Input")]
    pub limit: Option<usize>,
    /// Every reading at or above M metres is "no return", instead of the
    /// rule decided from the data (see below).
    #[arg(long, value_name = "M", help_heading = "Input (CARMEN)")]
    pub max_reading: Option<f32>,
    /// Beam layout of FLASER lines.
    #[arg(long, value_enum, default_value_t = AnglesArg::Symmetric, help_heading = "Input (CARMEN)")]
    pub flaser_angles: AnglesArg,
    /// Call a line with a NaN, infinite or negative reading bad, instead of
    /// skipping that beam only.
    #[arg(long, help_heading = "Input (CARMEN)")]
    pub reject_bad_beams: bool,
    /// The LaserScan or Range topic to map [default: the first LaserScan
    /// topic, else every Range topic].
    #[arg(long, help_heading = "Input (ROS 2 bag)")]
    pub scan_topic: Option<String>,
    /// Where poses come from (auto: TF if the bag has /tf, else odometry).
    #[arg(long, value_enum, default_value_t = PosesArg::Auto, help_heading = "Input (ROS 2 bag)")]
    pub poses: PosesArg,
    /// The frame the map is in [default: the top of each scan's frame
    /// chain].
    #[arg(long, help_heading = "Input (ROS 2 bag)")]
    pub fixed_frame: Option<String>,
    /// Longest gap between two pose samples interpolated across, seconds.
    #[arg(long, default_value_t = 1.0, help_heading = "Input (ROS 2 bag)")]
    pub max_pose_gap: f64,
    /// Stop at the first bad line (an error, no map); exit with status 3
    /// after writing the map if the input broke off or poses jumped.
    #[arg(long, help_heading = "Damaged logs")]
    pub strict: bool,
    /// Fastest the robot moves, m/s: a pose farther from the last kept one
    /// than this times the time between them (1 to 10 s) is a jump, its
    /// scan skipped; inf turns the check off.
    #[arg(long, value_name = "M/S", default_value = "5", value_parser = parse_speed, help_heading = "Damaged logs")]
    pub max_speed: f64,
    /// Map exactly this rectangle (metres) instead of the one the log
    /// covers; what lies outside is not mapped.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_bounds, help_heading = "Damaged logs")]
    pub bounds: Option<[f64; 4]>,
    /// Refuse a map with more than this many cells on a side (at most 16384),
    /// saying how large it would be.
    #[arg(long, value_name = "CELLS", default_value_t = cpm_tools::bounds::MAX_SIDE, help_heading = "Damaged logs")]
    pub max_side: usize,
    /// How many skipped lines the summary lists.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 10,
        help_heading = "Damaged logs"
    )]
    pub list: usize,
    /// List every skipped line with its reason.
    #[arg(long, short, help_heading = "Damaged logs")]
    pub verbose: bool,
    /// Write every skipped line with its reason to FILE.
    #[arg(long, value_name = "FILE", help_heading = "Damaged logs")]
    pub skipped_lines: Option<PathBuf>,
    /// Also map with the ray-casting baseline and, with --reference, score
    /// both.
    #[arg(long, help_heading = "Scoring")]
    pub baseline: bool,
    /// A published picture of the map (PNG) to score the maps against:
    /// rotation, scale and offset are searched; occupied-cell F1 and
    /// free-space agreement are printed.
    #[arg(long, help_heading = "Scoring")]
    pub reference: Option<PathBuf>,
    /// Map with a robot-centred rolling window of N x N cells (16, 32, 64,
    /// 128, 256, 512, 640 or 1024), recentred on every scan's pose, whose
    /// leaving cells are paged out to the output map and paged back in when
    /// they re-enter: what a small robot's map does. The output is the fixed
    /// map's bit for bit when the pattern fits the window (N >= 2 x range /
    /// cell + 2); otherwise it lacks what scans reached beyond the window.
    #[arg(long, value_name = "N", help_heading = "Rolling map")]
    pub window: Option<usize>,
    /// With --window: also replay with the fixed map and print how the two
    /// differ, cell by cell (cells whose bits differ, cells more than 1e-5
    /// apart, the largest difference).
    #[arg(long, requires = "window", help_heading = "Rolling map")]
    pub check_window: bool,
    /// Output directory.
    #[arg(long, default_value = "out", help_heading = "Output")]
    pub out: PathBuf,
    /// Also write the map's growth as an MCAP file: nav_msgs/OccupancyGrid
    /// on /map, map_msgs/OccupancyGridUpdate on /map_updates,
    /// foxglove.Grid on /map_grid.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub mcap_out: Option<PathBuf>,
    /// Whole maps per second of log time in --mcap-out (0: after every
    /// scan).
    #[arg(long, default_value_t = 1.0, help_heading = "Output")]
    pub map_rate: f64,
    /// Updates per second of log time in --mcap-out between whole maps (0:
    /// after every scan).
    #[arg(long, default_value_t = 10.0, help_heading = "Output")]
    pub update_rate: f64,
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

    /// The CARMEN reader's options.
    fn carmen(&self) -> carmen::Options {
        carmen::Options {
            max_reading: self.max_reading,
            flaser_angles: match self.flaser_angles {
                AnglesArg::Symmetric => FlaserAngles::Symmetric,
                AnglesArg::Edge => FlaserAngles::Edge,
            },
            bad_beams: if self.reject_bad_beams {
                BadBeams::RejectLine
            } else {
                BadBeams::Skip
            },
            ..carmen::Options::default()
        }
    }

    /// The bag reader's options.
    fn rosbag(&self) -> rosbag::Options {
        rosbag::Options {
            scan_topic: self.scan_topic.clone(),
            poses: match self.poses {
                PosesArg::Auto => PoseSource::Auto,
                PosesArg::Tf => PoseSource::Tf,
                PosesArg::Odom => PoseSource::Odometry,
            },
            fixed_frame: self.fixed_frame.clone(),
            max_pose_gap: self.max_pose_gap,
        }
    }

    /// The replay's options.
    pub fn options(&self) -> Options {
        let defaults = Options::default();
        Options {
            settings: self.settings(),
            limit: self.limit,
            policy: if self.strict {
                Policy::Stop
            } else {
                Policy::Skip
            },
            carmen: self.carmen(),
            rosbag: self.rosbag(),
            baseline: self.baseline,
            jumps: defaults.jumps.with_max_speed(self.max_speed),
            bounds: self.bounds,
            max_side: self.max_side,
            window: self.window,
            ..defaults
        }
    }
}

//! Replay a log into a `cpm` map: the library behind `cpm-replay`.
//!
//! Two streaming passes over the log file, nothing held but one scan:
//!
//! 1. the poses and beam end points (clipped to the mapped range) give the
//!    map's rectangle ([`crate::Bounds`]) and the beam spacing;
//! 2. every laser scan is one [`cpm::GridViewMut::update_scan`] of a cone
//!    pattern whose opening angle is the log's beam spacing (1° or 0.5° for
//!    the shared laser logs); a sonar frame is one
//!    [`cpm::GridViewMut::update`] per transducer (each has its own mount).
//!
//! # What a reading means
//!
//! The log's readings become [`Measurement`]s and the core decides what
//! they do ([`cpm::Reading`]):
//!
//! - a reading at or above the log's maximum ("no return", 50 m in ACES,
//!   81.91 m in CSAIL) is [`Measurement::NoReturn`], mapped under the
//!   [`Settings::no_return`] policy ([`NoEcho`]: free to the range, free up
//!   to a shorter range, or ignored);
//! - a reading in `[max_range, no return)` saw nothing within the mapped
//!   range: its whole cone is free, whatever the policy;
//! - a NaN, infinite or negative reading (a bad beam,
//!   [`crate::carmen::BadBeams`]) is [`Measurement::Skip`]: it costs that
//!   beam, not the scan, and is counted in [`Report::bad_beams`].
//!
//! # Walls kept
//!
//! [`Report::walls`] is the share of the cells that were ever occupied
//! (`p` above `map_server`'s 0.65 after some scan) that are still occupied
//! at the end: how much of what the laser once saw survives the later free
//! readings. Only an echo raises a cell, and only in its occupied band, so
//! after each scan only the cells within `r · sin(α/2) + 1.5` cells of each
//! echo's end point are checked (a 1° beam: 5 × 5 cells at 10 m, 0.1 m
//! cells) and marked in a bitmap of one bit per cell. The tracking is timed
//! apart ([`Report::track_seconds`]).
//!
//! The log's kind is told by its content: a file that starts with the MCAP
//! magic (or a folder of `.mcap` files) is a ROS 2 bag ([`crate::rosbag`]),
//! a sonar log's first line is `CPMSONAR` ([`crate::sonarlog`]), anything
//! else is read as CARMEN. Every pose's heading is reduced to `[−π, π]`
//! before mapping ([`crate::rosbag::frames::reduce_heading`]), so the map
//! does not depend on which multiple of 2π a log wrote (a bag's quaternions
//! cannot carry it).
//!
//! # Measured on the shared logs
//!
//! Whole logs, release build, 30 m, F1 against the published pictures at one
//! placement per log, walls kept as above (the repository's
//! `docs/REALDATA.md` has the grid search, the timings and the pictures):
//!
//! | log, cell | paper model F1 / walls | recommended F1 / walls | baseline F1 / walls |
//! |---|---|---|---|
//! | ACES, 10 cm | 0.749 / 0.422 | 0.849 / 0.875 | 0.833 / 0.827 |
//! | ACES, 5 cm | 0.766 / 0.340 | 0.841 / 0.831 | 0.822 / 0.756 |
//! | CSAIL, 10 cm | 0.631 / 0.367 | 0.981 / 0.889 | 0.978 / 0.816 |
//! | CSAIL, 5 cm | 0.767 / 0.282 | 0.982 / 0.878 | 0.977 / 0.772 |
//!
//! The recommended setting ([`Settings::recommended_laser`]) beats the
//! ray-casting baseline's F1 on both logs at both cell sizes (by
//! 0.003–0.019), mostly by precision: one echo alone does not make a cell
//! occupied, so most lone returns are not drawn. It keeps more of its walls on
//! all four. `update_scan` costs 0.2–0.9 ms per scan; a whole log replays
//! in 0.1–0.25 s at 10 cm.

use std::fmt;
use std::io::BufRead;
use std::path::Path;
use std::time::{Duration, Instant};

use cpm::{
    Cell, Clamp, FieldOfView, GridViewMut, Measurement, NoEcho, PatternSlice, PatternSpec, Pose,
    pattern_capacity,
};

use crate::baseline::RayMap;
use crate::lines::open_maybe_gz;
use crate::mapio::{Class, Occupancy};
use crate::{Bounds, BoundsError, HeapGrid, Policy, ReadError, carmen, rosbag, sonarlog};

/// How a log is mapped: the sensor model and the map's bounds.
///
/// [`Settings::recommended_laser`] is the default (measured best on the two
/// shared laser logs); [`Settings::paper`] is the paper's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Cell size, metres.
    pub cell_size: f32,
    /// Longest range mapped, metres (the pattern's range).
    pub max_range: f32,
    /// What a "no return" reading does.
    pub no_return: NoEcho,
    /// [`Pattern::limit_trust`](cpm::Pattern::limit_trust)'s free floor (0: the paper's full trust).
    pub free_floor: f32,
    /// [`Pattern::limit_trust`](cpm::Pattern::limit_trust)'s occupied floor (0: full trust).
    pub occupied_floor: f32,
    /// [`Pattern::limit_certainty`](cpm::Pattern::limit_certainty) floor, if any.
    pub certainty_floor: Option<f32>,
    /// The map's bounds.
    pub clamp: Clamp,
    /// The pattern's oversampling factor `K` ([`PatternSpec::oversample`]:
    /// 1 is the paper's SOP, a larger `K` places the cone more exactly at
    /// `K²` times the table's memory).
    pub oversample: u32,
}

impl Settings {
    /// The paper's model: a "no return" frees the whole cone, no floors,
    /// the paper's clamp `[1e-6, 1 − 1e-6]`; 0.1 m cells, 30 m.
    pub const fn paper() -> Self {
        Settings {
            cell_size: 0.1,
            max_range: 30.0,
            no_return: NoEcho::FreeToRange,
            free_floor: 0.0,
            occupied_floor: 0.0,
            certainty_floor: None,
            clamp: Clamp::PAPER,
            oversample: 1,
        }
    }

    /// The setting recommended for a 2-D laser, chosen on the two shared
    /// CARMEN logs (`docs/REALDATA.md`): a "no return" is ignored (glass,
    /// black or distant surfaces); an occupied reading puts a cell at no
    /// more than 0.64 and a free one at no less than 0.48 (occupied floor
    /// 0.36, free floor 0.48); the paper's clamp; a pattern oversampled
    /// twice (`K = 2`); 0.1 m cells, 30 m.
    ///
    /// What the floors mean at `map_server`'s occupied threshold of 0.65:
    /// **one echo alone does not make a wall** (0.64), two do (0.76), and
    /// about seven free readings undo one echo (log-odds −0.080 per free
    /// reading against +0.575 per echo). A lone return (furniture glimpsed
    /// through a door, a far stray echo) is no longer drawn, let alone a
    /// cone wide, while a wall is seen many times. Most of the gain over
    /// the ray-casting baseline comes from this rule, which a ray-caster
    /// could adopt too (`docs/REALDATA.md`, caveats). `K = 2` places the
    /// narrow cone of a laser beam more exactly on the cells (with `K = 1`
    /// CSAIL at 5 cm loses recall).
    ///
    /// # Examples
    /// ```
    /// use cpm::NoEcho;
    /// use cpm_tools::replay::Settings;
    /// let s = Settings::recommended_laser();
    /// assert_eq!(s.no_return, NoEcho::Ignore);
    /// assert_eq!((s.free_floor, s.occupied_floor), (0.48, 0.36));
    /// assert_eq!(s.oversample, 2);
    /// assert_eq!(Settings::default(), s);
    /// assert_eq!(Settings::paper().no_return, NoEcho::FreeToRange);
    /// ```
    pub const fn recommended_laser() -> Self {
        Settings {
            cell_size: 0.1,
            max_range: 30.0,
            no_return: NoEcho::Ignore,
            free_floor: 0.48,
            occupied_floor: 0.36,
            certainty_floor: None,
            clamp: Clamp::PAPER,
            oversample: 2,
        }
    }

    /// A short description: `no-return=ignore free=0.4 occupied=0 clamp=paper`
    /// (and ` k=2` for an oversampled pattern).
    pub fn label(&self) -> String {
        let nr = match self.no_return {
            NoEcho::FreeToRange => "free".to_string(),
            NoEcho::FreeUpTo(d) => format!("free-up-to={d}"),
            NoEcho::Ignore => "ignore".to_string(),
        };
        let clamp = if self.clamp == Clamp::PAPER {
            "paper".to_string()
        } else {
            format!("{},{}", self.clamp.lower(), self.clamp.upper())
        };
        let mut s = format!(
            "no-return={nr} free={} occupied={} clamp={clamp}",
            self.free_floor, self.occupied_floor
        );
        if let Some(c) = self.certainty_floor {
            s += &format!(" certainty={c}");
        }
        if self.oversample != 1 {
            s += &format!(" k={}", self.oversample);
        }
        s
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings::recommended_laser()
    }
}

/// Replay settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The sensor model and the map.
    pub settings: Settings,
    /// Readings below this are ignored, metres.
    pub min_range: f32,
    /// Map only the first this many scans.
    pub limit: Option<usize>,
    /// What to do with bad lines.
    pub policy: Policy,
    /// Margin around the covered rectangle, metres.
    pub margin: f32,
    /// CARMEN reader settings.
    pub carmen: carmen::Options,
    /// ROS 2 bag reader settings.
    pub rosbag: rosbag::Options,
    /// Also build the [`crate::baseline`] ray-casting map.
    pub baseline: bool,
    /// The baseline's log-odds increments `(free, occupied)`: the
    /// textbook [`crate::baseline::L_FREE`] and [`crate::baseline::L_OCC`]
    /// by default; other values only to measure how much they matter
    /// ([`RayMap::with_log_odds`]).
    pub baseline_log_odds: (f32, f32),
}

impl Default for Options {
    fn default() -> Self {
        Options {
            settings: Settings::default(),
            min_range: 0.05,
            limit: None,
            policy: Policy::Skip,
            margin: 1.0,
            carmen: carmen::Options::default(),
            rosbag: rosbag::Options::default(),
            baseline: false,
            baseline_log_odds: (crate::baseline::L_FREE, crate::baseline::L_OCC),
        }
    }
}

/// The kind of log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogKind {
    /// A CARMEN laser log.
    Carmen,
    /// A [`crate::sonarlog`] log.
    Sonar,
    /// A ROS 2 bag ([`crate::rosbag`]).
    Bag,
}

/// Entries of the largest pattern [`run`] accepts (a larger one is
/// refused with [`cpm::Error::CapacityTooSmall`]): 2²² entries, 16 MiB.
/// Patterns are sized from their spec, so this only bounds memory.
pub const MAX_PATTERN_ENTRIES: usize = 1 << 22;

/// Entries of the pattern of a 1° beam of 82 m at 5 cm, or a 30° sonar of
/// 10 m at 5 cm, whichever is larger (about 100 KiB): what the previous
/// fixed-capacity replay supported, kept for reference.
pub const PATTERN_CAPACITY: usize = {
    const fn cap(range: f32, deg: f32) -> usize {
        match FieldOfView::new(range, deg * (core::f32::consts::PI / 180.0), 0.0) {
            Ok(f) => pattern_capacity(&f, 0.05, 1),
            Err(_) => 0,
        }
    }
    let (a, b) = (cap(82.0, 1.0), cap(10.0, 30.0));
    if a > b { a } else { b }
};

/// Cells that were ever occupied, and how many still are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WallsKept {
    /// Cells occupied after some scan.
    pub ever: usize,
    /// Of those, cells occupied at the end.
    pub kept: usize,
    /// Cells occupied at the end (all of them should be in `ever`).
    pub occupied: usize,
}

impl WallsKept {
    /// `kept / ever` (1 for a map that never had a wall).
    pub fn share(&self) -> f64 {
        if self.ever == 0 {
            1.0
        } else {
            self.kept as f64 / self.ever as f64
        }
    }
}

/// A bitmap of the cells that were ever occupied: one bit per cell.
#[derive(Debug, Clone)]
struct EverOccupied {
    width: usize,
    height: usize,
    bits: Vec<u64>,
}

impl EverOccupied {
    fn new(width: usize, height: usize) -> Self {
        EverOccupied {
            width,
            height,
            bits: vec![0; (width * height).div_ceil(64)],
        }
    }

    fn index(&self, ix: usize, iy: usize) -> Option<(usize, u64)> {
        (ix < self.width && iy < self.height).then(|| {
            let k = iy * self.width + ix;
            (k / 64, 1u64 << (k % 64))
        })
    }

    fn get(&self, ix: usize, iy: usize) -> bool {
        self.index(ix, iy)
            .and_then(|(w, b)| self.bits.get(w).map(|x| x & b != 0))
            .unwrap_or(false)
    }

    fn set(&mut self, ix: usize, iy: usize) {
        if let Some((w, b)) = self.index(ix, iy)
            && let Some(x) = self.bits.get_mut(w)
        {
            *x |= b;
        }
    }

    /// Mark every occupied cell within `half` cells of `(ix, iy)`.
    fn mark_around(
        &mut self,
        (ix, iy): (usize, usize),
        half: usize,
        p: impl Fn(usize, usize) -> Option<f32>,
    ) {
        for y in iy.saturating_sub(half)..=iy.saturating_add(half).min(self.height - 1) {
            for x in ix.saturating_sub(half)..=ix.saturating_add(half).min(self.width - 1) {
                if !self.get(x, y)
                    && p(x, y).is_some_and(|p| Class::of_probability(p) == Class::Occupied)
                {
                    self.set(x, y);
                }
            }
        }
    }

    /// Count against the final map.
    fn tally<M: Occupancy + ?Sized>(&self, map: &M) -> WallsKept {
        let mut w = WallsKept {
            ever: self.bits.iter().map(|b| b.count_ones() as usize).sum(),
            ..WallsKept::default()
        };
        for iy in 0..self.height {
            for ix in 0..self.width {
                if map
                    .probability(ix, iy)
                    .is_some_and(|p| Class::of_probability(p) == Class::Occupied)
                {
                    w.occupied += 1;
                    w.kept += usize::from(self.get(ix, iy));
                }
            }
        }
        w
    }
}

/// What a replay did.
#[derive(Debug, Clone)]
pub struct Report<C: Cell = f32> {
    /// The log's kind.
    pub kind: LogKind,
    /// The settings used.
    pub settings: Settings,
    /// The map.
    pub map: HeapGrid<C>,
    /// The baseline map, if asked for.
    pub baseline: Option<RayMap>,
    /// Scans (or sonar frames) mapped.
    pub scans: usize,
    /// Beams in those scans.
    pub beams: usize,
    /// Beams with an echo within the mapped range.
    pub echoes: usize,
    /// Beams whose whole cone was mapped free (a "no return" under
    /// [`NoEcho::FreeToRange`], or a reading beyond the mapped range).
    pub free_beams: usize,
    /// "No return" beams mapped free up to a shorter range.
    pub free_up_to_beams: usize,
    /// "No return" beams left out ([`NoEcho::Ignore`]).
    pub ignored_no_return: usize,
    /// Bad beams (NaN, infinite or negative in the log), each
    /// [`Measurement::Skip`]: that beam changed nothing.
    pub bad_beams: usize,
    /// Beams below the minimum range, ignored.
    pub below_min_range: usize,
    /// Map cells changed, summed over the beams.
    pub cells_updated: usize,
    /// Scans (or sonar beams) `cpm` refused (the map is unchanged by each).
    pub update_errors: usize,
    /// Bad lines skipped (first pass).
    pub skipped_lines: usize,
    /// Opening angle of the pattern, radians.
    pub beam_angle: f32,
    /// Range of the pattern, metres.
    pub pattern_range: f32,
    /// Walls kept by the `cpm` map.
    pub walls: WallsKept,
    /// Walls kept by the baseline map, if built.
    pub baseline_walls: Option<WallsKept>,
    /// Seconds in `cpm`'s updates only (`update_scan` calls).
    pub update_seconds: f64,
    /// Seconds spent on the baseline's updates.
    pub baseline_seconds: f64,
    /// Seconds spent tracking the walls of both maps.
    pub track_seconds: f64,
    /// Seconds of the whole replay: both passes over the log (decompression
    /// and parsing), the pattern, the map, the updates, the tracking and
    /// the baseline.
    pub total_seconds: f64,
}

impl Report {
    /// The replay's time without the baseline and the wall tracking: what
    /// mapping the log with `cpm` alone costs.
    pub fn cpm_seconds(&self) -> f64 {
        (self.total_seconds - self.baseline_seconds - self.track_seconds).max(0.0)
    }
}

/// Why a replay failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum ReplayError {
    /// Reading the log failed (or a bad line under [`Policy::Stop`]).
    Read(ReadError),
    /// The map could not be sized.
    Bounds(BoundsError),
    /// The log holds no scan.
    NoScans,
    /// The options are out of range (a non-positive cell size or range, a
    /// bad floor), or the pattern does not fit [`PATTERN_CAPACITY`].
    Setup(cpm::Error),
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplayError::Read(e) => e.fmt(f),
            ReplayError::Bounds(e) => write!(f, "cannot size the map: {e}"),
            ReplayError::NoScans => f.write_str("the log holds no scan"),
            ReplayError::Setup(e) => write!(f, "bad settings: {e}"),
        }
    }
}

impl std::error::Error for ReplayError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReplayError::Read(e) => Some(e),
            ReplayError::Bounds(e) => Some(e),
            ReplayError::Setup(e) => Some(e),
            ReplayError::NoScans => None,
        }
    }
}

impl From<ReadError> for ReplayError {
    fn from(e: ReadError) -> Self {
        ReplayError::Read(e)
    }
}

/// One scan: its readings and where each beam points.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Each beam's sensor pose in the world, heading along the beam.
    pub beams: Vec<Pose>,
    /// Each beam's reading.
    pub readings: Vec<Measurement>,
    /// A laser fan: the laser's pose, the first beam's angle from its
    /// heading and the angle between beams (radians); `None` for a sonar
    /// rig, whose transducers have mounts of their own.
    pub fan: Option<(Pose, f32, f32)>,
    /// The cone each beam stands for, radians.
    pub aperture: f32,
    /// The log's maximum reading for this scan, metres.
    pub max_reading: f32,
    /// The scan's time stamp, seconds (as the log gives it).
    pub stamp: f64,
}

/// Tell a log's kind from its first non-blank, non-comment line.
///
/// # Errors
/// [`ReadError::Io`].
pub fn detect(path: &Path) -> Result<LogKind, ReadError> {
    if rosbag::is_bag(path) {
        return Ok(LogKind::Bag);
    }
    let mut r = open_maybe_gz(path)?;
    let mut line = Vec::new();
    loop {
        line.clear();
        if r.read_until(b'\n', &mut line)? == 0 {
            return Ok(LogKind::Carmen);
        }
        let text = String::from_utf8_lossy(&line);
        let t = text.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        return Ok(if t.starts_with(sonarlog::MAGIC) {
            LogKind::Sonar
        } else {
            LogKind::Carmen
        });
    }
}

/// A stream of sweeps from a log file, and the count of bad lines skipped.
pub struct Sweeps {
    inner: SweepsInner,
}

enum SweepsInner {
    Carmen(carmen::Reader<Box<dyn BufRead + Send>>),
    Sonar(sonarlog::Reader<Box<dyn BufRead + Send>>),
    Bag(Box<rosbag::Reader>),
}

impl fmt::Debug for Sweeps {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Sweeps")
    }
}

impl Sweeps {
    /// Open a log of `kind`.
    ///
    /// # Errors
    /// [`ReadError`] if it cannot be opened or (sonar) its header is bad.
    pub fn open(path: &Path, kind: LogKind, options: &Options) -> Result<Self, ReadError> {
        Ok(Sweeps {
            inner: match kind {
                LogKind::Carmen => SweepsInner::Carmen(
                    carmen::Reader::open(path, options.carmen)?.policy(options.policy),
                ),
                LogKind::Sonar => {
                    SweepsInner::Sonar(sonarlog::Reader::open(path)?.policy(options.policy))
                }
                LogKind::Bag => SweepsInner::Bag(Box::new(
                    rosbag::Reader::open(path, options.rosbag.clone(), options.policy)
                        .map_err(ReadError::Bag)?,
                )),
            },
        })
    }

    /// Bad lines skipped so far.
    pub fn skipped(&self) -> usize {
        match &self.inner {
            SweepsInner::Carmen(r) => r.skipped(),
            SweepsInner::Sonar(r) => r.skipped(),
            SweepsInner::Bag(r) => r.skipped(),
        }
    }
}

impl Iterator for Sweeps {
    type Item = Result<Sweep, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        Some(match &mut self.inner {
            SweepsInner::Carmen(r) => r.next()?.map(|mut s| {
                s.pose.theta = reduced(s.pose.theta);
                Sweep {
                    beams: (0..s.ranges.len())
                        .map(|i| Pose::new(s.pose.x, s.pose.y, s.pose.theta + s.beam_angle(i)))
                        .collect(),
                    readings: (0..s.ranges.len()).map(|i| s.measurement(i)).collect(),
                    fan: Some((s.pose, s.start_angle, s.angle_increment)),
                    aperture: s.angle_increment.abs(),
                    max_reading: s.max_reading,
                    stamp: s.timestamp,
                }
            }),
            SweepsInner::Sonar(r) => {
                let rig = r.rig().clone();
                r.next()?.map(|f| Sweep {
                    beams: rig.mounts.iter().map(|m| f.pose.compose(*m)).collect(),
                    readings: f
                        .ranges
                        .iter()
                        .map(|&r| {
                            if r >= rig.max_range {
                                Measurement::NoReturn
                            } else {
                                Measurement::Range(r)
                            }
                        })
                        .collect(),
                    fan: None,
                    aperture: rig.angle,
                    max_reading: rig.max_range,
                    stamp: f.timestamp,
                })
            }
            SweepsInner::Bag(r) => r.next()?.map_err(ReadError::Bag),
        })
    }
}

/// A heading in `[−π, π]` (unchanged if already there).
fn reduced(theta: f32) -> f32 {
    rosbag::frames::reduce_heading(f64::from(theta)) as f32
}

/// How far a beam's update reaches (for the map's bounds), metres.
fn reach(m: Measurement, range: f32, no_return: NoEcho) -> f32 {
    match m {
        Measurement::Range(r) if r.is_finite() && r >= 0.0 => r.min(range),
        Measurement::NoReturn => match no_return {
            NoEcho::FreeToRange => range,
            NoEcho::FreeUpTo(d) => d.min(range),
            NoEcho::Ignore => 0.0,
        },
        _ => 0.0,
    }
}

/// The field of view of the replay's pattern.
fn field_of_view(
    settings: &Settings,
    aperture: f32,
    min_range: f32,
    max_reading: f32,
) -> Result<FieldOfView, cpm::Error> {
    let range = settings.max_range.min(max_reading);
    FieldOfView::new(range, aperture, min_range)?
        .with_no_echo(settings.no_return)?
        .with_no_return_at(max_reading.max(range))
}

/// Replay the log at `path`; `progress(done, total)` is called after each
/// scan of the mapping pass.
///
/// # Errors
/// [`ReplayError`]: the log cannot be read, holds no scan, needs a map
/// larger than [`crate::bounds::MAX_SIDE`] cells a side, or the options
/// are invalid.
pub fn run(
    path: &Path,
    options: &Options,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Report, ReplayError> {
    run_with_cells::<f32>(path, options, progress)
}

/// [`run`] into a map of cell type `C` ([`cpm::P16`] or [`cpm::P8`] for the
/// compact cells of small robots).
///
/// # Errors
/// As [`run`].
pub fn run_with_cells<C: Cell>(
    path: &Path,
    options: &Options,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Report<C>, ReplayError> {
    run_observed(path, options, progress, &mut |_, _| {})
}

/// [`run_with_cells`], calling `observe(sweep, map)` after each scan of the
/// mapping pass with the scan and the map as it now is (to record the
/// map's growth, [`crate::mcap_out`]).
///
/// # Errors
/// As [`run`].
pub fn run_observed<C: Cell>(
    path: &Path,
    options: &Options,
    progress: &mut dyn FnMut(usize, usize),
    observe: &mut dyn FnMut(&Sweep, &cpm::GridView<'_, C>),
) -> Result<Report<C>, ReplayError> {
    let started = Instant::now();
    let settings = options.settings;
    let kind = detect(path)?;
    let limit = options.limit.unwrap_or(usize::MAX);

    // Pass 1: bounds, beam spacing, scan count.
    let mut bounds = Bounds::new();
    let mut first: Option<(f32, f32)> = None;
    let mut total = 0;
    for sweep in Sweeps::open(path, kind, options)?.take(limit) {
        let sweep = sweep?;
        let range = settings.max_range.min(sweep.max_reading);
        first.get_or_insert((sweep.aperture, sweep.max_reading));
        for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
            bounds.add_beam(*b, 0.0, reach(m, range, settings.no_return));
        }
        total += 1;
    }
    let (aperture, max_reading) = first.ok_or(ReplayError::NoScans)?;
    let (geometry, w, h) = bounds
        .grid(settings.cell_size, options.margin)
        .map_err(ReplayError::Bounds)?;

    let fov = field_of_view(&settings, aperture, options.min_range, max_reading)
        .map_err(ReplayError::Setup)?;
    let range = fov.max_range();
    // The pattern in a buffer of exactly the size its spec needs: no
    // capacity to guess for the log's range and beam width.
    let spec = PatternSpec::new(fov, settings.cell_size, settings.oversample);
    let mut values = vec![0.0f32; spec.capacity().min(MAX_PATTERN_ENTRIES)];
    PatternSlice::build(&spec, &mut values).map_err(ReplayError::Setup)?;
    if let Some(floor) = settings.certainty_floor {
        if !(floor > 0.0 && floor < 0.5) {
            return Err(ReplayError::Setup(cpm::Error::InvalidProbability));
        }
        // Pattern::limit_certainty, on the buffer.
        for v in &mut values {
            *v = v.max(floor);
        }
    }
    let mut pattern = PatternSlice::restore(&spec, &values).map_err(ReplayError::Setup)?;
    pattern
        .limit_trust(settings.free_floor, settings.occupied_floor)
        .map_err(ReplayError::Setup)?;
    let mut map: HeapGrid<C> =
        HeapGrid::with_clamp(w, h, geometry, settings.clamp).map_err(ReplayError::Setup)?;
    let mut baseline = if options.baseline {
        let (free, occupied) = options.baseline_log_odds;
        RayMap::with_log_odds(w, h, geometry, free, occupied)
    } else {
        None
    };
    let mut ever = EverOccupied::new(w, h);
    let mut base_ever = EverOccupied::new(w, h);
    // Half the cone's width at distance 1 m, in cells, for the tracking
    // window.
    let spread = (0.5 * aperture).sin() / settings.cell_size;

    // Pass 2: map.
    let mut r = Report {
        kind,
        settings,
        map: HeapGrid::with_cells(1, 1, geometry).map_err(ReplayError::Setup)?,
        baseline: None,
        scans: 0,
        beams: 0,
        echoes: 0,
        free_beams: 0,
        free_up_to_beams: 0,
        ignored_no_return: 0,
        bad_beams: 0,
        below_min_range: 0,
        cells_updated: 0,
        update_errors: 0,
        skipped_lines: 0,
        beam_angle: aperture,
        pattern_range: range,
        walls: WallsKept::default(),
        baseline_walls: None,
        update_seconds: 0.0,
        baseline_seconds: 0.0,
        track_seconds: 0.0,
        total_seconds: 0.0,
    };
    let (mut t_update, mut t_base, mut t_track) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let mut sweeps = Sweeps::open(path, kind, options)?;
    {
        let mut view = map.view_mut().map_err(ReplayError::Setup)?;
        for sweep in sweeps.by_ref().take(limit) {
            let sweep = sweep?;
            let bad = sweep
                .readings
                .iter()
                .filter(|m| **m == Measurement::Skip)
                .count();
            r.bad_beams += bad;
            r.beams += sweep.readings.len();

            let t = Instant::now();
            let done = update(&mut view, &pattern, &sweep);
            t_update += t.elapsed();
            match done {
                Some(u) => {
                    r.cells_updated += u.updated;
                    r.free_beams += u.no_echo;
                    r.free_up_to_beams += u.free_up_to;
                    r.below_min_range += u.ignored;
                    r.ignored_no_return += u.skipped.saturating_sub(bad);
                    r.update_errors += u.errors;
                }
                None => r.update_errors += 1,
            }

            let t = Instant::now();
            let now = view.view();
            for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                let Measurement::Range(s) = m else { continue };
                if s < fov.min_range() || s >= range {
                    continue;
                }
                r.echoes += 1;
                let (sin, cos) = b.theta.sin_cos();
                let Some(cell) = now.cell_of(b.x + s * cos, b.y + s * sin) else {
                    continue;
                };
                let half = (s * spread + 1.5).ceil() as usize;
                ever.mark_around(cell, half, |x, y| now.probability(x, y));
            }
            t_track += t.elapsed();

            if let Some(base) = baseline.as_mut() {
                let t = Instant::now();
                for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                    // The textbook convention: an echo within range marks its
                    // cell, a reading beyond the range frees the ray to it, a
                    // "no return" or a bad beam changes nothing.
                    if let Measurement::Range(s) = m {
                        base.update(*b, s.min(range), s < range);
                    }
                }
                t_base += t.elapsed();
                let t = Instant::now();
                for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                    let Measurement::Range(s) = m else { continue };
                    if s >= range {
                        continue;
                    }
                    let (sin, cos) = b.theta.sin_cos();
                    if let Some(cell) = base.cell_of(b.x + s * cos, b.y + s * sin) {
                        base_ever.mark_around(cell, 0, |x, y| base.probability(x, y));
                    }
                }
                t_track += t.elapsed();
            }
            r.scans += 1;
            observe(&sweep, &view.view());
            progress(r.scans, total);
        }
    }
    let t = Instant::now();
    r.walls = ever.tally(&map.view().map_err(ReplayError::Setup)?);
    r.baseline_walls = baseline.as_ref().map(|b| base_ever.tally(b));
    t_track += t.elapsed();
    r.map = map;
    r.baseline = baseline;
    r.skipped_lines = sweeps.skipped();
    r.update_seconds = t_update.as_secs_f64();
    r.baseline_seconds = t_base.as_secs_f64();
    r.track_seconds = t_track.as_secs_f64();
    r.total_seconds = started.elapsed().as_secs_f64();
    Ok(r)
}

/// What one sweep's updates did: the scan's [`cpm::ScanUpdate`] plus the
/// sonar beams refused.
#[derive(Default)]
struct SweepUpdate {
    updated: usize,
    no_echo: usize,
    free_up_to: usize,
    ignored: usize,
    skipped: usize,
    errors: usize,
}

/// Apply a sweep: one `update_scan` for a laser fan, one update per beam
/// for a sonar rig. `None` if `cpm` refused the scan (the map unchanged).
fn update<C: Cell>(
    view: &mut GridViewMut<'_, C>,
    pattern: &PatternSlice<'_>,
    sweep: &Sweep,
) -> Option<SweepUpdate> {
    if let Some((pose, start, increment)) = sweep.fan {
        let u = view
            .update_scan(pattern, pose, start, increment, &sweep.readings)
            .ok()?;
        return Some(SweepUpdate {
            updated: u.updated,
            no_echo: u.no_echo,
            free_up_to: u.free_up_to,
            ignored: u.ignored,
            skipped: u.skipped,
            errors: 0,
        });
    }
    let mut total = SweepUpdate::default();
    for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
        match view.update(pattern, *b, m) {
            Ok(u) => {
                total.updated += u.updated;
                match u.outcome {
                    cpm::Outcome::NoEcho => total.no_echo += 1,
                    cpm::Outcome::FreeUpTo => total.free_up_to += 1,
                    cpm::Outcome::BelowMinRange => total.ignored += 1,
                    cpm::Outcome::Skipped => total.skipped += 1,
                    _ => {}
                }
            }
            Err(_) => total.errors += 1,
        }
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ever_occupied_bitmap() {
        let mut e = EverOccupied::new(70, 3);
        e.mark_around((1, 1), 1, |x, y| {
            Some(if x == 0 && y == 2 { 0.9 } else { 0.5 })
        });
        e.mark_around((69, 2), 2, |x, _| Some(if x == 68 { 0.7 } else { 0.1 }));
        assert!(e.get(0, 2) && !e.get(1, 1));
        assert!((0..3).all(|y| e.get(68, y)) && !e.get(69, 2));
        assert_eq!(e.bits.iter().map(|b| b.count_ones()).sum::<u32>(), 4);
        assert!(!e.get(70, 0) && !e.get(0, 3));
    }

    #[test]
    fn reach_follows_the_policy() {
        assert_eq!(reach(Measurement::Range(40.0), 30.0, NoEcho::Ignore), 30.0);
        assert_eq!(reach(Measurement::NoReturn, 30.0, NoEcho::Ignore), 0.0);
        assert_eq!(
            reach(Measurement::NoReturn, 30.0, NoEcho::FreeUpTo(5.0)),
            5.0
        );
        assert_eq!(
            reach(Measurement::NoReturn, 30.0, NoEcho::FreeToRange),
            30.0
        );
        assert_eq!(reach(Measurement::Skip, 30.0, NoEcho::FreeToRange), 0.0);
    }
}

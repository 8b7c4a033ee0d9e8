//! Replay a log into a `cpm` map: the library behind `cpm-replay`.
//!
//! Three streaming passes over the log file, nothing held but one scan, the
//! counts of the readings by value and the lines to skip:
//!
//! 1. **survey**: every reading is counted by value ([`crate::noreturn`]
//!    then decides which readings mean "no return"), every pose is screened
//!    for jumps ([`crate::jumps`]), every bad line is listed, and a break
//!    in the input (a truncated `.gz`) is noted;
//! 2. **bounds**: the poses and beam end points of the scans kept (clipped
//!    to the mapped range) give the map's rectangle ([`crate::Bounds`]),
//!    unless [`Options::bounds`] sets it;
//! 3. **map**: every laser scan kept is one
//!    [`cpm::GridViewMut::update_scan`] of a cone pattern whose opening
//!    angle is the log's beam spacing (1° or 0.5° for the shared laser
//!    logs); a sonar frame is one [`cpm::GridViewMut::update`] per
//!    transducer (each has its own mount).
//!
//! # Damaged logs
//!
//! Nothing that was read is lost, and everything left out is said:
//!
//! - a bad line is skipped (under [`Policy::Skip`]) and listed in
//!   [`Report::skipped`] with its line number and reason;
//! - a scan whose pose jumps farther than the sensor could travel
//!   ([`Options::jumps`]) is skipped with its pose and listed: it neither
//!   updates the map nor sizes it;
//! - an input that breaks off (a truncated or corrupt `.gz`, a half-written
//!   last line) ends the replay there: the map holds every scan before the
//!   break, exactly the map of the log cut cleanly at that byte, and
//!   [`Report::input_break`] says where (line and byte offset), under both
//!   policies;
//! - a map larger than [`Options::max_side`] cells a side is refused,
//!   saying how large it would be; [`Options::bounds`] maps a fixed
//!   rectangle instead.
//!
//! # What a reading means
//!
//! The log's readings become [`Measurement`]s and the core decides what
//! they do ([`cpm::Reading`]):
//!
//! - a reading the log's no-return rule calls "no return" (decided from the
//!   data, [`crate::noreturn`]: 50 m in ACES, 81.91 m in CSAIL;
//!   [`Report::no_return`] says what and why) is [`Measurement::NoReturn`],
//!   mapped under the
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
//! A bag goes through the same passes: its poses are screened for jumps
//! like a log's (a sweep's "line" is then the scan's number among the scan
//! topic's messages), and REP 117 says which readings are "no return"
//! (`+inf`), so the census does not decide it; a message that does not
//! decode and a scan without a pose are counted in
//! [`Report::skipped_lines`], not listed.
//!
//! # Measured on the shared logs
//!
//! Whole logs, release build, 30 m, F1 against the published pictures at one
//! placement per log, walls kept as above (the repository's
//! `docs/REALDATA.md` has the grid search, the timings and the pictures):
//!
//! | log, cell | paper model F1 / walls | recommended F1 / walls | baseline F1 / walls |
//! |---|---|---|---|
//! | ACES, 10 cm | 0.749 / 0.422 | 0.841 / 0.847 | 0.833 / 0.827 |
//! | ACES, 5 cm | 0.766 / 0.340 | 0.833 / 0.785 | 0.822 / 0.756 |
//! | CSAIL, 10 cm | 0.631 / 0.367 | 0.981 / 0.860 | 0.978 / 0.816 |
//! | CSAIL, 5 cm | 0.767 / 0.282 | 0.981 / 0.842 | 0.977 / 0.772 |
//!
//! The recommended setting ([`Settings::recommended_laser`], chosen by
//! cross-validation on walls and free space) beats the ray-casting
//! baseline's F1 on both logs at both cell sizes (by 0.003–0.011), mostly
//! by precision: one echo alone does not make a cell occupied, so most lone
//! returns are not drawn. It keeps more of its walls on all four, but calls
//! less of the free space free (up to 5.8 points less on CSAIL).
//! `update_scan` costs 0.2–0.9 ms per scan; a whole log replays
//! in 0.1–0.25 s at 10 cm.

use std::collections::HashSet;
use std::path::Path;
use std::time::{Duration, Instant};

use cpm::{
    Cell, FieldOfView, GridViewMut, Measurement, NoEcho, PatternSlice, PatternSpec,
    pattern_capacity,
};

use crate::baseline::RayMap;
use crate::jumps::{JumpRule, PoseScreen};
use crate::mapio::Occupancy;
use crate::noreturn::{self, Census, NoReturnRule};
use crate::{Bounds, HeapGrid, InputBreak, Policy, ReadError, carmen, rosbag};

mod report;
mod settings;
mod sweeps;
mod walls;
mod window;

pub use report::{ReplayError, Report, SkipReason, Skipped};
pub use settings::{Settings, search_grid};
pub use sweeps::{LogKind, Sweep, Sweeps, detect};
use walls::EverOccupied;
pub use walls::WallsKept;
pub use window::{Difference, Paging, WINDOW_SIZES, compare};

/// Most lines [`Report::skipped`] lists (about 40 MB); the rest are only
/// counted ([`Report::skipped_total`]).
pub const MAX_LISTED: usize = 1_000_000;

/// Replay settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The sensor model and the map.
    pub settings: Settings,
    /// Readings below this are ignored, metres.
    pub min_range: f32,
    /// Map only the first this many scans (of those kept; the survey, and
    /// so the no-return decision and the list of bad lines, covers the
    /// whole log).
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
    /// When a pose is a jump, skipped with its scan
    /// ([`JumpRule::DEFAULT`]: 5 m/s).
    pub jumps: JumpRule,
    /// The map's rectangle `[min_x, min_y, max_x, max_y]`, metres, instead
    /// of the one the log covers (`margin` is not added); what falls outside
    /// is not mapped.
    pub bounds: Option<[f64; 4]>,
    /// Largest map side accepted, cells ([`crate::bounds::MAX_SIDE`] at
    /// most).
    pub max_side: usize,
    /// Map with a robot-centred rolling window of this many cells a side
    /// (one of [`WINDOW_SIZES`]), recentred on every scan's pose and paged
    /// out to (and in from) the output map, instead of writing the output
    /// map directly (the module `window` of this folder says how, and why
    /// the result is the fixed map's bit for bit when the pattern fits the
    /// window).
    pub window: Option<usize>,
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
            jumps: JumpRule::DEFAULT,
            bounds: None,
            max_side: crate::bounds::MAX_SIDE,
            window: None,
        }
    }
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

/// The table of the pattern a replay under `settings` maps with, for a
/// log whose first scan has beams `aperture` radians wide and readings up
/// to `max_reading` metres: the cone to the smaller of
/// [`Settings::max_range`] and `max_reading`, from `min_range`, with the
/// settings' no-return rule and a no-return reading at `max_reading`;
/// built ([`PatternSlice::build`], Eq. 1) in a buffer of exactly the size
/// its spec needs, with [`Settings::certainty_floor`] applied. Restore it
/// with [`PatternSlice::restore`] and apply the settings' floors with
/// [`PatternSlice::limit_trust`], as [`run`] does. Costs the table:
/// `spec.capacity()` f32 (at most [`MAX_PATTERN_ENTRIES`]).
///
/// # Errors
/// [`ReplayError::Setup`] for a bad range, cell size or certainty floor,
/// or a pattern over [`MAX_PATTERN_ENTRIES`].
pub fn pattern_table(
    settings: &Settings,
    aperture: f32,
    max_reading: f32,
    min_range: f32,
) -> Result<(PatternSpec, Vec<f32>), ReplayError> {
    let range = settings.max_range.min(max_reading);
    let fov = FieldOfView::new(range, aperture, min_range)
        .and_then(|f| f.with_no_echo(settings.no_return))
        .and_then(|f| f.with_no_return_at(max_reading.max(range)))
        .map_err(ReplayError::Setup)?;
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
    Ok((spec, values))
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
/// map's growth, [`crate::mcap_out`]). With [`Options::window`] the map
/// passed is the rolling window (the output map is written only as cells
/// leave it).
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

    // Pass 1: the survey.
    let survey = survey(path, kind, options)?;
    let no_return = (kind == LogKind::Carmen)
        .then(|| noreturn::decide(&survey.census, survey.declared, options.carmen.max_reading));
    let mut options = options.clone();
    options.carmen.no_return = no_return.as_ref().map(|d| d.rule);
    if let Some(n) = survey.beams {
        options.carmen.beams = carmen::BeamCount::Exactly(n);
    }
    let options = &options;
    let skip: HashSet<usize> = survey.jumps.iter().map(|j| j.line).collect();
    let kept = |s: &Result<Sweep, ReadError>| s.as_ref().map_or(true, |s| !skip.contains(&s.line));

    // Pass 2: bounds, beam spacing, scan count.
    let mut bounds = Bounds::new();
    let mut first: Option<(f32, f32)> = None;
    let mut total = 0;
    for sweep in Sweeps::open(path, kind, options, false)?
        .filter(kept)
        .take(limit)
    {
        let sweep = match sweep {
            Ok(s) => s,
            Err(ReadError::Broken(_)) => break,
            Err(e) => return Err(e.into()),
        };
        let range = settings.max_range.min(sweep.max_reading);
        first.get_or_insert((sweep.aperture, sweep.max_reading));
        if options.bounds.is_none() {
            for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                bounds.add_beam(*b, 0.0, reach(m, range, settings.no_return));
            }
        }
        total += 1;
    }
    let Some((aperture, max_reading)) = first else {
        // A log that breaks off before its first scan says where.
        return Err(match survey.input_break {
            Some(b) => ReplayError::Read(ReadError::Broken(b)),
            None => ReplayError::NoScans,
        });
    };
    let margin = match options.bounds {
        Some([x0, y0, x1, y1]) => {
            bounds.add_point(x0, y0);
            bounds.add_point(x1, y1);
            0.0
        }
        None => options.margin,
    };
    let (geometry, w, h) = bounds
        .grid_within(settings.cell_size, margin, options.max_side)
        .map_err(ReplayError::Bounds)?;

    let (spec, values) = pattern_table(&settings, aperture, max_reading, options.min_range)?;
    let range = spec.fov.max_range();
    let mut pattern = PatternSlice::restore(&spec, &values).map_err(ReplayError::Setup)?;
    pattern
        .limit_trust(settings.free_floor, settings.occupied_floor)
        .map_err(ReplayError::Setup)?;
    let mut map: HeapGrid<C> =
        HeapGrid::with_clamp(w, h, geometry, settings.clamp).map_err(ReplayError::Setup)?;
    // The rolling window on the output map's lattice: its global cell
    // (gx, gy) is the output's cell (gx, gy).
    let mut roll = match options.window {
        None => None,
        Some(n) => {
            Some(window::window::<C>(n, geometry, settings.clamp).ok_or(ReplayError::Window(n))?)
        }
    };
    let mut paging = options.window.map(|n| Paging {
        window: n,
        ..Paging::default()
    });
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

    // Pass 3: map.
    let mut refused = Vec::new();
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
        skipped_lines: survey.bad_lines,
        pose_jumps: Vec::new(),
        skipped: Vec::new(),
        skipped_total: 0,
        input_break: None,
        no_return,
        beam_angle: aperture,
        pattern_range: range,
        walls: WallsKept::default(),
        baseline_walls: None,
        update_seconds: 0.0,
        baseline_seconds: 0.0,
        track_seconds: 0.0,
        total_seconds: 0.0,
        paging: None,
    };
    let (mut t_update, mut t_base, mut t_track) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    {
        for sweep in Sweeps::open(path, kind, options, false)?
            .filter(kept)
            .take(limit)
        {
            let sweep = match sweep {
                Ok(s) => s,
                Err(ReadError::Broken(_)) => break,
                Err(e) => return Err(e.into()),
            };
            let bad = sweep
                .readings
                .iter()
                .filter(|m| **m == Measurement::Skip)
                .count();
            r.bad_beams += bad;
            r.beams += sweep.readings.len();

            let t = Instant::now();
            let done = match (roll.as_mut(), paging.as_mut()) {
                (Some(roll), Some(paging)) => roll
                    .recenter(sweep.pose.x, sweep.pose.y, &mut map, paging)
                    .and_then(|()| update(&mut roll.view_mut(), &pattern, &sweep)),
                _ => map
                    .view_mut()
                    .and_then(|mut view| update(&mut view, &pattern, &sweep)),
            };
            t_update += t.elapsed();
            match done {
                Ok(u) => {
                    r.cells_updated += u.updated;
                    r.free_beams += u.no_echo;
                    r.free_up_to_beams += u.free_up_to;
                    r.below_min_range += u.ignored;
                    r.ignored_no_return += u.skipped.saturating_sub(bad);
                    r.update_errors += u.errors;
                }
                Err(e) => {
                    r.update_errors += 1;
                    refused.push(Skipped {
                        line: sweep.line,
                        reason: SkipReason::Refused(e),
                    });
                }
            }

            let t = Instant::now();
            let now = map.view().map_err(ReplayError::Setup)?;
            // A cell's value: the window's where it is, the output map's
            // elsewhere (the same lattice).
            let value = |x: usize, y: usize| match roll.as_ref() {
                Some(roll) => i32::try_from(x)
                    .ok()
                    .zip(i32::try_from(y).ok())
                    .and_then(|(gx, gy)| roll.probability_global(gx, gy))
                    .or_else(|| now.probability(x, y)),
                None => now.probability(x, y),
            };
            for (b, &m) in sweep.beams.iter().zip(&sweep.readings) {
                let Measurement::Range(s) = m else { continue };
                if s < spec.fov.min_range() || s >= range {
                    continue;
                }
                r.echoes += 1;
                let (sin, cos) = b.theta.sin_cos();
                let Some(cell) = now.cell_of(b.x + s * cos, b.y + s * sin) else {
                    continue;
                };
                let half = (s * spread + 1.5).ceil() as usize;
                ever.mark_around(cell, half, value);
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
            match roll.as_ref() {
                Some(roll) => observe(&sweep, &roll.view()),
                None => observe(&sweep, &map.view().map_err(ReplayError::Setup)?),
            }
            progress(r.scans, total);
        }
    }
    if let Some(roll) = roll.as_ref() {
        roll.flush(&mut map);
    }
    r.paging = paging;
    let t = Instant::now();
    r.walls = ever.tally(&map.view().map_err(ReplayError::Setup)?);
    r.baseline_walls = baseline.as_ref().map(|b| base_ever.tally(b));
    t_track += t.elapsed();
    r.map = map;
    r.baseline = baseline;
    let mut skipped = survey.skipped;
    let mut total_skipped = survey.skipped_unlisted;
    skipped.extend(survey.jumps.iter().map(|j| Skipped {
        line: j.line,
        reason: SkipReason::PoseJump(*j),
    }));
    skipped.extend(refused);
    skipped.sort_by_key(|s| s.line);
    if skipped.len() > MAX_LISTED {
        total_skipped += skipped.len() - MAX_LISTED;
        skipped.truncate(MAX_LISTED);
    }
    r.skipped_total = skipped.len() + total_skipped;
    r.skipped = skipped;
    r.pose_jumps = survey.jumps;
    r.input_break = survey.input_break;
    r.update_seconds = t_update.as_secs_f64();
    r.baseline_seconds = t_base.as_secs_f64();
    r.track_seconds = t_track.as_secs_f64();
    r.total_seconds = started.elapsed().as_secs_f64();
    Ok(r)
}

/// What the first pass found.
struct Survey {
    census: Census,
    declared: Option<noreturn::Declared>,
    jumps: Vec<crate::jumps::Jump>,
    beams: Option<usize>,
    skipped: Vec<Skipped>,
    skipped_unlisted: usize,
    bad_lines: usize,
    input_break: Option<InputBreak>,
}

/// Pass 1: count the readings, screen the poses, list the bad lines, note
/// a break.
fn survey(path: &Path, kind: LogKind, options: &Options) -> Result<Survey, ReplayError> {
    let mut options = options.clone();
    // Every reading as read: the census decides what no return is.
    options.carmen.no_return = Some(NoReturnRule::at_or_above(f32::INFINITY));
    // Every beam count, counted: the most common one is the laser's.
    let first_only = options.carmen.beams == carmen::BeamCount::First;
    if first_only {
        options.carmen.beams = carmen::BeamCount::Any;
    }
    let mut counts: std::collections::HashMap<usize, Vec<usize>> = Default::default();
    let mut sweeps = Sweeps::open(path, kind, &options, true)?;
    let mut census = Census::new();
    let mut screen = PoseScreen::new(options.jumps);
    let mut skipped = Vec::new();
    let mut unlisted = 0;
    let mut input_break = None;
    loop {
        let item = sweeps.next();
        for e in sweeps.drain_skipped() {
            if skipped.len() < MAX_LISTED {
                skipped.push(Skipped {
                    line: e.line,
                    reason: SkipReason::Bad(e.kind),
                });
            } else {
                unlisted += 1;
            }
        }
        let sweep = match item {
            None => break,
            Some(Ok(s)) => s,
            Some(Err(ReadError::Broken(b))) => {
                input_break = Some(b);
                break;
            }
            Some(Err(e)) => return Err(e.into()),
        };
        if first_only && kind == LogKind::Carmen {
            counts
                .entry(sweep.readings.len())
                .or_default()
                .push(sweep.line);
        }
        for m in &sweep.readings {
            if let Measurement::Range(r) = *m {
                census.add(r);
            }
        }
        screen.push(
            sweep.line,
            f64::from(sweep.pose.x),
            f64::from(sweep.pose.y),
            sweep.timestamp,
        );
    }
    // The laser's beam count: the most common (the smaller on a tie); the
    // scans of other counts are bad lines.
    let beams = counts
        .iter()
        .max_by_key(|(n, lines)| (lines.len(), std::cmp::Reverse(**n)))
        .map(|(n, _)| *n);
    let mut bad_lines = sweeps.skipped();
    if kind == LogKind::Bag {
        // A bag's skipped messages are counted, not listed.
        unlisted += bad_lines;
    }
    let mut jumps = screen.finish();
    if let Some(expected) = beams {
        let mut wrong: Vec<(usize, usize)> = counts
            .iter()
            .filter(|(n, _)| **n != expected)
            .flat_map(|(n, lines)| lines.iter().map(|&l| (l, *n)))
            .collect();
        wrong.sort_unstable();
        bad_lines += wrong.len();
        jumps.retain(|j| wrong.binary_search_by_key(&j.line, |w| w.0).is_err());
        for (line, got) in wrong {
            if skipped.len() < MAX_LISTED {
                skipped.push(Skipped {
                    line,
                    reason: SkipReason::Bad(crate::LineErrorKind::BeamCount { got, expected }),
                });
            } else {
                unlisted += 1;
            }
        }
    }
    Ok(Survey {
        census,
        declared: sweeps.declared(),
        jumps,
        beams,
        skipped,
        skipped_unlisted: unlisted,
        bad_lines,
        input_break,
    })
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
/// for a sonar rig. An error if `cpm` refused the scan (the map unchanged).
fn update<C: Cell>(
    view: &mut GridViewMut<'_, C>,
    pattern: &PatternSlice<'_>,
    sweep: &Sweep,
) -> Result<SweepUpdate, cpm::Error> {
    if let Some((pose, start, increment)) = sweep.fan {
        let u = view.update_scan(pattern, pose, start, increment, &sweep.readings)?;
        return Ok(SweepUpdate {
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
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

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

//! What a replay did ([`Report`]), what it skipped ([`Skipped`]) and why it
//! failed ([`ReplayError`]).

use std::fmt;

use cpm::Cell;

use super::{LogKind, Settings, WallsKept};
use crate::baseline::RayMap;
use crate::jumps::Jump;
use crate::noreturn::Decision;
use crate::{BoundsError, HeapGrid, InputBreak, LineErrorKind, ReadError};

/// Why a line of the log was not mapped.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SkipReason {
    /// The line could not be read ([`crate::LineError`]).
    Bad(LineErrorKind),
    /// Its pose jumps ([`crate::jumps`]).
    PoseJump(Jump),
    /// `cpm` refused the scan (the map is unchanged by it).
    Refused(cpm::Error),
}

/// A line of the log that was not mapped, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    /// 1-based line number.
    pub line: usize,
    /// Why.
    pub reason: SkipReason,
}

impl fmt::Display for Skipped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        match &self.reason {
            SkipReason::Bad(k) => k.fmt(f),
            SkipReason::PoseJump(j) => j.fmt(f),
            SkipReason::Refused(e) => write!(f, "scan refused by cpm: {e}"),
        }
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
    /// [`cpm::NoEcho::FreeToRange`], or a reading beyond the mapped range).
    pub free_beams: usize,
    /// "No return" beams mapped free up to a shorter range.
    pub free_up_to_beams: usize,
    /// "No return" beams left out ([`cpm::NoEcho::Ignore`]).
    pub ignored_no_return: usize,
    /// Bad beams (NaN, infinite or negative in the log), each
    /// [`cpm::Measurement::Skip`]: that beam changed nothing.
    pub bad_beams: usize,
    /// Beams below the minimum range, ignored.
    pub below_min_range: usize,
    /// Map cells changed, summed over the beams.
    pub cells_updated: usize,
    /// Scans (or sonar beams) `cpm` refused (the map is unchanged by each).
    pub update_errors: usize,
    /// Bad lines skipped (first pass).
    pub skipped_lines: usize,
    /// Scans skipped because their pose jumps ([`crate::jumps`]), in line
    /// order.
    pub pose_jumps: Vec<Jump>,
    /// Every line not mapped (bad lines, pose jumps, refused scans) in line
    /// order, at most [`super::MAX_LISTED`] of them.
    pub skipped: Vec<Skipped>,
    /// Lines not mapped in all (`skipped.len()` unless the list is full).
    pub skipped_total: usize,
    /// Where the input broke off, if it did: the map holds everything
    /// before it.
    pub input_break: Option<InputBreak>,
    /// Which readings were taken as no return, and why (CARMEN logs; a
    /// sonar log's rig states its no-echo range).
    pub no_return: Option<Decision>,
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
    /// What the rolling window paged ([`super::Options::window`]), if one
    /// was used.
    pub paging: Option<super::Paging>,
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
    /// Reading the log failed (or a bad line under [`crate::Policy::Stop`]).
    Read(ReadError),
    /// The map could not be sized.
    Bounds(BoundsError),
    /// The log holds no scan.
    NoScans,
    /// The options are out of range (a non-positive cell size or range, a
    /// bad floor), or the pattern does not fit
    /// [`super::MAX_PATTERN_ENTRIES`].
    Setup(cpm::Error),
    /// [`super::Options::window`] is not one of [`super::WINDOW_SIZES`].
    Window(usize),
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReplayError::Read(e) => e.fmt(f),
            ReplayError::Bounds(e) => write!(f, "cannot size the map: {e}"),
            ReplayError::NoScans => f.write_str("the log holds no scan"),
            ReplayError::Setup(e) => write!(f, "bad settings: {e}"),
            ReplayError::Window(n) => write!(
                f,
                "a rolling window of {n} cells a side is not compiled in (sizes: {:?})",
                super::WINDOW_SIZES
            ),
        }
    }
}

impl std::error::Error for ReplayError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReplayError::Read(e) => Some(e),
            ReplayError::Bounds(e) => Some(e),
            ReplayError::Setup(e) => Some(e),
            ReplayError::NoScans | ReplayError::Window(_) => None,
        }
    }
}

impl From<ReadError> for ReplayError {
    fn from(e: ReadError) -> Self {
        ReplayError::Read(e)
    }
}

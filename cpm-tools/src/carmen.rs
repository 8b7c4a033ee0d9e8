//! A streaming reader of CARMEN laser logs.
//!
//! The log is read line by line from any [`BufRead`] (a file, a `.gz`
//! stream, a byte slice); nothing but the current line is held in memory.
//! [`Reader::open`] opens a file and decompresses it on the fly if it starts
//! with the gzip magic bytes.
//!
//! # Records read
//!
//! - `FLASER n r_1 … r_n x y theta odom_x odom_y odom_theta timestamp host
//!   logger_timestamp` — a front laser scan. The pose used is `x y theta`,
//!   the *corrected* laser pose in the world (metres, radians); the odometry
//!   is ignored.
//! - `ROBOTLASER1 laser_type start_angle field_of_view angular_resolution
//!   maximum_range accuracy remission_mode num_readings r_1 … r_n
//!   num_remissions m_1 … m_k laser_x laser_y laser_theta robot_x robot_y
//!   robot_theta tv rv forward_safety_dist side_safety_dist turn_axis
//!   timestamp host logger_timestamp` — a scan that carries its own beam
//!   layout and maximum range (CARMEN's `carmen_robot_laser_message`). The
//!   pose used is the laser's (`laser_x laser_y laser_theta`).
//! - `PARAM name value …` — the laser's settings where the log has them:
//!   `laser_front_laser_fov` (radians if at most 2π, else degrees),
//!   `laser_front_laser_resolution` (degrees between beams) and
//!   `robot_front_laser_max` (metres: a reading at or above it is "no
//!   return").
//!
//! Every other line (`ODOM`, `NEFF`, `TRUEPOS`, `#` comments, blank lines,
//! other lasers) is skipped silently.
//!
//! # Beam angles of `FLASER`
//!
//! An `FLASER` line gives no angles. Beam `i` is at `start + i · inc` from
//! the laser's heading (counter-clockwise positive). The increment `inc` is
//! `PARAM laser_front_laser_resolution` when the log gives it and `(n − 1) ·
//! inc` fits in the field of view `F` (`PARAM laser_front_laser_fov`,
//! default π, the SICK LMS's 180°); otherwise `F / (n − 1)` for an odd `n`
//! (361 beams: 0.5°) and `F / n` for an even `n` (180 beams: 1°). The first
//! beam is placed by [`FlaserAngles`]:
//!
//! - [`FlaserAngles::Symmetric`] (the default): the fan is symmetric about
//!   the heading, `start = −(n − 1) · inc / 2`: 180 beams at −89.5° …
//!   +89.5°, 361 beams at −90° … +90°;
//! - [`FlaserAngles::Edge`]: `start = −F/2`, the first beam at −90°: 180
//!   beams at −90° … +89°, 361 beams at −90° … +90° (the same as
//!   symmetric).
//!
//! **What the shared logs say** (measured with the replay's earlier
//! defaults: no return ignored, no floors). The two layouts differ only for an even
//! count, by half a degree. Replaying the whole ACES log (180 beams, 0.1 m
//! cells) and scoring the maps against the published picture with
//! [`crate::eval`], each map at its own fitted placement, gives an
//! occupied-cell F1 of 0.779 symmetric vs 0.761
//! edge for `cpm`, and 0.834 vs 0.818 for the ray-casting baseline: the
//! symmetric fan matches the picture better, for both mappers, so it is the
//! default. For CSAIL (361 beams) the two layouts are the same up to the
//! log's rounding of π in `laser_front_laser_fov` (F1 0.956 both).
//!
//! # No return
//!
//! Which readings mean "the laser saw nothing" is best decided from the
//! whole log ([`crate::noreturn`], which [`crate::replay`] does in a first
//! pass and hands to the reader as [`Options::no_return`]). A reader on its
//! own sees one line at a time, so without that rule a reading at or above
//! the *maximum reading* is no return, the maximum being, in order of
//! precedence: [`Options::max_reading`], the `ROBOTLASER1` line's
//! `maximum_range`, the log's `PARAM robot_front_laser_max`, or
//! [`DEFAULT_MAX_READING`] (50 m, CARMEN's default). [`Reader::declared`]
//! gives the log's own limit, for the decision.
//!
//! # Bad lines and bad beams
//!
//! A truncated line, a non-numeric field, a beam count that does not match
//! the line (or the laser's, [`Options::beams`]: by default the first scan's;
//! [`crate::replay`] passes the log's most common count, so that one bad
//! first line cannot reject every scan after it), or a NaN or infinite pose
//! give a
//! [`LineError`] with the line's number. Under [`Policy::Skip`] the reader
//! counts it ([`Reader::skipped`]; [`Reader::record_skipped`] keeps each one
//! for [`Reader::drain_skipped`]) and goes on; under [`Policy::Stop`] it
//! yields the error and ends.
//!
//! A last line without an end of line is read like any other (a record
//! cut off inside its last field, CARMEN's unused logger timestamp, still
//! reads right; cut anywhere else it has too few fields): if it does not
//! parse, its error is [`LineErrorKind::HalfWritten`], and it is skipped
//! under either policy (it is what a break leaves, not a bad record). An
//! input that breaks
//! off (a truncated `.gz`) yields the lines before the break, then
//! [`ReadError::Broken`] with the line and byte offset, then ends: the same
//! scans as the file cut cleanly at the break.
//!
//! A reading that is a number but not a range (NaN, infinite, negative) is a
//! *bad beam*: under [`BadBeams::Skip`] (the default) it is kept as written,
//! [`Scan::measurement`] calls it [`Measurement::Skip`] and the scan costs
//! that beam only; under [`BadBeams::RejectLine`] the whole line is bad
//! ([`LineErrorKind::BadRange`]).
//!
//! [`Measurement::Skip`]: cpm::Measurement::Skip
//!
//! # Examples
//! ```
//! use cpm_tools::carmen::{Options, Reader};
//! use cpm_tools::Policy;
//! let log = "PARAM robot_front_laser_max 50 nohost 0\n\
//!            ODOM 0 0 0 0 0 0 0.1 host 0.1\n\
//!            FLASER 3 1.0 2.0 50.0 0.5 0.0 0.0 0 0 0 12.5 host 12.5\n";
//! let mut reader = Reader::new(log.as_bytes(), Options::default()).policy(Policy::Skip);
//! let scan = reader.next().unwrap()?;
//! assert_eq!(scan.ranges, [1.0, 2.0, 50.0]);
//! assert_eq!(scan.max_reading, 50.0);
//! assert!(scan.is_no_return(2));
//! assert!(reader.next().is_none());
//! # Ok::<(), cpm_tools::ReadError>(())
//! ```

use std::f32::consts::PI;
use std::io::BufRead;
use std::path::Path;

use crate::lines::{Fields, Lines, open_maybe_gz};
use crate::noreturn::{Declared, NoReturnRule};
use crate::{LineError, LineErrorKind, Policy, ReadError};

/// The maximum reading assumed when neither the user, the line nor a
/// `PARAM` gives one: CARMEN's default `robot_front_laser_max`, metres.
pub const DEFAULT_MAX_READING: f32 = 50.0;

/// Most readings one scan may hold: more is reported as a wrong beam count.
pub const MAX_BEAMS: usize = 8192;

/// How the beams of an `FLASER` line are laid out (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FlaserAngles {
    /// Symmetric about the heading: the first beam at `−(n − 1) · inc / 2`
    /// (180 beams: −89.5° … +89.5°; 361 beams: −90° … +90°).
    #[default]
    Symmetric,
    /// The first beam at `−F/2` (180 beams: −90° … +89°; 361 beams: −90° …
    /// +90°).
    Edge,
}

/// What a NaN, infinite or negative reading does to its line (see the
/// module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BadBeams {
    /// Keep the line; the beam reads as [`cpm::Measurement::Skip`].
    #[default]
    Skip,
    /// The line is bad ([`LineErrorKind::BadRange`]).
    RejectLine,
}

/// Which beam count a scan must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BeamCount {
    /// The first scan's: a later scan with another count is a bad line.
    #[default]
    First,
    /// Exactly this many (the log's usual count, found by a first pass).
    Exactly(usize),
    /// Any count up to [`MAX_BEAMS`] (for a first pass that counts them).
    Any,
}

/// Reader settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    /// The maximum reading (metres): a reading at or above it means "no
    /// return". `None`: from the log (see the module docs).
    pub max_reading: Option<f32>,
    /// Beam layout of `FLASER` lines.
    pub flaser_angles: FlaserAngles,
    /// What a bad reading does.
    pub bad_beams: BadBeams,
    /// Which beam count a scan must have.
    pub beams: BeamCount,
    /// Which readings are no return, decided for the whole log
    /// ([`crate::noreturn::decide`]); overrides `max_reading` and the log's
    /// own limits. `None`: one line at a time (see the module docs).
    pub no_return: Option<NoReturnRule>,
}

/// One laser scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// The scan's 1-based line number in the log.
    pub line: usize,
    /// The line's timestamp, seconds.
    pub timestamp: f64,
    /// The laser's pose in the world (corrected pose), metres and radians.
    pub pose: cpm::Pose,
    /// Angle of the first beam from the laser's heading, radians
    /// (counter-clockwise positive).
    pub start_angle: f32,
    /// Angle between consecutive beams, radians.
    pub angle_increment: f32,
    /// The maximum reading: a range at or above it is "no return"
    /// (`+∞`: none).
    pub max_reading: f32,
    /// A range equal to this is "no return" too (a code below
    /// `max_reading`, [`NoReturnRule::code`]).
    pub no_return_code: Option<f32>,
    /// The ranges, metres, in beam order.
    pub ranges: Vec<f32>,
}

impl Scan {
    /// Angle of beam `i` from the laser's heading, radians.
    pub fn beam_angle(&self, i: usize) -> f32 {
        self.start_angle + i as f32 * self.angle_increment
    }

    /// Whether beam `i` saw nothing (its reading is at or above the maximum
    /// reading); `false` for a beam that does not exist or is bad.
    pub fn is_no_return(&self, i: usize) -> bool {
        self.ranges
            .get(i)
            .is_some_and(|&r| self.rule().is_no_return(r))
    }

    /// The scan's no-return rule.
    pub fn rule(&self) -> NoReturnRule {
        NoReturnRule {
            at_or_above: self.max_reading,
            code: self.no_return_code,
        }
    }

    /// Whether beam `i`'s reading is NaN, infinite or negative (kept under
    /// [`BadBeams::Skip`]); `true` for a beam that does not exist.
    pub fn is_bad(&self, i: usize) -> bool {
        self.ranges
            .get(i)
            .is_none_or(|&r| !r.is_finite() || r < 0.0)
    }

    /// Beams whose reading is bad.
    pub fn bad_beams(&self) -> usize {
        self.ranges
            .iter()
            .filter(|r| !r.is_finite() || **r < 0.0)
            .count()
    }

    /// What beam `i` says, for `cpm`: a bad reading (or a missing beam) is
    /// [`Measurement::Skip`](cpm::Measurement::Skip), one at or above the
    /// maximum reading [`Measurement::NoReturn`](cpm::Measurement::NoReturn),
    /// anything else a range.
    ///
    /// # Examples
    /// ```
    /// use cpm::Measurement;
    /// use cpm_tools::carmen::{Options, Reader};
    /// let log = "FLASER 3 1.5 nan 50 0 0 0 0 0 0 1 h 1\n";
    /// let scan = Reader::new(log.as_bytes(), Options::default()).next().unwrap()?;
    /// assert_eq!(scan.measurement(0), Measurement::Range(1.5));
    /// assert_eq!(scan.measurement(1), Measurement::Skip);
    /// assert_eq!(scan.measurement(2), Measurement::NoReturn);
    /// assert_eq!(scan.bad_beams(), 1);
    /// # Ok::<(), cpm_tools::ReadError>(())
    /// ```
    pub fn measurement(&self, i: usize) -> cpm::Measurement {
        match self.ranges.get(i) {
            Some(&r) if r.is_finite() && r >= 0.0 => {
                if self.rule().is_no_return(r) {
                    cpm::Measurement::NoReturn
                } else {
                    cpm::Measurement::Range(r)
                }
            }
            _ => cpm::Measurement::Skip,
        }
    }
}

/// Laser settings gathered from `PARAM` lines.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Params {
    fov: Option<f32>,
    resolution: Option<f32>,
    max_reading: Option<f32>,
}

/// A streaming CARMEN log reader: an iterator of scans.
#[derive(Debug)]
pub struct Reader<R> {
    lines: Lines<R>,
    options: Options,
    policy: Policy,
    params: Params,
    line_max: Option<f32>,
    beams: Option<usize>,
    skipped: usize,
    record: bool,
    recorded: Vec<LineError>,
    done: bool,
}

impl Reader<Box<dyn BufRead + Send>> {
    /// Open a log file, gzip-compressed or not (told by its first bytes).
    ///
    /// # Errors
    /// [`ReadError::Io`] if the file cannot be opened or read.
    pub fn open(path: impl AsRef<Path>, options: Options) -> Result<Self, ReadError> {
        Ok(Reader::new(open_maybe_gz(path.as_ref())?, options))
    }
}

impl<R: BufRead> Reader<R> {
    /// A reader of `input`, with [`Policy::Stop`].
    pub fn new(input: R, options: Options) -> Self {
        Reader {
            lines: Lines::new(input),
            options,
            policy: Policy::Stop,
            params: Params::default(),
            line_max: None,
            beams: None,
            skipped: 0,
            record: false,
            recorded: Vec::new(),
            done: false,
        }
    }

    /// The same reader, keeping each bad line it skips for
    /// [`Reader::drain_skipped`] (drain them as you go: they are held until
    /// then).
    pub fn record_skipped(mut self, on: bool) -> Self {
        self.record = on;
        self
    }

    /// The bad lines skipped since the last call (with
    /// [`Reader::record_skipped`]).
    pub fn drain_skipped(&mut self) -> std::vec::Drain<'_, LineError> {
        self.recorded.drain(..)
    }

    /// The maximum range the log states itself, read so far: the first
    /// `ROBOTLASER1` line's `maximum_range`, else `PARAM
    /// robot_front_laser_max`.
    pub fn declared(&self) -> Option<Declared> {
        match (self.line_max, self.params.max_reading) {
            (Some(value), _) => Some(Declared {
                value,
                source: "ROBOTLASER1 maximum_range",
            }),
            (None, Some(value)) => Some(Declared {
                value,
                source: "PARAM robot_front_laser_max",
            }),
            (None, None) => None,
        }
    }

    /// The same reader with another policy for bad lines.
    pub fn policy(mut self, policy: Policy) -> Self {
        self.policy = policy;
        self
    }

    /// Bad lines skipped so far (under [`Policy::Skip`]).
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// Lines read so far.
    pub fn lines_read(&self) -> usize {
        self.lines.number()
    }

    fn parse(&mut self, line: &str) -> Result<Option<Scan>, LineErrorKind> {
        let fields = Fields::new(line);
        match fields.first() {
            Some("FLASER") => self.flaser(&fields).map(Some),
            Some("ROBOTLASER1") => self.robotlaser(&fields).map(Some),
            Some("PARAM") => {
                self.param(&fields);
                Ok(None)
            }
            _ => Ok(None),
        }
    }

    fn param(&mut self, fields: &Fields<'_>) {
        let (Some(name), Some(value)) = (fields.get(1), fields.get(2)) else {
            return;
        };
        // A PARAM whose value is not a positive number (`on`, a device) is
        // not a laser setting: ignore it rather than call the line bad.
        let Some(v) = value
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
        else {
            return;
        };
        match name {
            "laser_front_laser_fov" => {
                self.params.fov = Some(if v <= 2.0 * PI + 1e-3 {
                    v
                } else {
                    v.to_radians()
                });
            }
            "laser_front_laser_resolution" => self.params.resolution = Some(v.to_radians()),
            "robot_front_laser_max" => self.params.max_reading = Some(v),
            _ => {}
        }
    }

    fn rule(&self, from_line: Option<f32>) -> NoReturnRule {
        self.options.no_return.unwrap_or_else(|| {
            NoReturnRule::at_or_above(
                self.options
                    .max_reading
                    .or(from_line)
                    .or(self.params.max_reading)
                    .unwrap_or(DEFAULT_MAX_READING),
            )
        })
    }

    fn check_beams(&mut self, n: usize) -> Result<(), LineErrorKind> {
        if n == 0 || n > MAX_BEAMS {
            return Err(LineErrorKind::BeamCount {
                got: n,
                expected: self.beams.unwrap_or(MAX_BEAMS),
            });
        }
        let expected = match self.options.beams {
            BeamCount::First => self.beams,
            BeamCount::Exactly(e) => Some(e),
            BeamCount::Any => None,
        };
        match expected {
            Some(expected) if expected != n => Err(LineErrorKind::BeamCount { got: n, expected }),
            _ => Ok(()),
        }
    }

    fn ranges(&self, f: &Fields<'_>, at: usize, n: usize) -> Result<Vec<f32>, LineErrorKind> {
        match self.options.bad_beams {
            BadBeams::Skip => f.raw_ranges(at, n),
            BadBeams::RejectLine => f.ranges(at, n),
        }
    }

    fn flaser(&mut self, f: &Fields<'_>) -> Result<Scan, LineErrorKind> {
        let n = f.count(1)?;
        self.check_beams(n)?;
        // keyword, n, n ranges, 6 pose numbers, timestamp, host, logger time.
        let needed = n + 11;
        if f.len() < needed {
            return Err(LineErrorKind::Truncated {
                needed,
                got: f.len(),
            });
        }
        if f.len() > needed {
            return Err(LineErrorKind::BeamCount {
                got: f.len() - 11,
                expected: n,
            });
        }
        let ranges = self.ranges(f, 2, n)?;
        let pose = f.pose(2 + n)?;
        let timestamp = f.number(2 + n + 6)?;
        let (start_angle, angle_increment) = self.flaser_layout(n);
        self.beams = Some(n);
        let rule = self.rule(None);
        Ok(Scan {
            line: self.lines.number(),
            timestamp,
            pose,
            start_angle,
            angle_increment,
            max_reading: rule.at_or_above,
            no_return_code: rule.code,
            ranges,
        })
    }

    fn flaser_layout(&self, n: usize) -> (f32, f32) {
        let fov = self.params.fov.unwrap_or(PI);
        let n_f = n as f32;
        let fits = |inc: f32| (n_f - 1.0) * inc <= fov * (1.0 + 1e-4);
        let inc = match self.params.resolution {
            Some(r) if fits(r) => r,
            _ if n > 1 && n % 2 == 1 => fov / (n_f - 1.0),
            _ => fov / n_f,
        };
        match self.options.flaser_angles {
            FlaserAngles::Symmetric => (-0.5 * (n_f - 1.0) * inc, inc),
            FlaserAngles::Edge => (-0.5 * fov, inc),
        }
    }

    fn robotlaser(&mut self, f: &Fields<'_>) -> Result<Scan, LineErrorKind> {
        let start_angle = f.number(2)? as f32;
        let angle_increment = f.number(4)? as f32;
        let max_range = f.number(5)? as f32;
        for (i, v) in [(3, start_angle), (4, angle_increment), (6, max_range)] {
            if !v.is_finite() {
                return Err(LineErrorKind::NotANumber { field: i });
            }
        }
        let n = f.count(8)?;
        self.check_beams(n)?;
        let ranges = self.ranges(f, 9, n)?;
        let k_at = 9 + n;
        let k = f.count(k_at)?;
        // remissions, laser pose 3, robot pose 3, 5 velocities/safety,
        // timestamp, host, logger timestamp.
        let needed = k_at + 1 + k + 6 + 5 + 3;
        if f.len() < needed {
            return Err(LineErrorKind::Truncated {
                needed,
                got: f.len(),
            });
        }
        if f.len() > needed {
            return Err(LineErrorKind::BeamCount {
                got: f.len() - (needed - n),
                expected: n,
            });
        }
        let pose_at = k_at + 1 + k;
        let pose = f.pose(pose_at)?;
        let timestamp = f.number(pose_at + 11)?;
        self.beams = Some(n);
        let line_max = (max_range > 0.0).then_some(max_range);
        if self.line_max.is_none() {
            self.line_max = line_max;
        }
        let rule = self.rule(line_max);
        Ok(Scan {
            line: self.lines.number(),
            timestamp,
            pose,
            start_angle,
            angle_increment,
            max_reading: rule.at_or_above,
            no_return_code: rule.code,
            ranges,
        })
    }
}

/// A bad last line without an end of line is a half-written one.
pub(crate) fn half_written(unterminated: bool, text: &str, kind: LineErrorKind) -> LineErrorKind {
    if unterminated {
        LineErrorKind::HalfWritten {
            fields: text.split_ascii_whitespace().count(),
        }
    } else {
        kind
    }
}

impl<R: BufRead> Iterator for Reader<R> {
    type Item = Result<Scan, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let (number, text) = match self.lines.next_line() {
                Ok(Some((number, text))) => (number, text.to_owned()),
                Ok(None) => {
                    self.done = true;
                    return None;
                }
                Err(e) => {
                    self.done = true;
                    return Some(Err(e));
                }
            };
            let last = self.lines.unterminated();
            match self.parse(&text) {
                Ok(Some(scan)) => return Some(Ok(scan)),
                Ok(None) => {}
                // A half-written last line is the debris of a break, not a
                // bad record: skipped and listed under either policy.
                Err(kind) => match if last { Policy::Skip } else { self.policy } {
                    Policy::Skip => {
                        self.skipped += 1;
                        if self.record {
                            let kind = half_written(self.lines.unterminated(), &text, kind);
                            self.recorded.push(LineError { line: number, kind });
                        }
                    }
                    Policy::Stop => {
                        let kind = half_written(self.lines.unterminated(), &text, kind);
                        self.done = true;
                        return Some(Err(ReadError::Line(LineError { line: number, kind })));
                    }
                },
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POSE: &str = "0.5 0.25 0.1 0 0 0 12.5 host 12.5";

    fn flaser(ranges: &str) -> String {
        let n = ranges.split_whitespace().count();
        format!("FLASER {n} {ranges} {POSE}\n")
    }

    fn read_one(log: &str) -> Result<Scan, ReadError> {
        Reader::new(log.as_bytes(), Options::default())
            .next()
            .unwrap_or_else(|| panic!("no scan in {log:?}"))
    }

    fn kind_of(log: &str) -> (usize, LineErrorKind) {
        match read_one(log) {
            Err(ReadError::Line(e)) => (e.line, e.kind),
            other => panic!("expected a line error for {log:?}, got {other:?}"),
        }
    }

    #[test]
    fn flaser_fields_and_angles() {
        let log = format!(
            "# comment\nODOM 0 0 0 0 0 0 0 h 0\nNEFF 30\n{}",
            flaser("1 2 3 4")
        );
        let s = read_one(&log).unwrap();
        assert_eq!(s.ranges, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.pose, cpm::Pose::new(0.5, 0.25, 0.1));
        assert_eq!(s.timestamp, 12.5);
        assert!((s.angle_increment - PI / 4.0).abs() < 1e-6);
        assert!((s.start_angle + 1.5 * PI / 4.0).abs() < 1e-6);
        assert_eq!(s.max_reading, DEFAULT_MAX_READING);
    }

    #[test]
    fn flaser_180_and_361_beams() {
        let r180 = vec!["1"; 180].join(" ");
        let s = read_one(&flaser(&r180)).unwrap();
        assert!((s.angle_increment.to_degrees() - 1.0).abs() < 1e-5);
        assert!((s.beam_angle(0).to_degrees() + 89.5).abs() < 1e-4);
        assert!((s.beam_angle(179).to_degrees() - 89.5).abs() < 1e-3);
        let r361 = vec!["1"; 361].join(" ");
        let s = read_one(&flaser(&r361)).unwrap();
        assert!((s.angle_increment.to_degrees() - 0.5).abs() < 1e-5);
        assert!((s.beam_angle(360).to_degrees() - 90.0).abs() < 1e-3);
        let opts = Options {
            flaser_angles: FlaserAngles::Edge,
            ..Options::default()
        };
        let s = Reader::new(flaser(&r180).as_bytes(), opts)
            .next()
            .unwrap()
            .unwrap();
        assert!((s.beam_angle(0).to_degrees() + 90.0).abs() < 1e-4);
        assert!((s.beam_angle(179).to_degrees() - 89.0).abs() < 1e-3);
        let s = Reader::new(flaser(&r361).as_bytes(), opts)
            .next()
            .unwrap()
            .unwrap();
        assert!((s.beam_angle(0).to_degrees() + 90.0).abs() < 1e-4);
    }

    #[test]
    fn params_set_layout_and_max() {
        let log = format!(
            "PARAM laser_front_laser_fov 3.14159 t h t\n\
             PARAM laser_front_laser_resolution 0.5 t h t\n\
             PARAM robot_front_laser_max 30 t h t\n\
             PARAM robot_use_laser on t h t\n{}",
            flaser("1 2 3")
        );
        let s = read_one(&log).unwrap();
        assert!((s.angle_increment.to_degrees() - 0.5).abs() < 1e-5);
        assert_eq!(s.max_reading, 30.0);
        let opts = Options {
            max_reading: Some(8.0),
            ..Options::default()
        };
        let s = Reader::new(log.as_bytes(), opts).next().unwrap().unwrap();
        assert_eq!(s.max_reading, 8.0);
        let log = format!("PARAM laser_front_laser_fov 180 t h t\n{}", flaser("1 2 3"));
        let s = read_one(&log).unwrap();
        assert!((s.angle_increment.to_degrees() - 90.0).abs() < 1e-4);
    }

    #[test]
    fn robotlaser1_fields() {
        // 3 readings, 2 remissions; laser pose 1 2 0.5, robot pose 0.9 2 0.5.
        let log = "ROBOTLASER1 0 -1.5 3.0 0.01745 81.9 0.01 0 3 1.5 2.5 81.9 2 0 0 \
                   1 2 0.5 0.9 2 0.5 0 0 0.5 0.1 0 99.25 host 99.3\n";
        let s = read_one(log).unwrap();
        assert_eq!(s.ranges, [1.5, 2.5, 81.9]);
        assert_eq!(s.pose, cpm::Pose::new(1.0, 2.0, 0.5));
        assert_eq!(s.timestamp, 99.25);
        assert_eq!(s.max_reading, 81.9);
        assert_eq!(s.start_angle, -1.5);
        assert_eq!(s.angle_increment, 0.01745);
        assert!(s.is_no_return(2) && !s.is_no_return(1) && !s.is_no_return(3));
        let short = "ROBOTLASER1 0 -1.5 3.0 0.01745 81.9 0.01 0 3 1.5 2.5 81.9 2 0 0 1 2\n";
        assert!(matches!(
            kind_of(short),
            (1, LineErrorKind::Truncated { .. })
        ));
    }

    #[test]
    fn truncated_line() {
        let log = "FLASER 3 1 2 3 0.5 0.25\n";
        assert_eq!(
            kind_of(log),
            (1, LineErrorKind::Truncated { needed: 14, got: 7 })
        );
        assert!(matches!(
            kind_of("FLASER\n"),
            (1, LineErrorKind::Truncated { .. })
        ));
    }

    #[test]
    fn non_numeric_field() {
        let log = format!("# c\n{}", flaser("1 x 3"));
        assert_eq!(kind_of(&log), (2, LineErrorKind::NotANumber { field: 4 }));
        let log = format!("FLASER three 1 2 3 {POSE}\n");
        assert_eq!(kind_of(&log), (1, LineErrorKind::NotANumber { field: 2 }));
    }

    #[test]
    fn wrong_beam_count() {
        // Declares 2, holds 3.
        let log = format!("FLASER 2 1 2 3 {POSE}\n");
        assert_eq!(
            kind_of(&log),
            (
                1,
                LineErrorKind::BeamCount {
                    got: 3,
                    expected: 2
                }
            )
        );
        // Differs from the first scan.
        let log = format!("{}{}", flaser("1 2 3"), flaser("1 2"));
        let mut r = Reader::new(log.as_bytes(), Options::default());
        assert!(r.next().unwrap().is_ok());
        match r.next() {
            Some(Err(ReadError::Line(e))) => {
                assert_eq!(e.line, 2);
                assert_eq!(
                    e.kind,
                    LineErrorKind::BeamCount {
                        got: 2,
                        expected: 3
                    }
                );
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            kind_of(&format!("FLASER 0 {POSE}\n")),
            (1, LineErrorKind::BeamCount { .. })
        ));
    }

    #[test]
    fn non_finite_pose_and_bad_range() {
        let log = "FLASER 2 1 2 NaN 0 0 0 0 0 1 h 1\n";
        assert_eq!(kind_of(log), (1, LineErrorKind::NonFinitePose));
        let log = "FLASER 2 1 2 0 inf 0 0 0 0 1 h 1\n";
        assert_eq!(kind_of(log), (1, LineErrorKind::NonFinitePose));
        // A bad reading is a bad beam by default, a bad line on request.
        let strict = Options {
            bad_beams: BadBeams::RejectLine,
            ..Options::default()
        };
        let first = |log: &str, o: Options| Reader::new(log.as_bytes(), o).next().unwrap();
        for (log, beam) in [
            (format!("FLASER 2 1 -2 {POSE}\n"), 1),
            (format!("FLASER 2 nan 2 {POSE}\n"), 0),
            (format!("FLASER 2 inf 2 {POSE}\n"), 0),
        ] {
            match first(&log, strict) {
                Err(ReadError::Line(e)) => {
                    assert_eq!((e.line, e.kind), (1, LineErrorKind::BadRange { beam }))
                }
                other => panic!("{other:?}"),
            }
            let s = first(&log, Options::default()).unwrap();
            assert_eq!(s.bad_beams(), 1);
            assert!(s.is_bad(beam) && !s.is_bad(1 - beam) && !s.is_no_return(beam));
            assert_eq!(s.measurement(beam), cpm::Measurement::Skip);
            assert_eq!(
                s.measurement(1 - beam),
                cpm::Measurement::Range(s.ranges[1 - beam])
            );
        }
    }

    #[test]
    fn skip_policy_counts_and_continues() {
        let log = format!(
            "FLASER 3 1 2\n{}FLASER 3 1 y 3 {POSE}\n{}",
            flaser("1 2 3"),
            flaser("4 5 6")
        );
        let mut r = Reader::new(log.as_bytes(), Options::default()).policy(Policy::Skip);
        let scans: Vec<_> = r.by_ref().collect::<Result<_, _>>().unwrap();
        assert_eq!(scans.len(), 2);
        assert_eq!(r.skipped(), 2);
        assert_eq!(r.lines_read(), 4);
        // Stop yields the first error and ends.
        let mut r = Reader::new(log.as_bytes(), Options::default());
        assert!(matches!(
            r.next(),
            Some(Err(ReadError::Line(LineError { line: 1, .. })))
        ));
        assert!(r.next().is_none());
    }

    #[test]
    fn not_utf8_is_a_bad_number_not_a_crash() {
        let mut bytes = b"FLASER 2 1 ".to_vec();
        bytes.extend_from_slice(&[0xff, 0xfe]);
        bytes.extend_from_slice(format!(" {POSE}\n").as_bytes());
        let e = Reader::new(&bytes[..], Options::default()).next().unwrap();
        assert!(matches!(
            e,
            Err(ReadError::Line(LineError {
                kind: LineErrorKind::NotANumber { field: 4 },
                ..
            }))
        ));
    }

    #[test]
    fn gz_is_opened_transparently() {
        use flate2::{Compression, write::GzEncoder};
        use std::io::Write;
        let dir = std::env::temp_dir().join(format!("cpm-tools-carmen-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.gz");
        let mut enc = GzEncoder::new(std::fs::File::create(&path).unwrap(), Compression::fast());
        enc.write_all(flaser("1 2 3").as_bytes()).unwrap();
        enc.finish().unwrap();
        let scans: Vec<_> = Reader::open(&path, Options::default())
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(scans.len(), 1);
        std::fs::remove_dir_all(&dir).ok();
    }
}

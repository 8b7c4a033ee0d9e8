//! A plain text log of a sonar rig: its description, then one line per
//! firing of the whole rig.
//!
//! # Format
//!
//! ```text
//! CPMSONAR 1
//! # Anything after a '#' is a comment; blank lines are ignored.
//! SENSOR 20 2.0 0.5
//! MOUNT 0.10 0.00 0.0
//! MOUNT 0.00 0.10 1.5708
//! 0.00 1.00 2.00 0.0 1.25 2.0
//! 0.10 1.05 2.00 0.0 1.20 1.9
//! ```
//!
//! - `CPMSONAR 1`: the first line that is not blank or a comment; the
//!   version is 1.
//! - `SENSOR angle max_range min_range`: the sensors' field of view —
//!   perception angle in **degrees**, maximum and minimum range in metres
//!   (every sensor of the rig is alike). A reading at or above `max_range`
//!   means "no echo".
//! - `MOUNT x y theta`: one line per sensor, its pose on the robot (metres,
//!   radians, counter-clockwise from the robot's heading), in reading order.
//! - Then data lines `t x y theta r_1 … r_n`: time (seconds), the robot's
//!   pose in the world, one range per mount (metres).
//!
//! The header must come first; a data line before `SENSOR` and at least one
//! `MOUNT`, or a header line after the first data line, is a
//! [`LineErrorKind::BadHeader`]. Header errors end the reader whatever the
//! policy. Data lines with too few or too many fields, a non-number, a
//! NaN/infinite pose or a bad reading give a [`LineError`] that the
//! [`Policy`] skips or stops at, as in [`crate::carmen`]. A last data line
//! without an end of line is never a frame (its last reading may have lost
//! digits): it is a [`LineErrorKind::HalfWritten`], skipped under either
//! policy; an input that breaks off yields [`ReadError::Broken`].
//!
//! # Examples
//! ```
//! use cpm::Pose;
//! use cpm_tools::sonarlog::{Frame, Reader, Rig, Writer};
//! let rig = Rig {
//!     angle: 20f32.to_radians(),
//!     max_range: 2.0,
//!     min_range: 0.5,
//!     mounts: vec![Pose::new(0.1, 0.0, 0.0), Pose::new(0.0, 0.1, 1.5708)],
//! };
//! let mut bytes = Vec::new();
//! let mut w = Writer::new(&mut bytes, &rig)?;
//! w.write(&Frame { timestamp: 0.5, pose: Pose::new(1.0, 2.0, 0.0), ranges: vec![1.25, 2.0] })?;
//! drop(w);
//! let mut r = Reader::new(&bytes[..])?;
//! assert_eq!(r.rig().mounts.len(), 2);
//! let f = r.next().unwrap()?;
//! assert_eq!(f.ranges, [1.25, 2.0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::{self, BufRead, Write};
use std::path::Path;

use cpm::Pose;

use crate::lines::{Fields, Lines, open_maybe_gz};
use crate::{LineError, LineErrorKind, Policy, ReadError};

/// The first keyword of a sonar log.
pub const MAGIC: &str = "CPMSONAR";

/// The rig a log was recorded with.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// Perception angle, radians.
    pub angle: f32,
    /// Maximum range, metres: a reading at or above it is "no echo".
    pub max_range: f32,
    /// Minimum reliable range, metres.
    pub min_range: f32,
    /// Each sensor's pose on the robot, in reading order.
    pub mounts: Vec<Pose>,
}

/// One firing of the whole rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Time, seconds.
    pub timestamp: f64,
    /// The robot's pose in the world.
    pub pose: Pose,
    /// One range per mount, metres.
    pub ranges: Vec<f32>,
}

/// A streaming sonar log reader: an iterator of frames.
#[derive(Debug)]
pub struct Reader<R> {
    lines: Lines<R>,
    rig: Rig,
    pending: Option<(usize, String)>,
    policy: Policy,
    skipped: usize,
    record: bool,
    recorded: Vec<LineError>,
    line: usize,
    done: bool,
}

fn header_error(line: usize, what: &'static str) -> ReadError {
    ReadError::Line(LineError {
        line,
        kind: LineErrorKind::BadHeader(what),
    })
}

fn is_blank(line: &str) -> bool {
    let t = line.trim_start();
    t.is_empty() || t.starts_with('#')
}

impl Reader<Box<dyn BufRead + Send>> {
    /// Open a log file, gzip-compressed or not.
    ///
    /// # Errors
    /// As [`Reader::new`], and [`ReadError::Io`] if the file cannot be
    /// opened.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        Reader::new(open_maybe_gz(path.as_ref())?)
    }
}

impl<R: BufRead> Reader<R> {
    /// Read the header of `input`; the reader then yields the frames, with
    /// [`Policy::Stop`].
    ///
    /// # Errors
    /// [`ReadError::Line`] with [`LineErrorKind::BadHeader`] (or another
    /// kind for a header line's bad number); [`ReadError::Io`].
    pub fn new(input: R) -> Result<Self, ReadError> {
        let mut lines = Lines::new(input);
        let mut magic = false;
        let mut sensor: Option<(f32, f32, f32)> = None;
        let mut mounts = Vec::new();
        let pending = loop {
            let Some((number, line)) = lines.next_line()? else {
                break None;
            };
            if is_blank(line) {
                continue;
            }
            let f = Fields::new(line);
            let bad = |kind| ReadError::Line(LineError { line: number, kind });
            match f.first() {
                Some(MAGIC) if !magic => {
                    if f.get(1) != Some("1") {
                        return Err(header_error(number, "unsupported version"));
                    }
                    magic = true;
                }
                _ if !magic => return Err(header_error(number, "does not start with CPMSONAR 1")),
                Some("SENSOR") => {
                    if f.len() != 4 {
                        return Err(header_error(
                            number,
                            "SENSOR needs angle max_range min_range",
                        ));
                    }
                    let a = f.number(1).map_err(bad)? as f32;
                    let max = f.number(2).map_err(bad)? as f32;
                    let min = f.number(3).map_err(bad)? as f32;
                    cpm::FieldOfView::new(max, a.to_radians(), min)
                        .map_err(|_| header_error(number, "SENSOR is not a valid field of view"))?;
                    sensor = Some((a.to_radians(), max, min));
                }
                Some("MOUNT") => {
                    if f.len() != 4 {
                        return Err(header_error(number, "MOUNT needs x y theta"));
                    }
                    mounts.push(f.pose(1).map_err(bad)?);
                }
                _ => break Some((number, line.to_owned())),
            }
        };
        let end = lines.number();
        if !magic {
            return Err(header_error(end, "no CPMSONAR header"));
        }
        let line_of_data = pending.as_ref().map_or(end, |(n, _)| *n);
        let Some((angle, max_range, min_range)) = sensor else {
            return Err(header_error(line_of_data, "data before a SENSOR line"));
        };
        if mounts.is_empty() {
            return Err(header_error(line_of_data, "data before a MOUNT line"));
        }
        Ok(Reader {
            lines,
            rig: Rig {
                angle,
                max_range,
                min_range,
                mounts,
            },
            pending,
            policy: Policy::Stop,
            skipped: 0,
            record: false,
            recorded: Vec::new(),
            line: 0,
            done: false,
        })
    }

    /// The same reader, keeping each bad line it skips for
    /// [`Reader::drain_skipped`].
    pub fn record_skipped(mut self, on: bool) -> Self {
        self.record = on;
        self
    }

    /// The bad lines skipped since the last call (with
    /// [`Reader::record_skipped`]).
    pub fn drain_skipped(&mut self) -> std::vec::Drain<'_, LineError> {
        self.recorded.drain(..)
    }

    /// The line number of the last frame yielded.
    pub fn line(&self) -> usize {
        self.line
    }

    /// The same reader with another policy for bad data lines.
    pub fn policy(mut self, policy: Policy) -> Self {
        self.policy = policy;
        self
    }

    /// The rig described by the header.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// Bad lines skipped so far.
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    fn parse(&self, line: &str) -> Result<Frame, LineErrorKind> {
        let f = Fields::new(line);
        if matches!(f.first(), Some(MAGIC | "SENSOR" | "MOUNT")) {
            return Err(LineErrorKind::BadHeader("header line after the data began"));
        }
        let n = self.rig.mounts.len();
        let needed = 4 + n;
        if f.len() < needed {
            return Err(LineErrorKind::Truncated {
                needed,
                got: f.len(),
            });
        }
        if f.len() > needed {
            return Err(LineErrorKind::BeamCount {
                got: f.len() - 4,
                expected: n,
            });
        }
        let timestamp = f.number(0)?;
        let pose = f.pose(1)?;
        let ranges = f.ranges(4, n)?;
        Ok(Frame {
            timestamp,
            pose,
            ranges,
        })
    }
}

impl<R: BufRead> Iterator for Reader<R> {
    type Item = Result<Frame, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let (number, text) = match self.pending.take() {
                Some(p) => p,
                None => match self.lines.next_line() {
                    Ok(Some((n, t))) => (n, t.to_owned()),
                    Ok(None) => {
                        self.done = true;
                        return None;
                    }
                    Err(e) => {
                        self.done = true;
                        return Some(Err(e));
                    }
                },
            };
            if is_blank(&text) {
                continue;
            }
            // A frame line's last field is a reading: a line the input ends
            // inside may have lost digits of it, so it is never a frame.
            let parsed = if self.lines.unterminated() && self.lines.number() == number {
                Err(LineErrorKind::HalfWritten {
                    fields: text.split_ascii_whitespace().count(),
                })
            } else {
                self.parse(&text)
            };
            match parsed {
                Ok(frame) => {
                    self.line = number;
                    return Some(Ok(frame));
                }
                Err(kind)
                    if (self.policy == Policy::Skip
                        || matches!(kind, LineErrorKind::HalfWritten { .. }))
                        && !matches!(kind, LineErrorKind::BadHeader(_)) =>
                {
                    self.skipped += 1;
                    if self.record {
                        let kind =
                            crate::carmen::half_written(self.lines.unterminated(), &text, kind);
                        self.recorded.push(LineError { line: number, kind });
                    }
                }
                Err(kind) => {
                    let kind = crate::carmen::half_written(self.lines.unterminated(), &text, kind);
                    self.done = true;
                    return Some(Err(ReadError::Line(LineError { line: number, kind })));
                }
            }
        }
        None
    }
}

/// Writes a sonar log: the header on creation, then one line per frame.
#[derive(Debug)]
pub struct Writer<W: Write> {
    out: W,
    mounts: usize,
}

/// Why a frame could not be written.
#[derive(Debug)]
#[non_exhaustive]
pub enum WriteError {
    /// The output failed.
    Io(io::Error),
    /// The frame has another number of ranges than the rig has mounts.
    RangeCount {
        /// Mounts on the rig.
        expected: usize,
        /// Ranges in the frame.
        got: usize,
    },
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WriteError::Io(e) => write!(f, "write error: {e}"),
            WriteError::RangeCount { expected, got } => {
                write!(
                    f,
                    "the rig has {expected} sensors but the frame {got} ranges"
                )
            }
        }
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            WriteError::Io(e) => Some(e),
            WriteError::RangeCount { .. } => None,
        }
    }
}

impl From<io::Error> for WriteError {
    fn from(e: io::Error) -> Self {
        WriteError::Io(e)
    }
}

impl<W: Write> Writer<W> {
    /// Write the header of `rig` to `out`.
    ///
    /// # Errors
    /// [`WriteError::Io`].
    pub fn new(mut out: W, rig: &Rig) -> Result<Self, WriteError> {
        writeln!(out, "{MAGIC} 1")?;
        writeln!(
            out,
            "SENSOR {} {} {}",
            rig.angle.to_degrees(),
            rig.max_range,
            rig.min_range
        )?;
        for m in &rig.mounts {
            writeln!(out, "MOUNT {} {} {}", m.x, m.y, m.theta)?;
        }
        Ok(Writer {
            out,
            mounts: rig.mounts.len(),
        })
    }

    /// Write one frame. Numbers are written in Rust's shortest round-trip
    /// form, so reading them back gives the same `f32`s.
    ///
    /// # Errors
    /// [`WriteError::RangeCount`] (nothing written), [`WriteError::Io`].
    pub fn write(&mut self, frame: &Frame) -> Result<(), WriteError> {
        if frame.ranges.len() != self.mounts {
            return Err(WriteError::RangeCount {
                expected: self.mounts,
                got: frame.ranges.len(),
            });
        }
        let mut line = format!(
            "{} {} {} {}",
            frame.timestamp, frame.pose.x, frame.pose.y, frame.pose.theta
        );
        for r in &frame.ranges {
            line.push(' ');
            line.push_str(&r.to_string());
        }
        line.push('\n');
        self.out.write_all(line.as_bytes())?;
        Ok(())
    }

    /// Flush and hand back the output.
    ///
    /// # Errors
    /// [`WriteError::Io`] if flushing fails.
    pub fn finish(mut self) -> Result<W, WriteError> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "CPMSONAR 1\n# rig\nSENSOR 20 2 0.5\nMOUNT 0.1 0 0\nMOUNT 0 0.1 1.5708\n";

    fn first_error(log: &str) -> LineError {
        let r = match Reader::new(log.as_bytes()) {
            Err(ReadError::Line(e)) => return e,
            Err(e) => panic!("{e}"),
            Ok(r) => r,
        };
        for item in r {
            if let Err(ReadError::Line(e)) = item {
                return e;
            }
        }
        panic!("no error in {log:?}")
    }

    #[test]
    fn round_trip() {
        let rig = Rig {
            angle: 0.3,
            max_range: 3.0,
            min_range: 0.1,
            mounts: vec![Pose::new(0.1, -0.2, 0.3); 3],
        };
        let frames: Vec<Frame> = (0..5)
            .map(|i| Frame {
                timestamp: f64::from(i) * 0.1,
                pose: Pose::new(i as f32 * 0.37, -1.0 / 3.0, 0.1),
                ranges: vec![0.123_456_7, 3.0, i as f32],
            })
            .collect();
        let mut w = Writer::new(Vec::new(), &rig).unwrap();
        for f in &frames {
            w.write(f).unwrap();
        }
        assert!(matches!(
            w.write(&Frame {
                ranges: vec![1.0],
                ..frames[0].clone()
            }),
            Err(WriteError::RangeCount {
                expected: 3,
                got: 1
            })
        ));
        let bytes = w.finish().unwrap();
        let r = Reader::new(&bytes[..]).unwrap();
        assert_eq!(
            r.rig(),
            &Rig {
                angle: r.rig().angle,
                ..rig.clone()
            }
        );
        assert!((r.rig().angle - 0.3).abs() < 1e-6);
        let back: Vec<Frame> = r.collect::<Result<_, _>>().unwrap();
        assert_eq!(back, frames);
    }

    #[test]
    fn header_errors() {
        let e = first_error("SENSOR 20 2 0.5\n");
        assert_eq!(
            e.kind,
            LineErrorKind::BadHeader("does not start with CPMSONAR 1")
        );
        assert_eq!(
            first_error("CPMSONAR 2\n").kind,
            LineErrorKind::BadHeader("unsupported version")
        );
        let e = first_error("CPMSONAR 1\nMOUNT 0 0 0\n0 0 0 0 1\n");
        assert_eq!(
            (e.line, e.kind),
            (3, LineErrorKind::BadHeader("data before a SENSOR line"))
        );
        let e = first_error("CPMSONAR 1\nSENSOR 20 2 0.5\n0 0 0 0 1\n");
        assert_eq!(e.kind, LineErrorKind::BadHeader("data before a MOUNT line"));
        let e = first_error("CPMSONAR 1\nSENSOR 20 -2 0.5\n");
        assert_eq!(
            e.kind,
            LineErrorKind::BadHeader("SENSOR is not a valid field of view")
        );
        let e = first_error(&format!("{HEADER}0 0 0 0 1 1\nMOUNT 0 0 0\n"));
        assert_eq!(e.line, 7);
        assert!(matches!(e.kind, LineErrorKind::BadHeader(_)));
        assert!(matches!(
            first_error(""),
            LineError {
                kind: LineErrorKind::BadHeader(_),
                ..
            }
        ));
    }

    #[test]
    fn bad_data_lines() {
        let cases: [(&str, LineErrorKind); 5] = [
            (
                "0 1 2 0 1.0",
                LineErrorKind::Truncated { needed: 6, got: 5 },
            ),
            (
                "0 1 2 0 1.0 1 1",
                LineErrorKind::BeamCount {
                    got: 3,
                    expected: 2,
                },
            ),
            ("0 1 two 0 1.0 1", LineErrorKind::NotANumber { field: 3 }),
            ("0 1 nan 0 1.0 1", LineErrorKind::NonFinitePose),
            ("0 1 2 0 1.0 -1", LineErrorKind::BadRange { beam: 1 }),
        ];
        for (line, kind) in cases {
            let e = first_error(&format!("{HEADER}\n{line}\n"));
            assert_eq!((e.line, e.kind), (7, kind), "{line}");
        }
        let log = format!("{HEADER}0 1 2 0 1 1\n0 1 2 0 x 1\n0 1 2 0 1\n0 1 2 0 1 1\n");
        let mut r = Reader::new(log.as_bytes()).unwrap().policy(Policy::Skip);
        assert_eq!(r.by_ref().filter(Result::is_ok).count(), 2);
        assert_eq!(r.skipped(), 2);
    }
}

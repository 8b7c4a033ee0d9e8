//! A log as a stream of [`Sweep`]s, whatever its format: the one place
//! that knows the log kinds (a further format is one more
//! [`LogKind`] and one more arm here). A ROS 2 bag is the second kind
//! ([`crate::rosbag`]).

use std::fmt;
use std::io::BufRead;
use std::path::Path;

use cpm::{Measurement, Pose};

use super::Options;
use crate::lines::open_maybe_gz;
use crate::noreturn::Declared;
use crate::{LineError, ReadError, carmen, rosbag, sonarlog};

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

/// One scan: its readings and where each beam points.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The scan's 1-based line number in the log (a bag: the scan's 1-based
    /// number among the scan topic's messages).
    pub line: usize,
    /// The scan's timestamp, seconds (a bag: the header stamp).
    pub timestamp: f64,
    /// The sensor's (laser) or robot's (sonar rig) pose in the world.
    pub pose: Pose,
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
    /// The log's maximum reading for this scan, metres (`+∞`: none).
    pub max_reading: f32,
}

/// Tell a log's kind: a file that starts with the MCAP magic (or a folder
/// of `.mcap` files) is a ROS 2 bag ([`rosbag::is_bag`]); otherwise the
/// first non-blank, non-comment line decides (a log that cannot be read
/// that far is taken as CARMEN, whose reader then says why).
///
/// # Errors
/// [`ReadError::Io`] if the file cannot be opened (the message names it).
pub fn detect(path: &Path) -> Result<LogKind, ReadError> {
    if rosbag::is_bag(path) {
        return Ok(LogKind::Bag);
    }
    let mut r = open_maybe_gz(path)?;
    let mut line = Vec::new();
    loop {
        line.clear();
        match r.read_until(b'\n', &mut line) {
            Ok(0) | Err(_) => return Ok(LogKind::Carmen),
            Ok(_) => {}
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

/// A stream of sweeps from a log file, and the bad lines skipped.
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
    /// Open a log of `kind`; with `record`, each bad line skipped is kept
    /// for [`Sweeps::drain_skipped`] (a bag's skipped messages are only
    /// counted, [`Sweeps::skipped`]).
    ///
    /// # Errors
    /// [`ReadError`] if it cannot be opened, (sonar) its header is bad or
    /// (bag) it has no scan topic.
    pub fn open(
        path: &Path,
        kind: LogKind,
        options: &Options,
        record: bool,
    ) -> Result<Self, ReadError> {
        Ok(Sweeps {
            inner: match kind {
                LogKind::Carmen => SweepsInner::Carmen(
                    carmen::Reader::open(path, options.carmen)?
                        .policy(options.policy)
                        .record_skipped(record),
                ),
                LogKind::Sonar => SweepsInner::Sonar(
                    sonarlog::Reader::open(path)?
                        .policy(options.policy)
                        .record_skipped(record),
                ),
                LogKind::Bag => SweepsInner::Bag(Box::new(
                    rosbag::Reader::open(path, options.rosbag.clone(), options.policy)
                        .map_err(ReadError::Bag)?,
                )),
            },
        })
    }

    /// Bad lines skipped so far (a bag: messages that did not decode and
    /// scans that got no pose).
    pub fn skipped(&self) -> usize {
        match &self.inner {
            SweepsInner::Carmen(r) => r.skipped(),
            SweepsInner::Sonar(r) => r.skipped(),
            SweepsInner::Bag(r) => r.skipped(),
        }
    }

    /// The bad lines skipped since the last call (when recording).
    pub fn drain_skipped(&mut self) -> Vec<LineError> {
        match &mut self.inner {
            SweepsInner::Carmen(r) => r.drain_skipped().collect(),
            SweepsInner::Sonar(r) => r.drain_skipped().collect(),
            SweepsInner::Bag(_) => Vec::new(),
        }
    }

    /// The maximum range the log states itself, read so far (CARMEN only:
    /// a sonar log's `SENSOR` range is its no-echo reading by definition,
    /// and a bag's readings say "no return" themselves, REP 117).
    pub fn declared(&self) -> Option<Declared> {
        match &self.inner {
            SweepsInner::Carmen(r) => r.declared(),
            SweepsInner::Sonar(_) | SweepsInner::Bag(_) => None,
        }
    }
}

impl Iterator for Sweeps {
    type Item = Result<Sweep, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        Some(match &mut self.inner {
            SweepsInner::Carmen(r) => r.next()?.map(|mut s| {
                // The heading in [−π, π], as a bag's (whose quaternions
                // cannot carry a multiple of 2π): a log and its bag map to
                // the same cells.
                s.pose.theta = reduced(s.pose.theta);
                Sweep {
                    line: s.line,
                    timestamp: s.timestamp,
                    pose: s.pose,
                    beams: (0..s.ranges.len())
                        .map(|i| Pose::new(s.pose.x, s.pose.y, s.pose.theta + s.beam_angle(i)))
                        .collect(),
                    readings: (0..s.ranges.len()).map(|i| s.measurement(i)).collect(),
                    fan: Some((s.pose, s.start_angle, s.angle_increment)),
                    aperture: s.angle_increment.abs(),
                    max_reading: s.max_reading,
                }
            }),
            SweepsInner::Sonar(r) => {
                let rig = r.rig().clone();
                let item = r.next()?;
                let line = r.line();
                item.map(|f| Sweep {
                    line,
                    timestamp: f.timestamp,
                    pose: f.pose,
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

//! A streaming reader of ROS 2 bags (rosbag2 MCAP files): laser scans and
//! range readings with their poses, as the replay's [`Sweep`]s.
//!
//! # What is read
//!
//! - **Scans**: `sensor_msgs/LaserScan` (one [`Sweep`] with a laser fan per
//!   message: beam `i` at `angle_min + i · angle_increment` from the laser's
//!   heading) or `sensor_msgs/Range` (one sweep of one beam per message,
//!   whose cone is the message's `field_of_view`). Without
//!   [`Options::scan_topic`] the scans are the first `LaserScan` topic of
//!   the bag (in channel order), or, if it has none, every `Range` topic (a
//!   sonar rig: one topic per transducer, each in its own frame).
//! - **Poses**: from the TF tree (`tf2_msgs/TFMessage` on `/tf` and
//!   `/tf_static`; a topic whose name ends in `tf_static` is static) or from
//!   `nav_msgs/Odometry` (its header frame is the parent, `child_frame_id`
//!   the child, the pose the child's pose in the parent), looked up at the
//!   scan's header stamp and interpolated in time as [`frames`] says. Under
//!   [`PoseSource::Odometry`] the moving TF links (`/tf`) are ignored and the
//!   static ones (the sensor's mount) still used; under [`PoseSource::Tf`]
//!   the odometry topics are ignored; [`PoseSource::Auto`] takes TF if the
//!   bag has a moving TF topic, else odometry.
//! - **Readings**, under ROS REP 117: `+inf` is "no return" (nothing within
//!   `range_max`: [`Measurement::NoReturn`], mapped under the replay's
//!   no-return policy), `-inf` "too close" ([`Measurement::TooClose`]), NaN
//!   an invalid beam ([`Measurement::Skip`]); a finite reading outside
//!   `[range_min, range_max]` is invalid too (REP 117: discard it) and is
//!   skipped. The message's `range_max` is the sweep's maximum reading.
//!
//! Each pose's heading is reduced to `[−π, π]` ([`frames::reduce_heading`])
//! and handed to `cpm` as f32, as the replay does for a CARMEN log, so a
//! CARMEN log and its conversion to a bag map to the same cells.
//!
//! A scan waits (in a queue, in bag order) until every moving link of its
//! chain has a sample at or after its stamp; a scan that never gets a pose
//! (see [`frames::NoPose`]) and a message that does not decode are counted
//! ([`Reader::skipped`], [`Reader::stats`]) and skipped under
//! [`Policy::Skip`], or end the stream with an error under [`Policy::Stop`].
//!
//! Files: a `.mcap` file, or a rosbag2 folder (its `.mcap` files in name
//! order, read as one stream). The file is streamed through
//! [`mcap::io::MessageReader`] (chunks decompressed as they come: zstd and
//! lz4 are built in); memory holds one chunk, the waiting scans and the
//! transform samples since the last scan.

pub mod frames;
pub mod msgs;

use std::collections::VecDeque;
use std::fmt;
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};

use cpm::{Measurement, Pose};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader};

use crate::Policy;
use crate::replay::Sweep;
use frames::{Buffer, Lookup, NoPose, Planar};
use msgs::names;

/// The first bytes of every MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Scans held while waiting for their poses, at most; the oldest is then
/// resolved with what is known (or skipped).
pub const MAX_WAITING: usize = 4096;

/// Where poses come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PoseSource {
    /// TF if the bag has a moving TF topic, else odometry.
    #[default]
    Auto,
    /// The TF tree only (`/tf`, `/tf_static`).
    Tf,
    /// `nav_msgs/Odometry` for the moving link, `/tf_static` for the mounts.
    Odometry,
}

/// Reader settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The scan topic; `None`: chosen as the module docs say.
    pub scan_topic: Option<String>,
    /// Where poses come from.
    pub poses: PoseSource,
    /// The frame the map is in; `None`: the top of each scan's chain.
    pub fixed_frame: Option<String>,
    /// Longest gap between two pose samples interpolated across, seconds.
    pub max_pose_gap: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scan_topic: None,
            poses: PoseSource::Auto,
            fixed_frame: None,
            max_pose_gap: 1.0,
        }
    }
}

/// Why a bag could not be read.
#[derive(Debug)]
#[non_exhaustive]
pub enum BagError {
    /// The file system failed.
    Io(PathBuf, std::io::Error),
    /// The MCAP container is malformed.
    Mcap(PathBuf, mcap::McapError),
    /// A folder with no `.mcap` file.
    NoMcapFile(PathBuf),
    /// The bag has no `LaserScan` or `Range` topic (or not the one asked for).
    NoScanTopic(String),
    /// A message on `topic` does not decode (under [`Policy::Stop`]).
    Decode {
        /// The topic.
        topic: String,
        /// The message's log time, nanoseconds.
        log_time: u64,
        /// What is wrong.
        error: msgs::DecodeError,
    },
    /// A scan got no pose (under [`Policy::Stop`]).
    NoPose {
        /// The scan's stamp, nanoseconds.
        stamp: i64,
        /// Why.
        why: NoPose,
    },
}

impl fmt::Display for BagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BagError::Io(p, e) => write!(f, "{}: {e}", p.display()),
            BagError::Mcap(p, e) => write!(f, "{}: bad MCAP file: {e}", p.display()),
            BagError::NoMcapFile(p) => write!(f, "{}: no .mcap file in the folder", p.display()),
            BagError::NoScanTopic(t) => write!(f, "no scan topic: {t}"),
            BagError::Decode {
                topic,
                log_time,
                error,
            } => write!(f, "topic {topic}, log time {log_time} ns: {error}"),
            BagError::NoPose { stamp, why } => {
                write!(f, "scan stamped {stamp} ns has no pose: {why}")
            }
        }
    }
}

impl std::error::Error for BagError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BagError::Io(_, e) => Some(e),
            BagError::Mcap(_, e) => Some(e),
            BagError::Decode { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// A topic of the bag and its message type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic {
    /// The topic's name.
    pub name: String,
    /// The schema's name (`sensor_msgs/msg/LaserScan`).
    pub type_name: String,
}

/// Whether the file at `path` starts with the MCAP magic (or is a folder
/// holding a `.mcap` file).
pub fn is_bag(path: &Path) -> bool {
    if path.is_dir() {
        return files(path).is_ok_and(|f| !f.is_empty());
    }
    let mut head = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| &head == MAGIC)
}

/// The `.mcap` files of a bag: the file itself, or a folder's in name order.
fn files(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let io = |e| BagError::Io(path.to_path_buf(), e);
    let mut out = Vec::new();
    for entry in std::fs::read_dir(path).map_err(io)? {
        let p = entry.map_err(io)?.path();
        if p.extension().is_some_and(|e| e == "mcap") {
            out.push(p);
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(BagError::NoMcapFile(path.to_path_buf()));
    }
    Ok(out)
}

/// The topics of the bag, in channel order: from each file's summary
/// section, or by reading the file through where it has none.
///
/// # Errors
/// [`BagError`] if a file cannot be read or is not MCAP.
pub fn topics(path: &Path) -> Result<Vec<Topic>, BagError> {
    let mut out: Vec<Topic> = Vec::new();
    for file in files(path)? {
        let mut channels: Vec<(u16, Topic)> = match summary(&file)? {
            Some(s) => s.channels.values().map(|c| (c.id, topic_of(c))).collect(),
            None => {
                let mut seen = Vec::new();
                for m in open_messages(&file)? {
                    let m = m.map_err(|e| BagError::Mcap(file.clone(), e))?;
                    if !seen.iter().any(|(id, _)| *id == m.channel.id) {
                        seen.push((m.channel.id, topic_of(&m.channel)));
                    }
                }
                seen
            }
        };
        channels.sort_by_key(|(id, _)| *id);
        for (_, t) in channels {
            if !out.contains(&t) {
                out.push(t);
            }
        }
    }
    Ok(out)
}

fn topic_of(c: &mcap::Channel<'_>) -> Topic {
    Topic {
        name: c.topic.clone(),
        type_name: c
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default(),
    }
}

/// The summary section of one file, if it has one.
fn summary(path: &Path) -> Result<Option<mcap::Summary>, BagError> {
    let io = |e| BagError::Io(path.to_path_buf(), e);
    let mut file = File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    let mut reader = SummaryReader::new_with_options(
        mcap::sans_io::summary_reader::SummaryReaderOptions::default().with_file_size(size),
    );
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| BagError::Mcap(path.to_path_buf(), e))? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).map_err(io)?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let at = file.seek(to).map_err(io)?;
                reader.notify_seeked(at);
            }
        }
    }
    Ok(reader.finish())
}

type Messages = Box<dyn Iterator<Item = mcap::McapResult<mcap::Message<'static>>> + Send>;

fn open_messages(path: &Path) -> Result<Messages, BagError> {
    let file = File::open(path).map_err(|e| BagError::Io(path.to_path_buf(), e))?;
    Ok(Box::new(mcap::io::MessageReader::new(BufReader::new(file))))
}

/// What the reader counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Scan messages read.
    pub scans: usize,
    /// Transform samples taken (TF transforms and odometry messages).
    pub transforms: usize,
    /// Messages that did not decode (or held a non-finite pose).
    pub undecodable: usize,
    /// Scans that got no pose.
    pub without_pose: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Scan,
    Tf,
    TfStatic,
    Odometry,
    Other,
}

/// A scan waiting for its pose.
#[derive(Debug, Clone)]
enum Waiting {
    Laser(msgs::LaserScan),
    Range(msgs::Range),
}

impl Waiting {
    fn header(&self) -> &msgs::Header {
        match self {
            Waiting::Laser(s) => &s.header,
            Waiting::Range(r) => &r.header,
        }
    }
}

/// A stream of sweeps from a bag.
pub struct Reader {
    messages: Box<dyn Iterator<Item = Result<mcap::Message<'static>, BagError>> + Send>,
    roles: Vec<(String, Role)>,
    /// Whether poses move: a chain must then hold a moving link.
    moving: bool,
    options: Options,
    policy: Policy,
    buffer: Buffer,
    /// The waiting scans, each with its 1-based number among the scans.
    waiting: VecDeque<(usize, Waiting)>,
    stats: Stats,
    done: bool,
}

impl fmt::Debug for Reader {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Reader")
            .field("roles", &self.roles)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl Reader {
    /// Open a bag (a `.mcap` file or a rosbag2 folder).
    ///
    /// # Errors
    /// [`BagError`] if it cannot be read, or has no scan topic.
    pub fn open(path: &Path, options: Options, policy: Policy) -> Result<Self, BagError> {
        let topics = topics(path)?;
        let (roles, moving) = roles(&topics, &options)?;
        let mut streams = Vec::new();
        for file in files(path)? {
            let messages = open_messages(&file)?;
            streams.push(messages.map(move |m| m.map_err(|e| BagError::Mcap(file.clone(), e))));
        }
        let gap = (options.max_pose_gap.max(0.0) * 1e9).min(i64::MAX as f64) as i64;
        Ok(Reader {
            messages: Box::new(streams.into_iter().flatten()),
            roles,
            moving,
            options,
            policy,
            buffer: Buffer::new(gap),
            waiting: VecDeque::new(),
            stats: Stats::default(),
            done: false,
        })
    }

    /// The topics read and what each is for.
    pub fn topics(&self) -> impl Iterator<Item = (&str, &'static str)> {
        self.roles.iter().filter_map(|(t, r)| {
            let what = match r {
                Role::Scan => "scans",
                Role::Tf => "moving transforms",
                Role::TfStatic => "static transforms",
                Role::Odometry => "odometry",
                Role::Other => return None,
            };
            Some((t.as_str(), what))
        })
    }

    /// Messages and scans skipped so far (undecodable, or without a pose).
    pub fn skipped(&self) -> usize {
        self.stats.undecodable + self.stats.without_pose
    }

    /// What was read so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    fn role(&self, topic: &str) -> Role {
        self.roles
            .iter()
            .find(|(t, _)| t == topic)
            .map_or(Role::Other, |(_, r)| *r)
    }

    /// Take one message in. `Err` only under [`Policy::Stop`].
    fn take(&mut self, m: &mcap::Message<'static>) -> Result<(), BagError> {
        let role = self.role(&m.channel.topic);
        let type_name = m.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        let decoded = match role {
            Role::Other => return Ok(()),
            Role::Scan if type_name == names::LASER_SCAN => {
                msgs::decode::<msgs::LaserScan>(names::LASER_SCAN, &m.data).map(|s| {
                    let n = self.stats.scans + 1;
                    self.waiting.push_back((n, Waiting::Laser(s)));
                })
            }
            Role::Scan => msgs::decode::<msgs::Range>(names::RANGE, &m.data).map(|r| {
                let n = self.stats.scans + 1;
                self.waiting.push_back((n, Waiting::Range(r)));
            }),
            Role::Tf | Role::TfStatic => {
                msgs::decode::<msgs::TfMessage>(names::TF_MESSAGE, &m.data).map(|tf| {
                    for t in tf.transforms {
                        let Some(p) =
                            Planar::from_ros(t.transform.translation, t.transform.rotation)
                        else {
                            self.stats.undecodable += 1;
                            continue;
                        };
                        self.stats.transforms += 1;
                        if role == Role::TfStatic {
                            self.buffer
                                .set_static(&t.header.frame_id, &t.child_frame_id, p);
                        } else {
                            let at = t.header.stamp.nanos();
                            self.buffer
                                .add(&t.header.frame_id, &t.child_frame_id, at, p);
                        }
                    }
                })
            }
            Role::Odometry => {
                msgs::decode::<msgs::OdometryHead>(names::ODOMETRY, &m.data).map(|o| {
                    match Planar::from_ros(o.pose.position, o.pose.orientation) {
                        Some(p) => {
                            self.stats.transforms += 1;
                            let at = o.header.stamp.nanos();
                            self.buffer
                                .add(&o.header.frame_id, &o.child_frame_id, at, p);
                        }
                        None => self.stats.undecodable += 1,
                    }
                })
            }
        };
        if role == Role::Scan && decoded.is_ok() {
            self.stats.scans += 1;
        }
        match decoded {
            Ok(()) => Ok(()),
            Err(error) => {
                self.stats.undecodable += 1;
                match self.policy {
                    Policy::Skip => Ok(()),
                    Policy::Stop => Err(BagError::Decode {
                        topic: m.channel.topic.clone(),
                        log_time: m.log_time,
                        error,
                    }),
                }
            }
        }
    }

    /// The first waiting scan's sweep, if its pose is settled; `final_`:
    /// no more messages (or too many waiting), so a `Wait` is a miss.
    fn settle(&mut self, final_: bool) -> Option<Settled> {
        let (_, head) = self.waiting.front()?;
        let header = head.header();
        let stamp = header.stamp.nanos();
        let moving = self.moving;
        let found = match self.buffer.lookup(
            &header.frame_id,
            self.options.fixed_frame.as_deref(),
            stamp,
            moving,
        ) {
            Lookup::Found(p) => Ok(p),
            Lookup::Wait(why) if final_ => Err(why),
            Lookup::Wait(_) => return None,
            Lookup::Never(why) => Err(why),
        };
        let (number, scan) = self.waiting.pop_front()?;
        self.buffer.forget_before(stamp);
        let pose = found.and_then(|p| {
            let pose = Pose::new(p.x as f32, p.y as f32, frames::reduce_heading(p.yaw) as f32);
            if pose.is_finite() {
                Ok(pose)
            } else {
                Err(NoPose::NotConnected(scan.header().frame_id.clone()))
            }
        });
        Some(match pose {
            Ok(pose) => Settled::Sweep(sweep(number, &scan, pose)),
            Err(why) => {
                self.stats.without_pose += 1;
                match self.policy {
                    Policy::Stop => Settled::Error(BagError::NoPose { stamp, why }),
                    Policy::Skip => Settled::Skipped,
                }
            }
        })
    }
}

/// What became of the first waiting scan.
enum Settled {
    Sweep(Sweep),
    Skipped,
    Error(BagError),
}

/// The sweep of scan number `line` at `pose` (the sensor's pose in the
/// fixed frame).
fn sweep(line: usize, scan: &Waiting, pose: Pose) -> Sweep {
    match scan {
        Waiting::Laser(s) => {
            let n = s.ranges.len();
            Sweep {
                line,
                timestamp: s.header.stamp.seconds(),
                pose,
                beams: (0..n)
                    .map(|i| {
                        let angle = s.angle_min + i as f32 * s.angle_increment;
                        Pose::new(pose.x, pose.y, pose.theta + angle)
                    })
                    .collect(),
                readings: s
                    .ranges
                    .iter()
                    .map(|&r| reading(r, s.range_min, s.range_max))
                    .collect(),
                fan: Some((pose, s.angle_min, s.angle_increment)),
                aperture: s.angle_increment.abs(),
                max_reading: s.range_max,
            }
        }
        Waiting::Range(r) => Sweep {
            line,
            timestamp: r.header.stamp.seconds(),
            pose,
            beams: vec![pose],
            readings: vec![reading(r.range, r.min_range, r.max_range)],
            fan: None,
            aperture: r.field_of_view,
            max_reading: r.max_range,
        },
    }
}

/// One reading under REP 117 (see the module docs).
///
/// # Examples
/// ```
/// use cpm::Measurement;
/// use cpm_tools::rosbag::reading;
/// assert_eq!(reading(f32::INFINITY, 0.1, 30.0), Measurement::NoReturn);
/// assert_eq!(reading(f32::NEG_INFINITY, 0.1, 30.0), Measurement::TooClose);
/// assert_eq!(reading(f32::NAN, 0.1, 30.0), Measurement::Skip);
/// assert_eq!(reading(31.0, 0.1, 30.0), Measurement::Skip);
/// assert_eq!(reading(0.05, 0.1, 30.0), Measurement::Skip);
/// assert_eq!(reading(2.5, 0.1, 30.0), Measurement::Range(2.5));
/// ```
pub fn reading(r: f32, min: f32, max: f32) -> Measurement {
    match Measurement::from_rep117(r) {
        Measurement::Range(r) if !(r >= min && r <= max) => Measurement::Skip,
        m => m,
    }
}

/// The topics' roles under the options, and whether poses move (odometry
/// asked for, or TF with a moving TF topic).
fn roles(topics: &[Topic], options: &Options) -> Result<(Vec<(String, Role)>, bool), BagError> {
    let is = |t: &Topic, name: &str| t.type_name == name;
    let scans: Vec<&Topic> = match &options.scan_topic {
        Some(want) => {
            let t = topics
                .iter()
                .find(|t| &t.name == want)
                .ok_or_else(|| BagError::NoScanTopic(format!("the bag has no topic {want}")))?;
            if !(is(t, names::LASER_SCAN) || is(t, names::RANGE)) {
                return Err(BagError::NoScanTopic(format!(
                    "{want} is {}, not {} or {}",
                    t.type_name,
                    names::LASER_SCAN,
                    names::RANGE
                )));
            }
            vec![t]
        }
        None => match topics.iter().find(|t| is(t, names::LASER_SCAN)) {
            Some(t) => vec![t],
            None => topics.iter().filter(|t| is(t, names::RANGE)).collect(),
        },
    };
    if scans.is_empty() {
        return Err(BagError::NoScanTopic(format!(
            "the bag has no {} or {} topic",
            names::LASER_SCAN,
            names::RANGE
        )));
    }
    let is_static = |t: &Topic| t.name.ends_with("tf_static");
    let moving_tf = topics
        .iter()
        .any(|t| is(t, names::TF_MESSAGE) && !is_static(t));
    let use_tf = match options.poses {
        PoseSource::Tf => true,
        PoseSource::Odometry => false,
        PoseSource::Auto => moving_tf || !topics.iter().any(|t| is(t, names::ODOMETRY)),
    };
    let roles = topics
        .iter()
        .map(|t| {
            let role = if scans.contains(&t) {
                Role::Scan
            } else if is(t, names::TF_MESSAGE) && is_static(t) {
                Role::TfStatic
            } else if is(t, names::TF_MESSAGE) && use_tf {
                Role::Tf
            } else if is(t, names::ODOMETRY) && !use_tf {
                Role::Odometry
            } else {
                Role::Other
            };
            (t.name.clone(), role)
        })
        .collect();
    Ok((roles, !use_tf || moving_tf))
}

impl Iterator for Reader {
    type Item = Result<Sweep, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let full = self.waiting.len() >= MAX_WAITING;
            match self.settle(self.done || full) {
                Some(Settled::Skipped) => continue,
                Some(Settled::Sweep(s)) => return Some(Ok(s)),
                Some(Settled::Error(e)) => {
                    self.done = true;
                    self.waiting.clear();
                    return Some(Err(e));
                }
                None if self.done => return None,
                None => {}
            }
            match self.messages.next() {
                None => self.done = true,
                Some(Err(e)) => {
                    self.done = true;
                    self.waiting.clear();
                    return Some(Err(e));
                }
                Some(Ok(m)) => {
                    if let Err(e) = self.take(&m) {
                        self.done = true;
                        self.waiting.clear();
                        return Some(Err(e));
                    }
                }
            }
        }
    }
}

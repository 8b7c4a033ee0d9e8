//! Frames in the plane: the transforms of a bag's TF tree (and odometry),
//! looked up at a scan's stamp.
//!
//! # How a scan's pose is found
//!
//! Every transform message names a *parent* frame (its header's
//! `frame_id`) and a *child* frame (`child_frame_id`) and gives the child's
//! pose in the parent. Each frame has at most one parent (TF's tree rule);
//! a later message for the same child with another parent re-parents it.
//! A scan in frame `laser` is placed by walking up from `laser`, parent by
//! parent (`laser` → `base_link` → `odom` → `map` in the usual ROS set-up,
//! REP 105), composing each link's transform at the scan's stamp, until
//! the *fixed frame*: the one the user named, or else the top of the
//! chain (the first frame that has no parent).
//!
//! A link from a static transform (`/tf_static`) holds at every time. A
//! moving link (`/tf`, or `nav_msgs/Odometry`) is **interpolated** between
//! the two samples that bracket the stamp: linearly in x and y, and along
//! the shorter way round in heading. A stamp equal to a sample's takes
//! that sample exactly. No link is extrapolated: a scan before a link's
//! first sample, after its last, or between two samples more than the
//! allowed gap apart gets no pose (the reader counts and skips it).
//!
//! Poses are planar: a transform's rotation is reduced to its heading
//! (yaw, `atan2(2(wz + xy), 1 − 2(y² + z²))`), and z, roll and pitch are
//! dropped. Everything is computed in f64 and handed to `cpm` as f32 at
//! the end. Composing with an identity transform changes no bit.
//!
//! Cost: a lookup walks the chain once (a hash look-up per link, a binary
//! search per moving link); each moving link keeps the samples since the
//! last scan's stamp minus the allowed gap.

use std::collections::{HashMap, VecDeque};
use std::f64::consts::PI;

use super::msgs::{Point, Quaternion};

/// A rigid motion in the plane: a child frame's pose in its parent, metres
/// and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planar {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians (counter-clockwise).
    pub yaw: f64,
}

impl Planar {
    /// No motion.
    pub const IDENTITY: Planar = Planar {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };

    /// The planar part of a ROS transform (translation x, y; the rotation's
    /// yaw). `None` if a number is not finite or the quaternion is zero.
    pub fn from_ros(t: Point, q: Quaternion) -> Option<Planar> {
        let norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
        if !(norm.is_finite() && norm > 0.0 && t.x.is_finite() && t.y.is_finite()) {
            return None;
        }
        let yaw = (2.0 * (q.w * q.z + q.x * q.y)).atan2(norm - 2.0 * (q.y * q.y + q.z * q.z));
        Some(Planar {
            x: t.x,
            y: t.y,
            yaw,
        })
    }

    /// `self` followed by `child`: the pose in `self`'s parent of a frame
    /// whose pose in `self`'s child frame is `child`.
    pub fn then(self, child: Planar) -> Planar {
        let (s, c) = self.yaw.sin_cos();
        Planar {
            x: self.x + (c * child.x - s * child.y),
            y: self.y + (s * child.x + c * child.y),
            yaw: self.yaw + child.yaw,
        }
    }

    /// The pose a fraction `alpha` of the way from `self` to `to` (the
    /// heading along the shorter way round).
    pub fn lerp(self, to: Planar, alpha: f64) -> Planar {
        let turn = reduce_heading(to.yaw - self.yaw);
        Planar {
            x: self.x + alpha * (to.x - self.x),
            y: self.y + alpha * (to.y - self.y),
            yaw: self.yaw + alpha * turn,
        }
    }
}

/// A heading in `[−π, π]`: unchanged (bit for bit) if it is already there,
/// else `atan2(sin, cos)` of it.
///
/// # Examples
/// ```
/// use cpm_tools::rosbag::frames::reduce_heading;
/// assert_eq!(reduce_heading(1.25), 1.25);
/// assert!((reduce_heading(7.0) - (7.0 - 2.0 * std::f64::consts::PI)).abs() < 1e-12);
/// ```
pub fn reduce_heading(yaw: f64) -> f64 {
    if (-PI..=PI).contains(&yaw) {
        yaw
    } else {
        yaw.sin().atan2(yaw.cos())
    }
}

/// A frame name as TF compares it: without a leading `/` (ROS 1 style).
pub fn frame_name(name: &str) -> &str {
    name.strip_prefix('/').unwrap_or(name)
}

#[derive(Debug, Clone)]
enum Link {
    Static(Planar),
    Moving(VecDeque<(i64, Planar)>),
}

/// Why a scan got no pose.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NoPose {
    /// The stamp is before a moving link's first sample.
    BeforeFirstSample(String),
    /// The stamp falls between two samples of a link farther apart than
    /// allowed.
    GapTooLong(String),
    /// A link's samples all precede the stamp and no more will come.
    AfterLastSample(String),
    /// The chain never reaches the fixed frame (or has a loop).
    NotConnected(String),
}

impl std::fmt::Display for NoPose {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPose::BeforeFirstSample(c) => write!(f, "before the first transform of {c}"),
            NoPose::GapTooLong(c) => write!(f, "in a gap of the transforms of {c}"),
            NoPose::AfterLastSample(c) => write!(f, "after the last transform of {c}"),
            NoPose::NotConnected(c) => write!(f, "frame {c} not connected to the fixed frame"),
        }
    }
}

/// What a lookup found.
#[derive(Debug, Clone, PartialEq)]
pub enum Lookup {
    /// The frame's pose in the fixed frame.
    Found(Planar),
    /// Not yet known: a link's samples end before the stamp, or a link
    /// is missing; a later message may settle it.
    Wait(NoPose),
    /// Never: no later message can give this stamp a pose.
    Never(NoPose),
}

/// The links of a TF tree, each with its samples in time.
#[derive(Debug, Clone, Default)]
pub struct Buffer {
    links: HashMap<String, (String, Link)>,
    max_gap: i64,
}

/// Longest chain walked before calling it a loop.
const MAX_DEPTH: usize = 64;

impl Buffer {
    /// An empty buffer; moving links are interpolated only between samples
    /// at most `max_gap` nanoseconds apart.
    pub fn new(max_gap: i64) -> Self {
        Buffer {
            links: HashMap::new(),
            max_gap,
        }
    }

    /// A static link: `child`'s pose in `parent` at every time.
    pub fn set_static(&mut self, parent: &str, child: &str, pose: Planar) {
        self.links.insert(
            frame_name(child).to_string(),
            (frame_name(parent).to_string(), Link::Static(pose)),
        );
    }

    /// A sample of a moving link at `t` nanoseconds (a sample at a stamp
    /// already held replaces it).
    pub fn add(&mut self, parent: &str, child: &str, t: i64, pose: Planar) {
        let parent = frame_name(parent);
        let entry = self
            .links
            .entry(frame_name(child).to_string())
            .or_insert_with(|| (parent.to_string(), Link::Moving(VecDeque::new())));
        if entry.0 != parent {
            entry.0 = parent.to_string();
        }
        let samples = match &mut entry.1 {
            Link::Moving(s) => s,
            other => {
                *other = Link::Moving(VecDeque::new());
                match other {
                    Link::Moving(s) => s,
                    Link::Static(_) => return,
                }
            }
        };
        match samples.back() {
            Some(&(last, _)) if last < t => samples.push_back((t, pose)),
            None => samples.push_back((t, pose)),
            _ => match samples.binary_search_by_key(&t, |s| s.0) {
                Ok(i) => {
                    if let Some(s) = samples.get_mut(i) {
                        s.1 = pose;
                    }
                }
                Err(i) => samples.insert(i, (t, pose)),
            },
        }
    }

    /// Drop the samples no lookup at `t` or later needs (keeping one before
    /// `t − max_gap`).
    pub fn forget_before(&mut self, t: i64) {
        let keep = t.saturating_sub(self.max_gap);
        for (_, link) in self.links.values_mut() {
            if let Link::Moving(s) = link {
                while s.len() > 1 && s.get(1).is_some_and(|n| n.0 <= keep) {
                    s.pop_front();
                }
            }
        }
    }

    /// The pose of `frame` in `fixed` (or in the top of its chain) at `t`
    /// nanoseconds. With `moving`, a chain to the top that has no moving
    /// link is not taken (its moving link has not come yet): `Wait`.
    pub fn lookup(&self, frame: &str, fixed: Option<&str>, t: i64, moving: bool) -> Lookup {
        let mut at = frame_name(frame);
        let fixed = fixed.map(frame_name);
        // Built from the fixed frame down: pose = link_k ∘ … ∘ link_1.
        let mut chain = Vec::new();
        let mut moved = false;
        for _ in 0..MAX_DEPTH {
            if Some(at) == fixed {
                return Lookup::Found(compose(&chain));
            }
            let Some((parent, link)) = self.links.get(at) else {
                return match fixed {
                    None if moved || !moving => Lookup::Found(compose(&chain)),
                    _ => Lookup::Wait(NoPose::NotConnected(frame.to_string())),
                };
            };
            match link {
                Link::Static(p) => chain.push(*p),
                Link::Moving(samples) => match sample_at(samples, t, self.max_gap) {
                    Ok(p) => {
                        moved = true;
                        chain.push(p);
                    }
                    Err(Some(why)) => return Lookup::Never(why.named(at)),
                    Err(None) => {
                        return Lookup::Wait(NoPose::AfterLastSample(at.to_string()));
                    }
                },
            }
            at = parent;
        }
        Lookup::Never(NoPose::NotConnected(frame.to_string()))
    }
}

/// The links from the sensor up, composed from the top down.
fn compose(chain: &[Planar]) -> Planar {
    chain
        .iter()
        .rev()
        .fold(None, |acc: Option<Planar>, &p| {
            Some(acc.map_or(p, |a| a.then(p)))
        })
        .unwrap_or(Planar::IDENTITY)
}

enum Miss {
    Before,
    Gap,
}

impl Miss {
    fn named(self, link: &str) -> NoPose {
        match self {
            Miss::Before => NoPose::BeforeFirstSample(link.to_string()),
            Miss::Gap => NoPose::GapTooLong(link.to_string()),
        }
    }
}

/// The link's pose at `t`: `Err(None)` if all samples precede `t`.
fn sample_at(
    samples: &VecDeque<(i64, Planar)>,
    t: i64,
    max_gap: i64,
) -> Result<Planar, Option<Miss>> {
    let i = match samples.binary_search_by_key(&t, |s| s.0) {
        Ok(i) => return samples.get(i).map(|s| s.1).ok_or(None),
        Err(i) => i,
    };
    if i == samples.len() {
        return Err(None);
    }
    let (Some(&(t1, p1)), Some(i0)) = (samples.get(i), i.checked_sub(1)) else {
        return Err(Some(Miss::Before));
    };
    let Some(&(t0, p0)) = samples.get(i0) else {
        return Err(Some(Miss::Before));
    };
    let span = t1.saturating_sub(t0);
    if span > max_gap {
        return Err(Some(Miss::Gap));
    }
    // t0 < t < t1, so span > 0 and alpha in (0, 1).
    let alpha = (t - t0) as f64 / span as f64;
    Ok(p0.lerp(p1, alpha))
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    fn p(x: f64, y: f64, yaw: f64) -> Planar {
        Planar { x, y, yaw }
    }

    #[test]
    fn chain_map_odom_base_laser() {
        let mut b = Buffer::new(2 * S);
        b.set_static("map", "odom", p(10.0, 0.0, PI / 2.0));
        b.set_static("/base_link", "laser", p(0.5, 0.0, 0.0));
        b.add("odom", "base_link", 0, p(0.0, 0.0, 0.0));
        b.add("odom", "base_link", 2 * S, p(2.0, 0.0, 0.0));
        // At 1 s the base is at (1, 0) in odom, the laser at (1.5, 0); odom
        // is turned a quarter in map: (10, 1.5).
        let found = b.lookup("laser", None, S, true);
        let Lookup::Found(q) = found else {
            panic!("{found:?}")
        };
        assert!((q.x - 10.0).abs() < 1e-12 && (q.y - 1.5).abs() < 1e-12);
        assert!((q.yaw - PI / 2.0).abs() < 1e-12);
        // Stopping at odom.
        let Lookup::Found(q) = b.lookup("laser", Some("odom"), S, true) else {
            panic!()
        };
        assert!((q.x - 1.5).abs() < 1e-12 && q.y.abs() < 1e-12);
        // Not yet known, never known.
        assert!(matches!(
            b.lookup("laser", None, 3 * S, true),
            Lookup::Wait(_)
        ));
        assert!(matches!(
            b.lookup("laser", None, -1, true),
            Lookup::Never(_)
        ));
        let mut mount = Buffer::new(S);
        mount.set_static("base", "laser", p(1.0, 0.0, 0.0));
        assert!(matches!(
            mount.lookup("laser", None, 0, true),
            Lookup::Wait(_)
        ));
        assert_eq!(
            mount.lookup("laser", None, 0, false),
            Lookup::Found(p(1.0, 0.0, 0.0))
        );
        assert!(matches!(
            b.lookup("laser", Some("earth"), S, true),
            Lookup::Wait(NoPose::NotConnected(_))
        ));
    }

    #[test]
    fn exact_stamps_and_identities_keep_every_bit() {
        let mut b = Buffer::new(S);
        let pose = p(
            0.897_060_012_817_382_8,
            -0.180_771_008_133_888_24,
            -0.454_003,
        );
        b.set_static("map", "odom", Planar::IDENTITY);
        b.set_static("base_link", "laser", Planar::IDENTITY);
        b.add("odom", "base_link", 5, pose);
        b.add("odom", "base_link", 9, p(3.0, 3.0, 3.0));
        assert_eq!(b.lookup("laser", None, 5, true), Lookup::Found(pose));
    }

    #[test]
    fn heading_interpolates_the_short_way_and_gaps_are_refused() {
        let mut b = Buffer::new(S);
        b.add("odom", "base", 0, p(0.0, 0.0, 3.0));
        b.add("odom", "base", S, p(0.0, 0.0, -3.0));
        b.add("odom", "base", 5 * S, p(0.0, 0.0, -3.0));
        let Lookup::Found(q) = b.lookup("base", None, S / 2, true) else {
            panic!()
        };
        assert!((reduce_heading(q.yaw) - PI).abs() < 1e-9, "{}", q.yaw);
        assert_eq!(
            b.lookup("base", None, 2 * S, true),
            Lookup::Never(NoPose::GapTooLong("base".into()))
        );
        b.forget_before(5 * S);
        assert!(matches!(
            b.lookup("base", None, 5 * S, true),
            Lookup::Found(_)
        ));
    }

    #[test]
    fn yaw_from_quaternions() {
        let half = 0.3f64;
        let q = Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        };
        let t = Point::default();
        assert!((Planar::from_ros(t, q).unwrap().yaw - 0.6).abs() < 1e-15);
        let zero = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(Planar::from_ros(t, zero), None);
        // A heading beyond pi comes back reduced.
        let q = Quaternion {
            z: 2.0f64.sin(),
            w: 2.0f64.cos(),
            ..q
        };
        let yaw = Planar::from_ros(t, q).unwrap().yaw;
        assert!((yaw - (4.0 - 2.0 * PI)).abs() < 1e-12);
    }
}

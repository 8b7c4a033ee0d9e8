//! The std side of `cpm`: real logs in, standard map files out.
//!
//! The `cpm` crate is `no_std` and knows nothing of files. This crate holds
//! what a desktop needs around it:
//!
//! - [`carmen`]: a streaming reader of CARMEN laser logs (`FLASER`,
//!   `ROBOTLASER1`, `PARAM`), `.gz` opened transparently;
//! - [`sonarlog`]: a small text format for sonar rigs, reader and writer;
//! - [`rosbag`]: a streaming reader of ROS 2 bags (rosbag2 MCAP):
//!   `LaserScan` and `Range` with poses from TF or odometry;
//! - [`mcap_out`]: a map's growth written as an MCAP file ROS 2 tools and
//!   Foxglove open (`OccupancyGrid`, `OccupancyGridUpdate`, `foxglove.Grid`);
//! - [`mapio`]: maps as PNG pictures and as ROS `map_server` PGM + YAML
//!   pairs, written and read back;
//! - [`HeapGrid`]: a `cpm` map of run-time size on the heap, and
//!   [`bounds`]: the map that a log needs, from its poses and beams;
//! - [`noreturn`]: which readings mean "no return", decided from a log's
//!   data; [`jumps`]: poses that jump farther than the robot could travel;
//! - [`replay`]: a whole log mapped with one `cpm` `update_scan` per laser
//!   scan, under [`replay::Settings`] (the library behind the `cpm-replay`
//!   program);
//! - [`baseline`] and [`eval`]: a ray-casting log-odds mapper to compare
//!   against, and the occupied-cell F1 score of a map against a published
//!   picture; [`goal`]: a real log's map scored against its picture and
//!   the baseline (the slack of `docs/REALDATA.md`'s goal), at one
//!   placement per log;
//! - [`compare`]: one map against another cell for cell (what a compact
//!   map keeps of an `f32` one);
//! - [`align`]: the rigid transform between two robots' maps in unknown
//!   frames (branch-and-bound correlative matching), or a typed refusal;
//! - [`sim`]: a simulator of the paper's experiment (worlds, sonar, robots,
//!   the five-robot team and its leader, PNG pictures).
//!
//! Every reader validates each line and reports a bad one as a
//! [`LineError`] carrying its line number; the caller's [`Policy`] decides
//! whether to skip it or stop. Nothing here panics on bad input.
//!
//! Maps are read and written only as occupancy *probabilities* through
//! `cpm`'s public API, never as its internal cell representation.

#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(rust_2018_idioms, trivial_casts, unused_qualifications)]
#![allow(
    clippy::manual_clamp,
    reason = "x.max(lo).min(hi) has no panic path and maps NaN to a bound; f32::clamp asserts lo <= hi and propagates NaN"
)]

pub mod align;
pub mod baseline;
pub mod bounds;
pub mod carmen;
pub mod compare;
pub mod eval;
pub mod goal;
mod heap;
pub mod jumps;
mod lines;
pub mod mapio;
pub mod mcap_out;
pub mod noreturn;
pub mod replay;
pub mod rosbag;
pub mod sim;
pub mod sonarlog;

pub use bounds::{Bounds, BoundsError};
pub use heap::HeapGrid;
pub use lines::{InputBreak, LineError, LineErrorKind, Policy, ReadError, maybe_gz};
pub use mapio::Occupancy;

//! Continuous Probabilistic Mapping for small robots: occupancy grids built
//! from range sensors, and maps of a team of robots fused into one, in
//! `no_std` Rust with no allocator.
//!
//! The method is that of J. Salido Tercero, C. J. J. Paredis and P. K.
//! Khosla, *Continuous Probabilistic Mapping by Autonomous Robots*, in
//! Experimental Robotics VI (ISER 1999), Lecture Notes in Control and
//! Information Sciences 250, Springer, 2000. Equation numbers below are the
//! paper's.
//!
//! **Each cell holds its occupancy probability** (the paper's Table 1: 0
//! free, 0.5 unknown, 1 occupied). A sensor's field of view ([`FieldOfView`]:
//! range `r`, perception angle `alpha`) is turned once into its *Sensor
//! Occupancy Pattern* ([`Pattern`]), `Occup0 = ½(1 − Area(FOV ∩ cell) /
//! Area(cell))` (Eq. 1). Each reading classifies the cells it covers as
//! occupied, free or unknown (Eq. 2, [`classify()`]), takes their occupancy
//! value (Eq. 3, [`occupancy`]), places the pattern at the sensor's pose by
//! nearest-neighbour interpolation at the global cells' centres, and fuses it
//! into the stored probabilities with the iterative Bayes rule (Eq. 5,
//! [`bayes`]), clamped into `[1e-6, 1 − 1e-6]` ([`Clamp`]) so that a changing
//! world can still change the map. Maps of different robots fuse with the
//! same rule (Eq. 6, [`GridViewMut::merge`]; for a team over a network,
//! [`exchange`], [`wire`] and [`link`]). The work per reading is
//! proportional to the cells the sensor covers, never to the map.
//!
//! Everything lives in fixed-size buffers that can be `static`s; every bad
//! input (NaN, a negative range, a pose off the map, a pattern too big for its
//! buffer, mismatched grids, absurd lengths) is a typed [`Error`] that leaves
//! the map bit for bit unchanged. The only dependencies are `libm` and
//! `heapless`.
//!
//! # A sensing cycle
//! The paper's RC-tank robot: 8 Polaroid sonars (2 m, 20°, reliable from
//! 0.5 m) on a 6.4 m × 6.4 m map of 10 cm cells.
//! ```
//! use cpm::{FieldOfView, Geometry, Grid, Pattern, PatternSpec, Pose, Rig};
//!
//! const SONAR: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);
//! const GEOMETRY: Geometry = cpm::geometry!(0.1, 0.0, 0.0); // checked at compile time
//!
//! // Once: the sonar's pattern (Eq. 1), the rig, an unknown map.
//! let pattern: Pattern<{ SONAR.capacity() }> = Pattern::from_spec(&SONAR)?;
//! let rig = Rig::rc_tank(&pattern);
//! let mut map: Grid<64, 64> = Grid::new(GEOMETRY);
//!
//! // Every cycle: the robot's pose and one reading per sonar (metres; 2.0 =
//! // no echo). Sonar 2 looks straight ahead and sees a wall 1.2 m away.
//! let robot = Pose::new(3.2, 3.25, 0.0);
//! let report = map.update_rig(&rig, robot, &[2.0, 2.0, 1.2, 2.0, 2.0, 2.0, 2.0, 2.0])?;
//! assert_eq!(report.no_echo, 7);
//! assert!(map.probability_at(4.65, 3.25).unwrap() > 0.99); // the echo's arc
//! assert!(map.probability_at(4.0, 3.25).unwrap() < 0.01); // free before it
//! assert_eq!(map.probability_at(5.2, 3.25), Some(0.5)); // unknown behind it
//!
//! // Bad input is an error and changes nothing.
//! let before = map.clone();
//! assert!(map.update_rig(&rig, robot, &[f32::NAN; 8]).is_err());
//! assert_eq!(map.cells(), before.cells());
//! # Ok::<(), cpm::Error>(())
//! ```
//!
//! # In a `static`
//! A firmware keeps its map and pattern in `static`s of all-zero bytes
//! (`.bss`: RAM, no flash) and places them at boot; [`Grid::place`] writes
//! 0.5 into every cell.
//! ```
//! use core::cell::RefCell;
//! use cpm::{Clamp, FieldOfView, Grid, Pattern, PatternSpec, Pose, Rig};
//! const SONAR: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);
//! // In firmware, behind a critical-section Mutex:
//! //   static MAP: Mutex<RefCell<Grid<128, 128>>> = Mutex::new(RefCell::new(Grid::unplaced()));
//! let map: RefCell<Grid<128, 128>> = RefCell::new(Grid::unplaced());
//! let sop: RefCell<Pattern<{ SONAR.capacity() }>> = RefCell::new(Pattern::empty());
//! // try_borrow_mut has no panic path (borrow_mut has one).
//! let (Ok(mut map), Ok(mut sop)) = (map.try_borrow_mut(), sop.try_borrow_mut()) else {
//!     return Ok(());
//! };
//! map.place(cpm::geometry!(0.1, 0.0, 0.0), Clamp::PAPER);
//! sop.build_spec(&SONAR)?;
//! let rig = Rig::rc_tank(&*sop);
//! assert!(map.update_rig(&rig, Pose::new(6.4, 6.4, 0.0), &[1.0; 8])?.updated > 0);
//! # Ok::<(), cpm::Error>(())
//! ```
//!
//! # The paper's model, module by module
//! | paper | here |
//! |---|---|
//! | field of view (§3.1) | [`fov`]: [`FieldOfView`], [`BelowMinRange`], [`NoEcho`] |
//! | Eq. 1, the SOP | [`area`] (exact sector ∩ square), [`pattern`] |
//! | Eq. 2, Eq. 3 | [`classify`](mod@classify): [`classify()`], [`occupancy`], [`Measurement`], [`Reading`] |
//! | Eq. 4, 5 and the clamp | [`bayes`]: [`Clamp`] |
//! | the grid, global placement | [`grid`], [`update`], [`pose`] |
//! | a robot's sensors, a laser scan | [`rig`], [`scan`] |
//! | Eq. 6 | [`merge`]; across frames and cell sizes, [`transform`] |
//! | the team | [`exchange`], [`wire`] (bytes), [`link`] (a lossy link) |
//! | map quality, ROS export | [`quality`], [`ros`] |
//!
//! Choices where the paper is silent or ambiguous are documented next to
//! their code and tested; the repository's `docs/MODEL.md` lists them, and
//! its `docs/` the measurements (placement error, cost, memory, firmware
//! sizes, real laser logs).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(rust_2018_idioms, trivial_casts, unused_qualifications)]
#![allow(
    clippy::manual_clamp,
    reason = "x.max(lo).min(hi) has no panic path and maps NaN to a bound; f32::clamp asserts lo <= hi and propagates NaN"
)]

pub mod area;
pub mod bayes;
pub mod cell;
pub mod classify;
pub mod error;
#[cfg(feature = "p8-quantised")]
mod evidence_tables;
pub mod exchange;
pub mod fov;
pub mod grid;
pub mod link;
pub mod merge;
pub mod pattern;
pub mod pose;
pub mod quality;
pub mod query;
pub mod rig;
#[cfg(feature = "rolling")]
pub mod roam;
#[cfg(feature = "rolling")]
pub mod rolling;
pub mod ros;
pub mod scan;
#[cfg(feature = "serde")]
mod serialize;
pub mod transform;
pub mod update;
pub mod wire;

pub use bayes::{Clamp, PAPER_LOWER, PAPER_UPPER, bayes_update};
pub use cell::{Cell, P8, P16};
pub use classify::{Class, Measurement, Reading, classify, occupancy};
pub use error::{Error, Fault};
pub use fov::{BelowMinRange, FieldOfView, MAX_RANGE, NoEcho};
pub use grid::{
    AsGrid, AsGridMut, Counts, Geometry, Grid, GridView, GridViewMut, MAX_CELL_SIZE,
    MAX_COORDINATE_CELLS, MAX_DIMENSION, MIN_CELL_SIZE,
};
pub use pattern::{
    AsPattern, FRACTION_EPSILON, MAX_OVERSAMPLE, Pattern, PatternSlice, PatternSpec, occup0,
    pattern_capacity,
};
pub use pose::Pose;
pub use rig::{RC_TANK_MOUNTS, Rig, RigUpdate};
#[cfg(feature = "rolling")]
pub use rolling::{MAX_ROLLING_DIMENSION, RollingGrid};
pub use scan::{CellSlot, OnePassScratch, ScanFusion, ScanUpdate};
pub use transform::Resampled;
pub use update::{Outcome, Update};

// The README's code blocks are doctests too, so they cannot rot; the README
// itself is written for a repository page, not as the crate's docs.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// A [`Geometry`] checked at compile time: `geometry!(cell_size, origin_x,
/// origin_y)` is a constant expression, and invalid numbers fail the build
/// instead of the robot.
///
/// ```
/// const G: cpm::Geometry = cpm::geometry!(0.1, -3.2, -3.2);
/// assert_eq!(G.origin_x(), -3.2);
/// ```
///
/// ```compile_fail
/// const BAD: cpm::Geometry = cpm::geometry!(0.0, 0.0, 0.0);
/// ```
#[macro_export]
macro_rules! geometry {
    ($cell_size:expr, $origin_x:expr, $origin_y:expr $(,)?) => {
        const {
            match $crate::Geometry::new($cell_size, $origin_x, $origin_y) {
                Ok(g) => g,
                Err(_) => panic!("invalid cpm::Geometry (see Geometry::new for the bounds)"),
            }
        }
    };
}

/// A [`FieldOfView`] checked at compile time: `field_of_view!(max_range,
/// angle_rad, min_range)`, optionally followed by `; no_echo = <NoEcho>`
/// ([`FieldOfView::with_no_echo`]) and `no_return_at = <metres>`
/// ([`FieldOfView::with_no_return_at`]), in that order, each optional.
///
/// ```
/// use cpm::NoEcho;
/// const BEAM: cpm::FieldOfView = cpm::field_of_view!(10.0, 1.0f32.to_radians(), 0.05);
/// assert_eq!(BEAM.max_range(), 10.0);
/// // A laser that reports "no return" as 81.9 m, mapped to 30 m.
/// const LASER: cpm::FieldOfView = cpm::field_of_view!(30.0, 0.5f32.to_radians(), 0.05;
///     no_echo = NoEcho::Ignore, no_return_at = 81.9);
/// assert_eq!((LASER.no_echo(), LASER.no_return_at()), (NoEcho::Ignore, 81.9));
/// const SONAR: cpm::FieldOfView = cpm::field_of_view!(2.0, 0.35, 0.5; no_echo = NoEcho::FreeUpTo(1.0));
/// assert_eq!(SONAR.no_return_at(), 2.0);
/// ```
///
/// ```compile_fail
/// const BAD: cpm::FieldOfView = cpm::field_of_view!(-1.0, 0.3, 0.0);
/// ```
///
/// ```compile_fail
/// use cpm::NoEcho;
/// const BAD: cpm::FieldOfView = cpm::field_of_view!(2.0, 0.3, 0.0; no_echo = NoEcho::FreeUpTo(-1.0));
/// ```
#[macro_export]
macro_rules! field_of_view {
    ($max_range:expr, $angle:expr, $min_range:expr $(,)?) => {
        const {
            match $crate::FieldOfView::new($max_range, $angle, $min_range) {
                Ok(f) => f,
                Err(_) => panic!("invalid cpm::FieldOfView (see FieldOfView::new for the bounds)"),
            }
        }
    };
    ($max_range:expr, $angle:expr, $min_range:expr;
        $(no_echo = $no_echo:expr)? $(, no_return_at = $at:expr)? $(,)?) => {
        const {
            let f = $crate::field_of_view!($max_range, $angle, $min_range);
            $(
                let f = match f.with_no_echo($no_echo) {
                    Ok(f) => f,
                    Err(_) => panic!("invalid cpm::NoEcho (see FieldOfView::with_no_echo)"),
                };
            )?
            $(
                let f = match f.with_no_return_at($at) {
                    Ok(f) => f,
                    Err(_) => panic!("invalid cpm::FieldOfView no-return reading (see FieldOfView::with_no_return_at)"),
                };
            )?
            f
        }
    };
}

// The sizes the documentation quotes for 32-bit targets (Cortex-M), checked
// by the thumb builds in CI.
#[cfg(target_pointer_width = "32")]
const _: () = {
    use core::mem::size_of;
    assert!(size_of::<Grid<64, 64>>() == 4 * 64 * 64 + 20);
    assert!(size_of::<Pattern<84>>() == 4 * 84 + 80);
    assert!(size_of::<Rig<'static, 8>>() == 32 * 8 + 4);
    assert!(size_of::<Error>() == 12);
};

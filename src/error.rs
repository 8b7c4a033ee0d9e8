//! The one error type of the crate.
//!
//! Every fallible call validates all of its input before it touches a cell, so
//! an `Err` always means the map is bit-for-bit as it was before the call.

use core::fmt;

/// Why a call was refused. The map, pattern or rig it was called on is
/// unchanged.
///
/// An error of one sensor of a rig or one beam of a scan says which:
/// [`Error::Sensor`] and [`Error::Beam`] carry the index and the
/// [`Fault`]; [`Error::cause`] gives the plain variant (`Error::NonFinite`,
/// ...) whatever the context, [`Error::index`] the index.
///
/// Size: 12 bytes on 32-bit targets (a tag and two `usize` payloads; checked
/// at compile time by the thumb builds), 24 on 64-bit hosts. It is `Copy`.
///
/// # Examples
/// ```
/// use cpm::{Error, Fault, FieldOfView, Geometry, Grid, Pattern, Pose};
/// let beam = FieldOfView::new(5.0, 1f32.to_radians(), 0.0)?;
/// let p: Pattern<512> = Pattern::new(&beam, 0.1, 1)?;
/// let mut map: Grid<64, 64> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
/// let e = map.update_scan(&p, Pose::new(3.2, 3.2, 0.0), 0.0, 0.01, &[2.0, -1.0, 2.0]);
/// assert_eq!(e, Err(Error::Beam { index: 1, fault: Fault::NegativeRange }));
/// let e = e.unwrap_err();
/// assert_eq!((e.cause(), e.index()), (Error::NegativeRange, Some(1)));
/// assert_eq!(e.to_string(), "beam 1 of the scan: a range reading is negative");
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Error {
    /// A number that must be finite was NaN or infinite (a reading, a pose, a
    /// length, an angle or a probability).
    NonFinite,
    /// A range reading was negative.
    NegativeRange,
    /// A length that must be positive (cell size, maximum range) was zero or
    /// negative.
    NonPositiveLength,
    /// The perception angle `alpha` is not in `(0, π]`.
    InvalidAngle,
    /// The minimum range is negative or not below the maximum range.
    InvalidMinRange,
    /// The pattern's oversampling factor is not in `1..=MAX_OVERSAMPLE`.
    InvalidOversample,
    /// A pattern does not fit its fixed-capacity buffer.
    CapacityTooSmall {
        /// Entries the pattern needs.
        needed: usize,
        /// Entries the buffer holds.
        capacity: usize,
    },
    /// Two cell sizes differ where they must match: a pattern's and the
    /// grid's it is applied to (or the pattern is
    /// [empty](crate::Pattern::empty)), or a window's and the map's it is
    /// merged into ([`crate::GridViewMut::merge_window`]). A grid not placed
    /// yet is [`Error::NotPlaced`]; two whole grids that differ are
    /// [`Error::GeometryMismatch`].
    CellSizeMismatch,
    /// The pose puts the sensor (for a single reading) or the robot (for a
    /// rig) outside the map.
    PoseOffMap,
    /// Two grids differ in width, height, cell size or origin, or one of
    /// them is not placed yet.
    GeometryMismatch,
    /// The grid is not placed in the world yet ([`crate::Grid::unplaced`]):
    /// [`crate::Grid::place`] it before updating it.
    NotPlaced,
    /// Sensor `index` of a rig was refused: its reading, or its pattern
    /// (which does not match the grid). The whole cycle is refused.
    Sensor {
        /// The sensor's index in the rig (the order of `Rig::add`).
        index: usize,
        /// What was wrong with it.
        fault: Fault,
    },
    /// Beam `index` of a scan (counted from 0, the beam at `start`) has a
    /// bad reading. The whole scan is refused.
    Beam {
        /// The beam's index in the readings.
        index: usize,
        /// What was wrong with its reading.
        fault: Fault,
    },
    /// A merge offset puts part of the window outside the map.
    WindowOffMap,
    /// A buffer's length does not match the grid's width × height, or a
    /// dimension is zero or above [`crate::MAX_DIMENSION`].
    InvalidDimensions,
    /// The number of readings differs from the number of sensors on the rig.
    ReadingCountMismatch {
        /// Sensors on the rig.
        expected: usize,
        /// Readings given.
        got: usize,
    },
    /// The rig already holds as many sensors as its capacity.
    RigFull,
    /// A probability is outside `[0, 1]`, or clamp bounds or thresholds are
    /// not ordered as documented.
    InvalidProbability,
    /// A length is outside the range the crate documents for it: a cell size
    /// outside `MIN_CELL_SIZE..=MAX_CELL_SIZE`, a maximum range above
    /// `MAX_RANGE`, or a mount farther than `MAX_RANGE` from its robot.
    LengthOutOfRange,
    /// A coordinate (a map's origin or far corner, a pose) lies farther than
    /// `MAX_COORDINATE_CELLS` cells from zero, where f32 can no longer place
    /// a point to 1/128 of a cell.
    CoordinateOutOfRange,
    /// The map's cell type cannot hold its clamp: a compact cell
    /// ([`crate::P8`], [`crate::P16`]) under bounds too close to 0.5 for its
    /// codes to be told apart in `f32` (see [`crate::Cell::represents`]).
    UnrepresentableClamp,
    /// A global cell index lies outside a rolling map's window
    /// ([`crate::RollingGrid::page_in`]).
    CellOffWindow,
    /// A single-pass scan ([`crate::ScanFusion::OncePerCell`]) covers more
    /// distinct map cells than its scratch's list holds (`capacity`
    /// [`crate::CellSlot`]s). Nothing was fused: give a longer list.
    ScanScratchFull {
        /// Distinct cells the scratch holds.
        capacity: usize,
    },
}

/// What was wrong with one sensor of a rig or one beam of a scan
/// ([`Error::Sensor`], [`Error::Beam`]). 4 bytes (`repr(u32)`): with a
/// one-byte `Fault` the layout of [`Error`] changed and the Cortex-M0
/// footprint firmware's update + rig + merge grew by 624 bytes of flash
/// (`bash .ci/firmware`'s footprint build); at 4 bytes it grows by 28.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
#[repr(u32)]
pub enum Fault {
    /// The reading is NaN or infinite ([`Error::NonFinite`]).
    NonFinite,
    /// The reading is negative ([`Error::NegativeRange`]).
    NegativeRange,
    /// The sensor's pattern does not match the grid
    /// ([`Error::CellSizeMismatch`]).
    CellSizeMismatch,
}

impl Fault {
    /// The plain error of this fault.
    pub const fn error(self) -> Error {
        match self {
            Fault::NonFinite => Error::NonFinite,
            Fault::NegativeRange => Error::NegativeRange,
            Fault::CellSizeMismatch => Error::CellSizeMismatch,
        }
    }

    /// The fault of a plain error, if it is one a sensor or beam can have.
    const fn of(e: Error) -> Option<Fault> {
        match e {
            Error::NonFinite => Some(Fault::NonFinite),
            Error::NegativeRange => Some(Fault::NegativeRange),
            Error::CellSizeMismatch => Some(Fault::CellSizeMismatch),
            _ => None,
        }
    }
}

impl Error {
    /// The plain error without its sensor or beam: `Error::NonFinite` for
    /// `Error::Sensor { fault: Fault::NonFinite, .. }`, the error itself
    /// for every other variant.
    pub const fn cause(self) -> Error {
        match self {
            Error::Sensor { fault, .. } | Error::Beam { fault, .. } => fault.error(),
            e => e,
        }
    }

    /// The index of the sensor or beam the error is about, if any.
    pub const fn index(self) -> Option<usize> {
        match self {
            Error::Sensor { index, .. } | Error::Beam { index, .. } => Some(index),
            _ => None,
        }
    }

    /// `e` as the error of sensor `index` of a rig (unchanged if it is not
    /// a fault a sensor can have).
    pub(crate) const fn at_sensor(index: usize, e: Error) -> Error {
        match Fault::of(e) {
            Some(fault) => Error::Sensor { index, fault },
            None => e,
        }
    }

    /// `e` as the error of beam `index` of a scan.
    pub(crate) const fn at_beam(index: usize, e: Error) -> Error {
        match Fault::of(e) {
            Some(fault) => Error::Beam { index, fault },
            None => e,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite => f.write_str("a number is NaN or infinite"),
            Error::NegativeRange => f.write_str("a range reading is negative"),
            Error::NonPositiveLength => f.write_str("a length is zero or negative"),
            Error::InvalidAngle => f.write_str("the perception angle is not in (0, pi]"),
            Error::InvalidMinRange => {
                f.write_str("the minimum range is negative or not below the maximum range")
            }
            Error::InvalidOversample => f.write_str("the oversampling factor is out of range"),
            Error::CapacityTooSmall { needed, capacity } => write!(
                f,
                "the pattern needs {needed} entries but its buffer holds {capacity}"
            ),
            Error::CellSizeMismatch => f.write_str(
                "the cell sizes differ (a pattern's and the grid's, or a window's and the map's), or the pattern is empty",
            ),
            Error::PoseOffMap => f.write_str("the pose is outside the map"),
            Error::GeometryMismatch => {
                f.write_str("the grids differ in size, cell size or origin, or one is not placed")
            }
            Error::NotPlaced => f.write_str("the grid is not placed yet (Grid::place it first)"),
            Error::Sensor { index, fault } => {
                write!(f, "sensor {index} of the rig: {}", fault.error())
            }
            Error::Beam { index, fault } => {
                write!(f, "beam {index} of the scan: {}", fault.error())
            }
            Error::WindowOffMap => f.write_str("the window does not fit inside the map"),
            Error::InvalidDimensions => {
                f.write_str("the grid dimensions or buffer length are invalid")
            }
            Error::ReadingCountMismatch { expected, got } => {
                write!(
                    f,
                    "the rig has {expected} sensors but {got} readings were given"
                )
            }
            Error::RigFull => f.write_str("the rig is full"),
            Error::InvalidProbability => {
                f.write_str("a probability, bound or threshold is out of range")
            }
            Error::LengthOutOfRange => {
                f.write_str("a cell size, range or mount offset is outside the supported range")
            }
            Error::CoordinateOutOfRange => {
                f.write_str("a coordinate is too far from zero for f32 to place cells accurately")
            }
            Error::UnrepresentableClamp => {
                f.write_str("the clamp bounds are too close to 0.5 for the map's cell type")
            }
            Error::ScanScratchFull { capacity } => write!(
                f,
                "the scan covers more distinct cells than its one-pass scratch holds ({capacity})"
            ),
            Error::CellOffWindow => {
                f.write_str("a global cell is outside the rolling map's window")
            }
        }
    }
}

impl core::error::Error for Error {}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::string::ToString;

    #[test]
    fn display_names_the_numbers() {
        let e = Error::CapacityTooSmall {
            needed: 10,
            capacity: 4,
        };
        assert_eq!(
            e.to_string(),
            "the pattern needs 10 entries but its buffer holds 4"
        );
        let e = Error::ReadingCountMismatch {
            expected: 8,
            got: 7,
        };
        assert!(e.to_string().contains('8') && e.to_string().contains('7'));
        let e = Error::Sensor {
            index: 3,
            fault: Fault::NonFinite,
        };
        assert_eq!(
            e.to_string(),
            "sensor 3 of the rig: a number is NaN or infinite"
        );
        assert_eq!((e.cause(), e.index()), (Error::NonFinite, Some(3)));
        assert_eq!(Error::NotPlaced.cause(), Error::NotPlaced);
        assert_eq!(Error::NotPlaced.index(), None);
        // Only sensor faults take a context.
        assert_eq!(Error::at_sensor(2, Error::PoseOffMap), Error::PoseOffMap);
        assert_eq!(
            Error::at_beam(5, Error::CellSizeMismatch),
            Error::Beam {
                index: 5,
                fault: Fault::CellSizeMismatch
            }
        );
        assert!(size_of::<Fault>() == 4);
    }
}

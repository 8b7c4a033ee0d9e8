//! The one error type of the crate.
//!
//! Every fallible call validates all of its input before it touches a cell, so
//! an `Err` always means the map is bit-for-bit as it was before the call.

use core::fmt;

/// Why a call was refused. The map, pattern or rig it was called on is
/// unchanged.
///
/// Size: 12 bytes (two `usize` payloads on 32-bit targets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// A pattern was built for a different cell size than the grid's.
    CellSizeMismatch,
    /// The pose puts the sensor (for a single reading) or the robot (for a
    /// rig) outside the map.
    PoseOffMap,
    /// Two grids differ in width, height, cell size or origin.
    GeometryMismatch,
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
    /// A global cell index lies outside a rolling map's window
    /// ([`crate::RollingGrid::page_in`]).
    CellOffWindow,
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
            Error::CellSizeMismatch => {
                f.write_str("the pattern was built for another cell size than the grid's")
            }
            Error::PoseOffMap => f.write_str("the pose is outside the map"),
            Error::GeometryMismatch => f.write_str("the grids differ in size, cell size or origin"),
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
    }
}

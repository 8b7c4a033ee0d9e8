//! The status codes every function returns: `CPM_OK` (0) or a negative
//! code that says what was wrong. On any error nothing was changed: no
//! cell, handle or output was written (outputs are written only on
//! `CPM_OK`; the one exception is the `sensor` output of
//! `cpm_map_update_rig_sensor`, written on every return to say which
//! sensor of the rig an error is about).

use cpm::Error;
use cpm::link::LinkError;
use cpm::wire::{DecodeError, EncodeError};

/// Success.
pub const CPM_OK: i32 = 0;

/// A pointer argument that must not be NULL was NULL.
pub const CPM_E_NULL: i32 = -1;
/// A pointer is not aligned for its type (a cell buffer of `float` at an
/// address that is not a multiple of 4, a handle not aligned as its
/// struct).
pub const CPM_E_MISALIGNED: i32 = -2;
/// A buffer's size is wrong: a cell buffer whose byte count is not
/// `width * height * cell bytes`, a pattern buffer shorter than the
/// pattern, a readings array of another length than the rig's sensors, a
/// packet buffer too short for what must be written.
pub const CPM_E_SIZE: i32 = -3;
/// A handle was not initialised by its `_place`/`_build`/`_restore`/`_init`
/// function (a zeroed `static`), is a handle of another kind, or was copied
/// or moved after it was initialised (handles must stay where they were
/// initialised).
pub const CPM_E_HANDLE: i32 = -4;
/// An unknown cell type, or a map of a cell type this call does not take
/// (the link endpoints take `float` maps only).
pub const CPM_E_CELL_TYPE: i32 = -5;
/// Two arguments that must be distinct share memory: the same map handle
/// twice, or two maps over overlapping cells.
pub const CPM_E_ALIASED: i32 = -6;
/// A cell index or world point is outside the map.
pub const CPM_E_OFF_MAP: i32 = -7;
/// An integer argument is out of its documented range (a dimension above
/// `u32` or a policy code that does not exist).
pub const CPM_E_ARGUMENT: i32 = -8;

/// `cpm::Error::NonFinite`: a number that must be finite was NaN or
/// infinite (a reading, a pose, a length, an angle, a probability).
pub const CPM_E_NON_FINITE: i32 = -10;
/// `cpm::Error::NegativeRange`: a range reading was negative.
pub const CPM_E_NEGATIVE_RANGE: i32 = -11;
/// `cpm::Error::NonPositiveLength`: a cell size, maximum range or
/// free-up-to range was zero or negative.
pub const CPM_E_NON_POSITIVE_LENGTH: i32 = -12;
/// `cpm::Error::InvalidAngle`: the perception angle is not in `(0, pi]`.
pub const CPM_E_INVALID_ANGLE: i32 = -13;
/// `cpm::Error::InvalidMinRange`: the minimum range is negative or not
/// below the maximum range (or a no-return range below the maximum range).
pub const CPM_E_INVALID_MIN_RANGE: i32 = -14;
/// `cpm::Error::InvalidOversample`: the oversampling factor is not in
/// `1..=cpm::MAX_OVERSAMPLE`.
pub const CPM_E_INVALID_OVERSAMPLE: i32 = -15;
/// `cpm::Error::CapacityTooSmall`: the pattern buffer holds fewer entries
/// than the pattern needs (`cpm_pattern_capacity`).
pub const CPM_E_CAPACITY_TOO_SMALL: i32 = -16;
/// `cpm::Error::CellSizeMismatch`: the pattern was built for another cell
/// size than the map's.
pub const CPM_E_CELL_SIZE_MISMATCH: i32 = -17;
/// `cpm::Error::PoseOffMap`: the sensor (single reading) or the robot (rig)
/// is outside the map.
pub const CPM_E_POSE_OFF_MAP: i32 = -18;
/// `cpm::Error::GeometryMismatch`: two maps differ in width, height, cell
/// size or origin (merge, link), or a map does not fit a link endpoint.
pub const CPM_E_GEOMETRY_MISMATCH: i32 = -19;
/// `cpm::Error::WindowOffMap`: a merge offset puts part of the window
/// outside the map.
pub const CPM_E_WINDOW_OFF_MAP: i32 = -20;
/// `cpm::Error::InvalidDimensions`: a width or height is zero or above
/// `CPM_MAX_DIMENSION`, or a cell index is outside the map.
pub const CPM_E_INVALID_DIMENSIONS: i32 = -21;
/// `cpm::Error::ReadingCountMismatch`: the number of readings differs from
/// the rig's sensors.
pub const CPM_E_READING_COUNT: i32 = -22;
/// `cpm::Error::RigFull`: the rig holds `CPM_RIG_MAX_SENSORS` sensors.
pub const CPM_E_RIG_FULL: i32 = -23;
/// `cpm::Error::InvalidProbability`: a probability is outside `[0, 1]`, or
/// clamp bounds or thresholds are not ordered as documented.
pub const CPM_E_INVALID_PROBABILITY: i32 = -24;
/// `cpm::Error::LengthOutOfRange`: a cell size outside
/// `[CPM_MIN_CELL_SIZE, CPM_MAX_CELL_SIZE]`, a range above `CPM_MAX_RANGE`
/// or a mount farther than that from the robot.
pub const CPM_E_LENGTH_OUT_OF_RANGE: i32 = -25;
/// `cpm::Error::CoordinateOutOfRange`: a map corner or pose too far from
/// zero for `float` to place cells to 1/128 of a cell.
pub const CPM_E_COORDINATE_OUT_OF_RANGE: i32 = -26;
/// `cpm::Error::UnrepresentableClamp`: a compact cell type (`uint16_t`,
/// `uint8_t`) cannot hold the map's clamp: `lower`/`upper` so close to 0.5
/// that its codes cannot be told apart in `float` (`cpm_map_place` with
/// `CPM_CELL_P8` or `CPM_CELL_P16`; the paper's bounds always fit).
pub const CPM_E_UNREPRESENTABLE_CLAMP: i32 = -27;
/// `cpm::Error::CellOffWindow`: a global cell index outside a rolling map's
/// window. No function of this C API has a rolling map yet; the code is
/// named so that one that does keeps it.
pub const CPM_E_CELL_OFF_WINDOW: i32 = -28;
/// A `cpm::Error` this version of the C API does not know by name (a newer
/// core).
pub const CPM_E_OTHER: i32 = -29;
/// `cpm::Error::NotPlaced`: an update of a map not placed in the world yet.
/// Maps of this C API are placed by `cpm_map_place` before any update, so a
/// caller sees `CPM_E_HANDLE` for an unplaced handle instead; the code is
/// kept apart from `CPM_E_CELL_SIZE_MISMATCH` (a pattern built for another
/// cell size) so that "not placed" is never mistaken for it.
pub const CPM_E_NOT_PLACED: i32 = -30;

/// `cpm::wire::EncodeError::NotIncreasing`: the changes are not in strictly
/// increasing index order.
pub const CPM_E_ENCODE_NOT_INCREASING: i32 = -31;
/// `cpm::wire::EncodeError::ValueOutOfRange`: a change's value is not in
/// `(0, 1)`. (`EncodeError::BufferTooSmall` is `CPM_E_SIZE`.)
pub const CPM_E_ENCODE_VALUE: i32 = -32;

/// `cpm::wire::DecodeError::TooShort`: fewer than 13 bytes.
pub const CPM_E_DECODE_TOO_SHORT: i32 = -40;
/// `DecodeError::ChecksumMismatch`: the CRC-32 does not match (damaged,
/// cut or padded on the way).
pub const CPM_E_DECODE_CHECKSUM: i32 = -41;
/// `DecodeError::UnknownVersion`: a format version this code does not read.
pub const CPM_E_DECODE_VERSION: i32 = -42;
/// `DecodeError::UnknownKind`: a packet kind this version does not define.
pub const CPM_E_DECODE_KIND: i32 = -43;
/// `DecodeError::FingerprintMismatch`: the packet names another map.
pub const CPM_E_DECODE_FINGERPRINT: i32 = -44;
/// `DecodeError::Truncated`: the body ends inside a field.
pub const CPM_E_DECODE_TRUNCATED: i32 = -45;
/// `DecodeError::TrailingBytes`: an ack or resync longer than 17 bytes.
pub const CPM_E_DECODE_TRAILING: i32 = -46;
/// `DecodeError::MalformedVarint`: a cell index is not a canonical varint.
pub const CPM_E_DECODE_VARINT: i32 = -47;
/// `DecodeError::IndexOffMap`: a cell index is outside the map.
pub const CPM_E_DECODE_INDEX: i32 = -48;
/// `DecodeError::NotIncreasing`: a cell index is not above the previous.
pub const CPM_E_DECODE_NOT_INCREASING: i32 = -49;
/// `DecodeError::ValueOutOfRange`: a cell value is not in `(0, 1)`.
pub const CPM_E_DECODE_VALUE: i32 = -50;
/// A `DecodeError` this version of the C API does not know by name.
pub const CPM_E_DECODE_OTHER: i32 = -59;

/// `cpm::link::LinkError::OtherRobot`: the packet is from or for another
/// robot. (`LinkError::Grid(e)` is the code of `e`,
/// `LinkError::BufferTooSmall` is `CPM_E_SIZE`.)
pub const CPM_E_LINK_OTHER_ROBOT: i32 = -61;
/// `LinkError::OtherMap`: the packet names another map.
pub const CPM_E_LINK_OTHER_MAP: i32 = -62;
/// `LinkError::WrongKind`: an ack or resync given to a leader, or an update
/// given to a robot.
pub const CPM_E_LINK_WRONG_KIND: i32 = -63;
/// `LinkError::TooManyChanges`: the update carries more cells than the
/// `changed` buffer holds.
pub const CPM_E_LINK_TOO_MANY_CHANGES: i32 = -64;
/// A `LinkError` this version of the C API does not know by name.
pub const CPM_E_LINK_OTHER: i32 = -69;

/// The code of a core error.
pub(crate) fn of_error(e: Error) -> i32 {
    // A rig's sensor or a scan's beam error is coded by its cause; the
    // sensor's index reaches C through `cpm_map_update_rig_sensor`.
    match e.cause() {
        Error::NonFinite => CPM_E_NON_FINITE,
        Error::NegativeRange => CPM_E_NEGATIVE_RANGE,
        Error::NonPositiveLength => CPM_E_NON_POSITIVE_LENGTH,
        Error::InvalidAngle => CPM_E_INVALID_ANGLE,
        Error::InvalidMinRange => CPM_E_INVALID_MIN_RANGE,
        Error::InvalidOversample => CPM_E_INVALID_OVERSAMPLE,
        Error::CapacityTooSmall { .. } => CPM_E_CAPACITY_TOO_SMALL,
        Error::CellSizeMismatch => CPM_E_CELL_SIZE_MISMATCH,
        Error::PoseOffMap => CPM_E_POSE_OFF_MAP,
        Error::GeometryMismatch => CPM_E_GEOMETRY_MISMATCH,
        Error::WindowOffMap => CPM_E_WINDOW_OFF_MAP,
        Error::InvalidDimensions => CPM_E_INVALID_DIMENSIONS,
        Error::ReadingCountMismatch { .. } => CPM_E_READING_COUNT,
        Error::RigFull => CPM_E_RIG_FULL,
        Error::InvalidProbability => CPM_E_INVALID_PROBABILITY,
        Error::LengthOutOfRange => CPM_E_LENGTH_OUT_OF_RANGE,
        Error::CoordinateOutOfRange => CPM_E_COORDINATE_OUT_OF_RANGE,
        Error::UnrepresentableClamp => CPM_E_UNREPRESENTABLE_CLAMP,
        Error::CellOffWindow => CPM_E_CELL_OFF_WINDOW,
        Error::NotPlaced => CPM_E_NOT_PLACED,
        _ => CPM_E_OTHER,
    }
}

/// The code of an encoding error.
pub(crate) fn of_encode(e: EncodeError) -> i32 {
    match e {
        EncodeError::BufferTooSmall { .. } => CPM_E_SIZE,
        EncodeError::NotIncreasing { .. } => CPM_E_ENCODE_NOT_INCREASING,
        EncodeError::ValueOutOfRange { .. } => CPM_E_ENCODE_VALUE,
        _ => CPM_E_OTHER,
    }
}

/// The code of a decoding error.
pub(crate) fn of_decode(e: DecodeError) -> i32 {
    match e {
        DecodeError::TooShort => CPM_E_DECODE_TOO_SHORT,
        DecodeError::ChecksumMismatch => CPM_E_DECODE_CHECKSUM,
        DecodeError::UnknownVersion(_) => CPM_E_DECODE_VERSION,
        DecodeError::UnknownKind(_) => CPM_E_DECODE_KIND,
        DecodeError::FingerprintMismatch => CPM_E_DECODE_FINGERPRINT,
        DecodeError::Truncated => CPM_E_DECODE_TRUNCATED,
        DecodeError::TrailingBytes => CPM_E_DECODE_TRAILING,
        DecodeError::MalformedVarint => CPM_E_DECODE_VARINT,
        DecodeError::IndexOffMap => CPM_E_DECODE_INDEX,
        DecodeError::NotIncreasing => CPM_E_DECODE_NOT_INCREASING,
        DecodeError::ValueOutOfRange => CPM_E_DECODE_VALUE,
        _ => CPM_E_DECODE_OTHER,
    }
}

/// The code of a link error.
pub(crate) fn of_link(e: LinkError) -> i32 {
    match e {
        LinkError::Grid(e) => of_error(e),
        LinkError::BufferTooSmall { .. } => CPM_E_SIZE,
        LinkError::OtherRobot => CPM_E_LINK_OTHER_ROBOT,
        LinkError::OtherMap => CPM_E_LINK_OTHER_MAP,
        LinkError::WrongKind => CPM_E_LINK_WRONG_KIND,
        LinkError::TooManyChanges { .. } => CPM_E_LINK_TOO_MANY_CHANGES,
        _ => CPM_E_LINK_OTHER,
    }
}

/// The name of a status code, as a NUL-terminated string (`"CPM_OK"`,
/// `"CPM_E_POSE_OFF_MAP"`, `"unknown"` for a code not listed).
pub(crate) fn name(code: i32) -> &'static [u8] {
    match code {
        CPM_OK => b"CPM_OK\0",
        CPM_E_NULL => b"CPM_E_NULL\0",
        CPM_E_MISALIGNED => b"CPM_E_MISALIGNED\0",
        CPM_E_SIZE => b"CPM_E_SIZE\0",
        CPM_E_HANDLE => b"CPM_E_HANDLE\0",
        CPM_E_CELL_TYPE => b"CPM_E_CELL_TYPE\0",
        CPM_E_ALIASED => b"CPM_E_ALIASED\0",
        CPM_E_OFF_MAP => b"CPM_E_OFF_MAP\0",
        CPM_E_ARGUMENT => b"CPM_E_ARGUMENT\0",
        CPM_E_NON_FINITE => b"CPM_E_NON_FINITE\0",
        CPM_E_NEGATIVE_RANGE => b"CPM_E_NEGATIVE_RANGE\0",
        CPM_E_NON_POSITIVE_LENGTH => b"CPM_E_NON_POSITIVE_LENGTH\0",
        CPM_E_INVALID_ANGLE => b"CPM_E_INVALID_ANGLE\0",
        CPM_E_INVALID_MIN_RANGE => b"CPM_E_INVALID_MIN_RANGE\0",
        CPM_E_INVALID_OVERSAMPLE => b"CPM_E_INVALID_OVERSAMPLE\0",
        CPM_E_CAPACITY_TOO_SMALL => b"CPM_E_CAPACITY_TOO_SMALL\0",
        CPM_E_CELL_SIZE_MISMATCH => b"CPM_E_CELL_SIZE_MISMATCH\0",
        CPM_E_POSE_OFF_MAP => b"CPM_E_POSE_OFF_MAP\0",
        CPM_E_GEOMETRY_MISMATCH => b"CPM_E_GEOMETRY_MISMATCH\0",
        CPM_E_WINDOW_OFF_MAP => b"CPM_E_WINDOW_OFF_MAP\0",
        CPM_E_INVALID_DIMENSIONS => b"CPM_E_INVALID_DIMENSIONS\0",
        CPM_E_READING_COUNT => b"CPM_E_READING_COUNT\0",
        CPM_E_RIG_FULL => b"CPM_E_RIG_FULL\0",
        CPM_E_INVALID_PROBABILITY => b"CPM_E_INVALID_PROBABILITY\0",
        CPM_E_LENGTH_OUT_OF_RANGE => b"CPM_E_LENGTH_OUT_OF_RANGE\0",
        CPM_E_COORDINATE_OUT_OF_RANGE => b"CPM_E_COORDINATE_OUT_OF_RANGE\0",
        CPM_E_UNREPRESENTABLE_CLAMP => b"CPM_E_UNREPRESENTABLE_CLAMP\0",
        CPM_E_CELL_OFF_WINDOW => b"CPM_E_CELL_OFF_WINDOW\0",
        CPM_E_OTHER => b"CPM_E_OTHER\0",
        CPM_E_NOT_PLACED => b"CPM_E_NOT_PLACED\0",
        CPM_E_ENCODE_NOT_INCREASING => b"CPM_E_ENCODE_NOT_INCREASING\0",
        CPM_E_ENCODE_VALUE => b"CPM_E_ENCODE_VALUE\0",
        CPM_E_DECODE_TOO_SHORT => b"CPM_E_DECODE_TOO_SHORT\0",
        CPM_E_DECODE_CHECKSUM => b"CPM_E_DECODE_CHECKSUM\0",
        CPM_E_DECODE_VERSION => b"CPM_E_DECODE_VERSION\0",
        CPM_E_DECODE_KIND => b"CPM_E_DECODE_KIND\0",
        CPM_E_DECODE_FINGERPRINT => b"CPM_E_DECODE_FINGERPRINT\0",
        CPM_E_DECODE_TRUNCATED => b"CPM_E_DECODE_TRUNCATED\0",
        CPM_E_DECODE_TRAILING => b"CPM_E_DECODE_TRAILING\0",
        CPM_E_DECODE_VARINT => b"CPM_E_DECODE_VARINT\0",
        CPM_E_DECODE_INDEX => b"CPM_E_DECODE_INDEX\0",
        CPM_E_DECODE_NOT_INCREASING => b"CPM_E_DECODE_NOT_INCREASING\0",
        CPM_E_DECODE_VALUE => b"CPM_E_DECODE_VALUE\0",
        CPM_E_DECODE_OTHER => b"CPM_E_DECODE_OTHER\0",
        CPM_E_LINK_OTHER_ROBOT => b"CPM_E_LINK_OTHER_ROBOT\0",
        CPM_E_LINK_OTHER_MAP => b"CPM_E_LINK_OTHER_MAP\0",
        CPM_E_LINK_WRONG_KIND => b"CPM_E_LINK_WRONG_KIND\0",
        CPM_E_LINK_TOO_MANY_CHANGES => b"CPM_E_LINK_TOO_MANY_CHANGES\0",
        CPM_E_LINK_OTHER => b"CPM_E_LINK_OTHER\0",
        _ => b"unknown\0",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each of the core's late variants has a code of its own, with its
    /// name, apart from the codes it was once folded into.
    #[test]
    fn late_variants_have_their_own_codes() {
        let cases = [
            (
                Error::UnrepresentableClamp,
                CPM_E_UNREPRESENTABLE_CLAMP,
                &b"CPM_E_UNREPRESENTABLE_CLAMP\0"[..],
            ),
            (
                Error::CellOffWindow,
                CPM_E_CELL_OFF_WINDOW,
                b"CPM_E_CELL_OFF_WINDOW\0",
            ),
            (Error::NotPlaced, CPM_E_NOT_PLACED, b"CPM_E_NOT_PLACED\0"),
        ];
        for (e, want, n) in cases {
            let got = of_error(e);
            assert_eq!(got, want, "{e:?}");
            assert_eq!(name(got), n);
            assert!(got != CPM_E_OTHER && got != CPM_E_CELL_SIZE_MISMATCH);
        }
        let sensor = Error::Sensor {
            index: 3,
            fault: cpm::Fault::NegativeRange,
        };
        assert_eq!(of_error(sensor), CPM_E_NEGATIVE_RANGE);
    }
}

//! The ROS 2 messages `cpm` reads and writes, in ROS 2's CDR encoding.
//!
//! A ROS 2 message in a rosbag2 MCAP file (`message_encoding` `cdr`) is a
//! 4-byte encapsulation header (`00 01` little-endian or `00 00` big-endian
//! plain CDR, then two option bytes) followed by the message's fields in
//! declaration order, each aligned to its own size from the end of the
//! header. The fields are decoded with [`cdr_encoding`] through the serde
//! structs below, which follow the `.msg` files of ROS 2 (Humble to Rolling)
//! field for field; a message may carry more bytes after the last field a
//! struct names (`nav_msgs/Odometry`'s covariances and twist are not read),
//! so a newer message with fields appended still decodes.
//!
//! Cost: one pass over the message's bytes; a `LaserScan` of `n` beams
//! allocates its `n` ranges (and intensities).

use std::fmt;

use byteorder::{BigEndian, LittleEndian};
use serde::{Deserialize, Serialize, de::DeserializeOwned};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch (negative before it).
    pub fn nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Seconds since the epoch.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The time of `nanos` nanoseconds since the epoch, `None` beyond the
    /// `i32` seconds of the message.
    pub fn from_nanos(nanos: i64) -> Option<Time> {
        let sec = i32::try_from(nanos.div_euclid(1_000_000_000)).ok()?;
        let nanosec = u32::try_from(nanos.rem_euclid(1_000_000_000)).ok()?;
        Some(Time { sec, nanosec })
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `geometry_msgs/Point` (or `Vector3`: the same three `float64`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `sensor_msgs/LaserScan`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LaserScan {
    /// Stamp of the first beam, and the laser's frame.
    pub header: Header,
    /// Angle of the first beam, radians (counter-clockwise from the frame's x).
    pub angle_min: f32,
    /// Angle of the last beam, radians.
    pub angle_max: f32,
    /// Angle between beams, radians.
    pub angle_increment: f32,
    /// Seconds between beams.
    pub time_increment: f32,
    /// Seconds between scans.
    pub scan_time: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// The ranges (REP 117: `+inf` no return, `-inf` too close, NaN invalid).
    pub ranges: Vec<f32>,
    /// Intensities (not used).
    pub intensities: Vec<f32>,
}

/// `sensor_msgs/Range`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Range {
    /// Stamp and the sensor's frame.
    pub header: Header,
    /// 0 ultrasound, 1 infrared.
    pub radiation_type: u8,
    /// The cone's full opening angle, radians.
    pub field_of_view: f32,
    /// Shortest valid range, metres.
    pub min_range: f32,
    /// Longest valid range, metres.
    pub max_range: f32,
    /// The range (REP 117: `+inf` nothing within `max_range`, `-inf` too close, NaN invalid).
    pub range: f32,
}

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Point,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`: the child frame's pose in the header's frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// The head of `nav_msgs/Odometry`: the header, the child frame and the
/// pose (the covariance and twist that follow are not read).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OdometryHead {
    /// Stamp and the parent frame (`odom`).
    pub header: Header,
    /// The child frame (`base_link`).
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub pose: Pose,
}

/// `nav_msgs/MapMetaData`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Metres per cell.
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// Pose of cell (0, 0)'s corner.
    pub origin: Pose,
}

/// `nav_msgs/OccupancyGrid`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Stamp and frame.
    pub header: Header,
    /// Size and placement.
    pub info: MapMetaData,
    /// Row-major per-cent occupancy, `-1` unknown.
    pub data: Vec<i8>,
}

/// `map_msgs/OccupancyGridUpdate`: a rectangle of an `OccupancyGrid`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OccupancyGridUpdate {
    /// Stamp and frame.
    pub header: Header,
    /// Column of the rectangle's first cell.
    pub x: i32,
    /// Row of the rectangle's first cell.
    pub y: i32,
    /// Columns in the rectangle.
    pub width: u32,
    /// Rows in the rectangle.
    pub height: u32,
    /// The rectangle's cells, row-major, as in `OccupancyGrid.data`.
    pub data: Vec<i8>,
}

/// Why a message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError {
    /// The message type.
    pub type_name: &'static str,
    /// What is wrong.
    pub problem: String,
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot decode {}: {}", self.type_name, self.problem)
    }
}

impl std::error::Error for DecodeError {}

/// Decode a CDR message (with its encapsulation header) as `T`.
///
/// # Errors
/// [`DecodeError`]: the header is missing or not plain CDR, or the bytes
/// end before the fields do.
pub fn decode<T: DeserializeOwned>(type_name: &'static str, data: &[u8]) -> Result<T, DecodeError> {
    let err = |problem: String| DecodeError { type_name, problem };
    let (Some(&[a, b, _, _]), Some(body)) = (data.get(..4), data.get(4..)) else {
        return Err(err(format!(
            "{} bytes, shorter than the 4-byte encapsulation header",
            data.len()
        )));
    };
    let decoded = match (a, b) {
        (0, 1) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0, 0) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => {
            return Err(err(format!(
                "encapsulation {a:#04x} {b:#04x} is not plain CDR (00 00 or 00 01)"
            )));
        }
    };
    decoded.map(|(v, _)| v).map_err(|e| err(e.to_string()))
}

/// Encode `value` as little-endian CDR with its encapsulation header.
///
/// # Errors
/// [`DecodeError`] (named for the encoder) if serde refuses the value.
pub fn encode<T: Serialize>(type_name: &'static str, value: &T) -> Result<Vec<u8>, DecodeError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(value).map_err(|e| DecodeError {
        type_name,
        problem: e.to_string(),
    })?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// The ROS 2 type names, as rosbag2 writes them in an MCAP schema.
pub mod names {
    /// `sensor_msgs/msg/LaserScan`.
    pub const LASER_SCAN: &str = "sensor_msgs/msg/LaserScan";
    /// `sensor_msgs/msg/Range`.
    pub const RANGE: &str = "sensor_msgs/msg/Range";
    /// `nav_msgs/msg/Odometry`.
    pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
    /// `tf2_msgs/msg/TFMessage`.
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
    /// `nav_msgs/msg/OccupancyGrid`.
    pub const OCCUPANCY_GRID: &str = "nav_msgs/msg/OccupancyGrid";
    /// `map_msgs/msg/OccupancyGridUpdate`.
    pub const OCCUPANCY_GRID_UPDATE: &str = "map_msgs/msg/OccupancyGridUpdate";
}

/// The `ros2msg` schema texts of the messages `cpm` writes: the message's
/// fields, then each type it uses after a line of `=` and `MSG: name`, as
/// rosbag2 stores them.
pub mod schemas {
    const SEP: &str =
        "================================================================================\n";

    const HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
    const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    const POSE: &str = "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n";
    const POINT: &str = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
    const QUATERNION: &str =
        "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
    const META: &str = "MSG: nav_msgs/MapMetaData\nbuiltin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n";

    /// `nav_msgs/msg/OccupancyGrid`.
    pub fn occupancy_grid() -> String {
        [
            "std_msgs/Header header\nMapMetaData info\nint8[] data\n",
            HEADER,
            TIME,
            META,
            POSE,
            POINT,
            QUATERNION,
        ]
        .join(SEP)
    }

    /// `map_msgs/msg/OccupancyGridUpdate`.
    pub fn occupancy_grid_update() -> String {
        [
            "std_msgs/Header header\nint32 x\nint32 y\nuint32 width\nuint32 height\nint8[] data\n",
            HEADER,
            TIME,
        ]
        .join(SEP)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_layout() {
        let scan = LaserScan {
            header: Header {
                stamp: Time { sec: 3, nanosec: 7 },
                frame_id: "laser".into(),
            },
            angle_min: -1.5,
            angle_increment: 0.5,
            range_max: 50.0,
            ranges: vec![1.0, f32::INFINITY],
            ..LaserScan::default()
        };
        let bytes = encode("LaserScan", &scan).unwrap();
        // Header, sec, nanosec, string length 6 ("laser\0"), the string,
        // 2 bytes of padding to the first float32.
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(&bytes[4..16], &[3, 0, 0, 0, 7, 0, 0, 0, 6, 0, 0, 0]);
        assert_eq!(&bytes[16..22], b"laser\0");
        assert_eq!(&bytes[22..24], &[0, 0]);
        let back: LaserScan = decode("LaserScan", &bytes).unwrap();
        assert_eq!(back, scan);
    }

    #[test]
    fn bad_headers_and_short_bodies_are_errors() {
        assert!(decode::<Range>("Range", &[0, 1]).is_err());
        assert!(decode::<Range>("Range", &[0, 7, 0, 0, 1, 2, 3, 4]).is_err());
        let bytes = encode("Range", &Range::default()).unwrap();
        for cut in 4..bytes.len() {
            assert!(decode::<Range>("Range", &bytes[..cut]).is_err(), "{cut}");
        }
        // Big-endian plain CDR.
        let mut be = vec![0, 0, 0, 0];
        be.extend_from_slice(&[0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0]);
        be.extend_from_slice(&[1, 0, 0]); // radiation type, 2 bytes padding
        for v in [0.5f32, 0.1, 4.0, 2.0] {
            be.extend_from_slice(&v.to_be_bytes());
        }
        let r: Range = decode("Range", &be).unwrap();
        assert_eq!(r.header.stamp, Time { sec: 1, nanosec: 2 });
        assert_eq!((r.radiation_type, r.field_of_view, r.range), (1, 0.5, 2.0));
    }

    #[test]
    fn odometry_head_reads_a_full_odometry() {
        // nav_msgs/Odometry: the head, then the pose's 6 x 6 covariance,
        // the twist and its covariance.
        #[derive(Serialize)]
        struct Odometry {
            head: OdometryHead,
            pose_covariance: [[f64; 6]; 6],
            twist: (Point, Point),
            twist_covariance: [[f64; 6]; 6],
        }
        let head = OdometryHead {
            header: Header::default(),
            child_frame_id: "base_link".into(),
            pose: Pose {
                position: Point {
                    x: 1.0,
                    y: 2.0,
                    z: 0.0,
                },
                orientation: Quaternion::default(),
            },
        };
        let odom = Odometry {
            head: head.clone(),
            pose_covariance: [[0.5; 6]; 6],
            twist: (Point::default(), Point::default()),
            twist_covariance: [[0.0; 6]; 6],
        };
        let bytes = encode("Odometry", &odom).unwrap();
        // Encapsulation, stamp, empty frame id (length and its NUL), padding
        // to 4, "base_link" and its NUL, padding to 8, then the float64s.
        assert_eq!(
            bytes.len(),
            4 + 8 + 5 + 3 + 4 + 10 + 2 + (7 + 36 + 6 + 36) * 8
        );
        let back: OdometryHead = decode("Odometry", &bytes).unwrap();
        assert_eq!(back, head);
    }

    #[test]
    fn time_conversions() {
        let t = Time::from_nanos(-1).unwrap();
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
        assert_eq!(t.nanos(), -1);
        assert!(Time::from_nanos(i64::MAX).is_none());
    }
}

//! ROS 2 bags in, MCAP maps out: a bag built here with the `mcap` crate
//! (sonar `Range` messages on a TF tree) is read as the module docs say, and
//! the maps a [`Recorder`] writes decode to `cpm::ros::occupancy_grid` of the
//! same map, cell for cell. (The bags of an independent writer, and readers
//! that owe nothing to cpm, are checked by `scripts/carmen_to_mcap.py` and
//! `scripts/check_mcap_maps.py`; see `docs/ROS2.md`.)

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::PathBuf;

use cpm::{FieldOfView, Geometry, Measurement, Pattern, Pose};
use cpm_tools::mcap_out::{self, Rates, Recorder};
use cpm_tools::replay::{self, LogKind, Options};
use cpm_tools::rosbag::msgs::{
    self, Header, OccupancyGrid, OccupancyGridUpdate, Point, Quaternion, Range, TfMessage, Time,
    Transform, TransformStamped,
};
use cpm_tools::rosbag::{BagError, PoseSource, Reader};
use cpm_tools::{HeapGrid, Policy, ReadError};

const S: i64 = 1_000_000_000;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cpm-tools-ros2-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn header(t: i64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(t).unwrap(),
        frame_id: frame.into(),
    }
}

fn tf(t: i64, parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> TransformStamped {
    TransformStamped {
        header: header(t, parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Point { x, y, z: 0.0 },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: (yaw / 2.0).sin(),
                w: (yaw / 2.0).cos(),
            },
        },
    }
}

fn range(t: i64, r: f32) -> Range {
    Range {
        header: header(t, "sonar"),
        radiation_type: 0,
        field_of_view: 0.5,
        min_range: 0.1,
        max_range: 4.0,
        range: r,
    }
}

/// A bag: /tf_static (base_link -> sonar, 0.2 m ahead), /tf (odom ->
/// base_link at 1, 2 and 3 s, after every scan in the file), /sonar Range messages at the given stamps,
/// and one undecodable message.
fn bag(ranges: &[(i64, f32)]) -> Vec<u8> {
    bag_on(&[(S, 1.0), (2 * S, 2.0), (3 * S, 3.0)], ranges)
}

/// [`bag`] with the robot at `(x, 1)` facing +y at each `(stamp, x)` of
/// `poses` on /tf.
fn bag_on(poses: &[(i64, f64)], ranges: &[(i64, f32)]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let none = BTreeMap::new();
    let mut channel = |name: &str, topic: &str| {
        let s = w.add_schema(name, "ros2msg", b"").unwrap();
        w.add_channel(s, topic, "cdr", &none).unwrap()
    };
    let (c_static, c_tf, c_sonar) = (
        channel(msgs::names::TF_MESSAGE, "/tf_static"),
        channel(msgs::names::TF_MESSAGE, "/tf"),
        channel(msgs::names::RANGE, "/sonar"),
    );
    let mut put = |c: u16, t: i64, data: Vec<u8>| {
        let h = mcap::records::MessageHeader {
            channel_id: c,
            sequence: 0,
            log_time: t as u64,
            publish_time: t as u64,
        };
        w.write_to_known_channel(&h, &data).unwrap();
    };
    let enc = |m: &TfMessage| msgs::encode("TFMessage", m).unwrap();
    put(
        c_static,
        0,
        enc(&TfMessage {
            transforms: vec![tf(0, "base_link", "sonar", 0.2, 0.0, 0.0)],
        }),
    );
    for &(t, r) in ranges {
        put(c_sonar, t, msgs::encode("Range", &range(t, r)).unwrap());
    }
    put(c_sonar, 2 * S, vec![0, 1, 0]);
    for &(t, x) in poses {
        put(
            c_tf,
            t,
            enc(&TfMessage {
                transforms: vec![tf(
                    t,
                    "odom",
                    "base_link",
                    x,
                    1.0,
                    std::f64::consts::FRAC_PI_2,
                )],
            }),
        );
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let path = temp(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn ranges_are_placed_on_the_tf_chain_and_read_under_rep_117() {
    // The robot drives from (1, 1) at 1 s to (3, 1) at 3 s facing +y; the
    // sonar sits 0.2 m ahead of it, so at 1.5 s it is at (1.5, 1.2).
    let path = write(
        "sonar.mcap",
        &bag(&[
            (S / 2, 1.0),               // before the first pose: skipped
            (3 * S / 2, 1.5),           // interpolated
            (S, f32::INFINITY),         // no return
            (3 * S, f32::NEG_INFINITY), // too close
            (3 * S, f32::NAN),          // invalid
            (3 * S, 9.0),               // beyond max_range: invalid
            (4 * S, 1.0),               // after the last pose: skipped
        ]),
    );
    let mut reader = Reader::open(&path, Default::default(), Policy::Skip).unwrap();
    let sweeps: Vec<_> = reader.by_ref().map(|s| s.unwrap()).collect();
    assert_eq!(sweeps.len(), 5);
    let s = &sweeps[0];
    let p = s.beams[0];
    assert!(
        (p.x - 1.5).abs() < 1e-6 && (p.y - 1.2).abs() < 1e-6,
        "{p:?}"
    );
    assert!((p.theta - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    assert_eq!(s.readings, [Measurement::Range(1.5)]);
    assert_eq!(
        (s.fan, s.aperture, s.max_reading, s.timestamp, s.line),
        (None, 0.5, 4.0, 1.5, 2)
    );
    let got: Vec<_> = sweeps[1..].iter().map(|s| s.readings[0]).collect();
    assert_eq!(
        got,
        [
            Measurement::NoReturn,
            Measurement::TooClose,
            Measurement::Skip,
            Measurement::Skip
        ]
    );
    let stats = reader.stats();
    assert_eq!(
        (stats.scans, stats.without_pose, stats.undecodable),
        (7, 2, 1)
    );
    assert_eq!(reader.skipped(), 3);
    assert!(reader.topics().any(|t| t == ("/sonar", "scans")));

    // Under Policy::Stop the first miss is an error: the bad message (the
    // scan at 0.5 s still waits for the transforms, later in the file).
    let mut strict = Reader::open(&path, Default::default(), Policy::Stop).unwrap();
    let err = strict.find_map(|s| s.err()).unwrap();
    assert!(
        matches!(&err, BagError::Decode { topic, log_time, .. } if topic == "/sonar" && *log_time == 2 * S as u64),
        "{err}"
    );
    assert!(strict.next().is_none());

    // Odometry asked for and the bag has none: no pose for any scan.
    let options = cpm_tools::rosbag::Options {
        poses: PoseSource::Odometry,
        ..Default::default()
    };
    let mut odom = Reader::open(&path, options, Policy::Skip).unwrap();
    assert_eq!(odom.by_ref().count(), 0);
    assert_eq!(odom.stats().without_pose, 7);

    // The fixed frame must be on the chain.
    let options = cpm_tools::rosbag::Options {
        fixed_frame: Some("map".into()),
        ..Default::default()
    };
    assert_eq!(
        Reader::open(&path, options, Policy::Skip).unwrap().count(),
        0
    );
}

#[test]
fn a_range_bag_replays_and_bad_files_are_typed_errors() {
    let path = write("replay.mcap", &bag(&[(2 * S, 1.5), (3 * S, 2.0)]));
    assert_eq!(replay::detect(&path).unwrap(), LogKind::Bag);
    let mut options = Options::default();
    options.settings.max_range = 4.0;
    let report = replay::run(&path, &options, &mut |_, _| {}).unwrap();
    assert_eq!(
        (report.kind, report.scans, report.echoes),
        (LogKind::Bag, 2, 2)
    );
    assert!(report.cells_updated > 0);
    assert_eq!(report.skipped_lines, 1);
    // The undecodable message is counted, not listed.
    assert_eq!((report.skipped_total, report.skipped.len()), (1, 0));
    assert!((report.beam_angle - 0.5).abs() < 1e-6);

    // A truncated file: a typed error, no panic.
    let bytes = bag(&[(2 * S, 1.5)]);
    let cut = write("cut.mcap", &bytes[..bytes.len() / 2]);
    let err = replay::run(&cut, &options, &mut |_, _| {}).unwrap_err();
    assert!(
        matches!(err, replay::ReplayError::Read(ReadError::Bag(_))),
        "{err}"
    );
    // No scan topic.
    let empty = {
        let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
        w.finish().unwrap();
        write("empty.mcap", &w.into_inner().into_inner())
    };
    let err = Reader::open(&empty, Default::default(), Policy::Skip).unwrap_err();
    assert!(matches!(err, BagError::NoScanTopic(_)), "{err}");
}

/// Every message of an MCAP file: (topic, log time, data).
fn messages(path: &std::path::Path) -> Vec<(String, u64, Vec<u8>)> {
    let file = std::fs::File::open(path).unwrap();
    mcap::io::MessageReader::new(std::io::BufReader::new(file))
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect()
}

#[test]
fn recorded_maps_are_the_maps() {
    let g = Geometry::new(0.1, -1.0, -2.0).unwrap();
    let mut map = HeapGrid::new(60, 40, g).unwrap();
    let sop: Pattern<84> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap();
    let path = temp("rec.mcap");
    let mut rec = Recorder::create(&path, Rates::from_hz(1.0, 4.0)).unwrap();
    let mut snapshots = Vec::new();
    for k in 0..12 {
        let x = -0.5 + 0.3 * k as f32;
        map.view_mut()
            .unwrap()
            .update(&sop, Pose::new(x, -1.0, 1.2), 1.4)
            .unwrap();
        let t = 0.1 * f64::from(k);
        rec.observe(t, &map.view().unwrap()).unwrap();
        let mut data = vec![0i8; 60 * 40];
        cpm::ros::occupancy_grid(&map.view().unwrap(), &mut data).unwrap();
        snapshots.push(((t * 1e9).round() as u64, data));
    }
    let written = rec.finish(1.2, &map.view().unwrap()).unwrap();
    assert_eq!((written.maps, written.grids), (3, 3));
    assert!(written.updates >= 4, "{written:?}");

    let mut current: Option<Vec<i8>> = None;
    let (mut maps, mut grids) = (0, 0);
    for (topic, t, data) in messages(&path) {
        match topic.as_str() {
            mcap_out::MAP_TOPIC => {
                let m: OccupancyGrid = msgs::decode("OccupancyGrid", &data).unwrap();
                assert_eq!(
                    (m.info.width, m.info.height, m.info.resolution),
                    (60, 40, 0.1)
                );
                assert_eq!(
                    (m.info.origin.position.x, m.info.origin.position.y),
                    (-1.0, -2.0)
                );
                // The updates so far carried a client to this map.
                if let Some(c) = &current {
                    assert_eq!(c, &m.data);
                }
                // The map at that time, cell for cell (the last: the final map).
                let want = snapshots.iter().rev().find(|s| s.0 <= t).unwrap();
                if maps < 2 {
                    assert_eq!(m.data, want.1, "map at {t}");
                }
                current = Some(m.data);
                maps += 1;
            }
            mcap_out::UPDATE_TOPIC => {
                let u: OccupancyGridUpdate = msgs::decode("OccupancyGridUpdate", &data).unwrap();
                let c = current.as_mut().unwrap();
                for row in 0..u.height as usize {
                    for col in 0..u.width as usize {
                        let at = (u.y as usize + row) * 60 + u.x as usize + col;
                        c[at] = u.data[row * u.width as usize + col];
                    }
                }
                let want = snapshots.iter().rev().find(|s| s.0 <= t).unwrap();
                assert_eq!(c, &want.1, "update at {t}");
            }
            mcap_out::GRID_TOPIC => {
                let v: serde_json::Value = serde_json::from_slice(&data).unwrap();
                assert_eq!(v["column_count"], 60);
                grids += 1;
            }
            other => panic!("topic {other}"),
        }
    }
    let mut last = vec![0i8; 60 * 40];
    cpm::ros::occupancy_grid(&map.view().unwrap(), &mut last).unwrap();
    assert_eq!(current.unwrap(), last);
    assert_eq!((maps, grids), (3, 3));
}

#[test]
fn a_bag_pose_that_jumps_is_skipped_and_sizes_nothing() {
    // Poses every 0.5 s, 0.1 m apart, but the 7th is 1 km away; one scan
    // at each pose's stamp.
    let stamps: Vec<i64> = (1..=12).map(|k| k * S / 2).collect();
    let poses: Vec<(i64, f64)> = stamps
        .iter()
        .enumerate()
        .map(|(i, &t)| (t, if i == 6 { 1000.0 } else { 0.1 * i as f64 }))
        .collect();
    let ranges: Vec<(i64, f32)> = stamps.iter().map(|&t| (t, 1.5)).collect();
    let path = write("jump.mcap", &bag_on(&poses, &ranges));
    let mut options = Options::default();
    options.settings.max_range = 4.0;
    let report = replay::run(&path, &options, &mut |_, _| {}).unwrap();
    assert_eq!(report.scans, 11);
    let lines: Vec<usize> = report.pose_jumps.iter().map(|j| j.line).collect();
    assert_eq!(lines, [7], "the 7th scan message");
    assert!(report.map.width() < 100, "{}", report.map.width());

    // Without the screen the jump is mapped and sizes the map.
    options.jumps = options.jumps.with_max_speed(f64::INFINITY);
    let report = replay::run(&path, &options, &mut |_, _| {}).unwrap();
    assert_eq!((report.scans, report.pose_jumps.len()), (12, 0));
    assert!(report.map.width() > 9000, "{}", report.map.width());
}

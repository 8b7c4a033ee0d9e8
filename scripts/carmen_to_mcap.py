#!/usr/bin/env python3
"""Convert a CARMEN laser log (FLASER lines, .gz or plain) to a rosbag2 MCAP bag.

The bag is written by the `rosbags` package, a ROS 2 bag writer that owes
nothing to cpm, so that `cpm-replay` can be checked on a bag it did not write:

    python3 -m venv target/venv && target/venv/bin/pip install rosbags
    target/venv/bin/python scripts/carmen_to_mcap.py LOG.gz OUT_DIR

OUT_DIR becomes a rosbag2 folder (metadata.yaml and OUT_DIR.mcap) with

- /scan        sensor_msgs/msg/LaserScan in frame `laser`: one per FLASER line;
- /odom        nav_msgs/msg/Odometry, `odom` -> `base_link`: the line's
               corrected laser pose x y theta;
- /tf          tf2_msgs/msg/TFMessage with the same `odom` -> `base_link`;
- /tf_static   identity transforms `map` -> `odom` and `base_link` -> `laser`
               (the CARMEN pose is already the laser's).

Every message is stamped with the line's timestamp, except that a stamp not
later than the previous one is moved to 1 ms after it (ROS looks poses up by
stamp; the CSAIL log rounds all its timestamps to the same 1.13486e+09).

The numbers are those cpm's CARMEN reader maps, to the bit, so that the bag
replays to the same map: each range and pose number is read as a double and
rounded to float32 (as the reader does); a range at or above the maximum
reading ("no return") is written as +inf (REP 117); the beam layout
(angle_min, angle_increment) is the reader's symmetric FLASER layout computed
in float32 from the log's PARAM lines; range_max is the maximum reading.
"""

import argparse
import gzip
import math
import shutil
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

F32 = np.float32
PI32 = F32(math.pi)


def f32_decimal(text):
    """The float32 nearest to a decimal text (ties to even), like Rust's str::parse::<f32>."""
    exact = Fraction(text)
    guess = F32(float(text))
    best = None
    for c in (np.nextafter(guess, F32(-np.inf)), guess, np.nextafter(guess, F32(np.inf))):
        if not np.isfinite(c):
            continue
        err = abs(Fraction(float(c)) - exact)
        key = (err, int(np.frombuffer(c.tobytes(), dtype=np.uint32)[0]) & 1)
        if best is None or key < best[0]:
            best = (key, c)
    return best[1]


def f32_field(text):
    """A log number as the reader takes it: a double, then rounded to float32."""
    return F32(float(text))


def to_radians(v):
    """Rust's f32::to_radians: v * (PI / 180) in float32."""
    return F32(v * (PI32 / F32(180.0)))


def layout(n, fov, resolution):
    """The reader's symmetric FLASER layout: (start, increment), float32."""
    fov = PI32 if fov is None else fov
    nf = F32(n)
    one = F32(1.0)

    def fits(inc):
        return (nf - one) * inc <= fov * (one + F32(1e-4))

    if resolution is not None and fits(resolution):
        inc = resolution
    elif n > 1 and n % 2 == 1:
        inc = F32(fov / (nf - one))
    else:
        inc = F32(fov / nf)
    start = F32(F32(F32(-0.5) * (nf - one)) * inc)
    return start, inc


def stamp(ts, sec_ns):
    return ts.types["builtin_interfaces/msg/Time"](sec=sec_ns // 1_000_000_000, nanosec=sec_ns % 1_000_000_000)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", type=Path)
    ap.add_argument("out", type=Path, help="rosbag2 folder to create (replaced if it exists)")
    ap.add_argument("--limit", type=int, default=None, help="convert only the first N scans")
    args = ap.parse_args()

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header = T["std_msgs/msg/Header"]
    LaserScan = T["sensor_msgs/msg/LaserScan"]
    Odometry = T["nav_msgs/msg/Odometry"]
    TFMessage = T["tf2_msgs/msg/TFMessage"]
    TransformStamped = T["geometry_msgs/msg/TransformStamped"]
    Transform = T["geometry_msgs/msg/Transform"]
    Vector3 = T["geometry_msgs/msg/Vector3"]
    Quaternion = T["geometry_msgs/msg/Quaternion"]
    Point = T["geometry_msgs/msg/Point"]
    Pose = T["geometry_msgs/msg/Pose"]
    PoseWithCovariance = T["geometry_msgs/msg/PoseWithCovariance"]
    Twist = T["geometry_msgs/msg/Twist"]
    TwistWithCovariance = T["geometry_msgs/msg/TwistWithCovariance"]

    def transform(parent, child, t_ns, x, y, theta):
        half = theta / 2.0
        return TransformStamped(
            header=Header(stamp=stamp(ts, t_ns), frame_id=parent),
            child_frame_id=child,
            transform=Transform(
                translation=Vector3(x=x, y=y, z=0.0),
                rotation=Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)),
            ),
        )

    if args.out.exists():
        shutil.rmtree(args.out)
    opener = gzip.open if args.log.read_bytes()[:2] == b"\x1f\x8b" else open
    fov = resolution = max_reading = None
    scans = 0
    last_ns = None
    with opener(args.log, "rt") as log, Writer(args.out, version=9, storage_plugin=StoragePlugin.MCAP) as bag:
        c_scan = bag.add_connection("/scan", LaserScan.__msgtype__, typestore=ts)
        c_odom = bag.add_connection("/odom", Odometry.__msgtype__, typestore=ts)
        c_tf = bag.add_connection("/tf", TFMessage.__msgtype__, typestore=ts)
        c_static = bag.add_connection("/tf_static", TFMessage.__msgtype__, typestore=ts)
        static_written = False
        for line in log:
            f = line.split()
            if not f:
                continue
            if f[0] == "PARAM" and len(f) >= 3:
                try:
                    v = f32_decimal(f[2])
                except (ValueError, ZeroDivisionError):
                    continue
                if not (np.isfinite(v) and v > 0):
                    continue
                if f[1] == "laser_front_laser_fov":
                    fov = v if v <= F32(2.0) * PI32 + F32(1e-3) else to_radians(v)
                elif f[1] == "laser_front_laser_resolution":
                    resolution = to_radians(v)
                elif f[1] == "robot_front_laser_max":
                    max_reading = v
                continue
            if f[0] == "ROBOTLASER1":
                sys.exit("ROBOTLASER1 lines are not converted (only FLASER)")
            if f[0] != "FLASER":
                continue
            n = int(float(f[1]))
            ranges = [f32_field(r) for r in f[2 : 2 + n]]
            x, y, theta = (f32_field(v) for v in f[2 + n : 5 + n])
            t = float(f[8 + n])
            t_ns = int(round(t * 1e9))
            if last_ns is not None and t_ns <= last_ns:
                t_ns = last_ns + 1_000_000
            last_ns = t_ns
            top = F32(50.0) if max_reading is None else max_reading
            start, inc = layout(n, fov, resolution)
            # REP 117: no return is +inf; a bad reading (NaN, negative, infinite) NaN.
            out = np.array(
                [np.inf if (np.isfinite(r) and r >= top) else (r if np.isfinite(r) and r >= 0 else np.nan) for r in ranges],
                dtype=np.float32,
            )
            if not static_written:
                static = TFMessage(
                    transforms=[
                        transform("map", "odom", t_ns, 0.0, 0.0, 0.0),
                        transform("base_link", "laser", t_ns, 0.0, 0.0, 0.0),
                    ]
                )
                bag.write(c_static, t_ns, ts.serialize_cdr(static, TFMessage.__msgtype__))
                static_written = True
            # The pose as the reader holds it: float32, widened exactly to double.
            px, py, pt = float(x), float(y), float(theta)
            tf = transform("odom", "base_link", t_ns, px, py, pt)
            bag.write(c_tf, t_ns, ts.serialize_cdr(TFMessage(transforms=[tf]), TFMessage.__msgtype__))
            odom = Odometry(
                header=Header(stamp=stamp(ts, t_ns), frame_id="odom"),
                child_frame_id="base_link",
                pose=PoseWithCovariance(
                    pose=Pose(position=Point(x=px, y=py, z=0.0), orientation=tf.transform.rotation),
                    covariance=np.zeros(36, dtype=np.float64),
                ),
                twist=TwistWithCovariance(
                    twist=Twist(linear=Vector3(x=0.0, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36, dtype=np.float64),
                ),
            )
            bag.write(c_odom, t_ns, ts.serialize_cdr(odom, Odometry.__msgtype__))
            scan = LaserScan(
                header=Header(stamp=stamp(ts, t_ns), frame_id="laser"),
                angle_min=float(start),
                angle_max=float(F32(start + F32(F32(n - 1) * inc))),
                angle_increment=float(inc),
                time_increment=0.0,
                scan_time=0.0,
                range_min=0.0,
                range_max=float(top),
                ranges=out,
                intensities=np.zeros(0, dtype=np.float32),
            )
            bag.write(c_scan, t_ns, ts.serialize_cdr(scan, LaserScan.__msgtype__))
            scans += 1
            if args.limit is not None and scans >= args.limit:
                break
    print(f"{args.log}: {scans} scans -> {args.out}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Check the MCAP maps cpm-replay writes (--mcap-out) with readers that owe nothing to cpm.

    target/venv/bin/pip install mcap mcap-ros2-support rosbags numpy
    target/venv/bin/python scripts/check_mcap_maps.py OUT.mcap [--ros-map DIR/map.yaml] [--same-as OTHER.mcap]

Every message is read by the `mcap` package and decoded by `rosbags` (the ROS 2
CDR messages, from the schemas in the file) or by `json` (foxglove.Grid); the
updates and the first and last /map are decoded again by `mcap-ros2-support`,
which must agree. Then these must hold, cell for cell:

- each /map (nav_msgs/OccupancyGrid) has width * height cells, and equals
  cpm::ros::occupancy_grid's rule (-1 for exactly 0.5, else round(100 p)) applied
  to the probabilities of the /map_grid (foxglove.Grid) written beside it;
- the /map_updates (map_msgs/OccupancyGridUpdate) applied in order to the first
  /map give every later /map exactly;
- with --ros-map, the map_server PGM + YAML pair cpm-replay wrote of the final
  map has the last /map_grid's probabilities as its gray levels
  (round(255 (1 - p))), and the same resolution, origin and size;
- with --same-as, the last /map_grid of both files holds the same float32
  probabilities, bit for bit (two replays made the same map).

Exits non-zero with the first failure.
"""

import argparse
import base64
import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

F32 = np.float32


def fail(msg):
    sys.exit(f"FAIL: {msg}")


def percent(p):
    """cpm::ros::occupancy_grid's cell rule, in float32 as the library computes it."""
    v = np.floor(np.minimum(np.maximum(F32(100.0) * p + F32(0.5), F32(0.0)), F32(100.0))).astype(np.int8)
    v[p == F32(0.5)] = -1
    return v


def grid_probabilities(g):
    fields = g["fields"]
    if len(fields) != 1 or fields[0]["type"] != 7 or g["cell_stride"] != 4:
        fail(f"unexpected foxglove.Grid layout: {fields}, cell_stride {g['cell_stride']}")
    w = g["column_count"]
    if g["row_stride"] != 4 * w:
        fail("row_stride is not 4 * column_count")
    data = np.frombuffer(base64.b64decode(g["data"]), dtype="<f4")
    if data.size % w:
        fail("foxglove.Grid data is not whole rows")
    return data.reshape(-1, w)


SEP = "=" * 80 + "\n"


def typestore_of(schema, store):
    """Register the ROS 2 types of an MCAP ros2msg schema (the main type, then each `MSG: name` part)."""
    text = schema.data.decode()
    parts = text.split(SEP)
    found = {}
    found.update(get_types_from_msg(parts[0], schema.name))
    for part in parts[1:]:
        head, _, body = part.partition("\n")
        name = head.removeprefix("MSG: ").strip()
        if "/msg/" not in name:
            name = name.replace("/", "/msg/", 1)
        found.update(get_types_from_msg(body, name))
    store.register(found)


def read(path, cross_check_every=None):
    """Every message of the file, decoded: [(topic, log_time, message)].

    ROS 2 CDR messages are decoded by rosbags from the schemas in the file (a
    typestore that starts empty); the updates and the first and last /map are
    decoded again by mcap-ros2-support and must agree field for field.
    """
    out = []
    store = get_typestore(Stores.EMPTY)
    registered = set()
    factory = DecoderFactory()
    decoders = {}
    raw_maps = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                if schema.encoding != "jsonschema" or schema.name != "foxglove.Grid":
                    fail(f"{channel.topic}: JSON schema {schema.name} ({schema.encoding})")
                decoded = json.loads(message.data)
            else:
                if channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
                    fail(f"{channel.topic}: {channel.message_encoding} / {schema.encoding}")
                if schema.id not in registered:
                    typestore_of(schema, store)
                    registered.add(schema.id)
                decoded = store.deserialize_cdr(message.data, schema.name)
                if channel.topic == "/map":
                    raw_maps.append((schema, channel, message.data, decoded))
                else:
                    cross(factory, decoders, schema, channel, message.data, decoded)
            out.append((channel.topic, message.log_time, decoded))
    for schema, channel, data, decoded in raw_maps[:1] + raw_maps[-1:]:
        cross(factory, decoders, schema, channel, data, decoded)
    return out


def cross(factory, decoders, schema, channel, data, decoded):
    """mcap-ros2-support decodes the message to the same fields as rosbags."""
    if channel.id not in decoders:
        decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
    other = decoders[channel.id](data)
    if list(other.data) != decoded.data.tolist() or other.header.stamp.sec != decoded.header.stamp.sec:
        fail(f"{channel.topic}: mcap-ros2-support and rosbags decode the message differently")


def check(path):
    msgs = read(path)
    maps = updates = grids = 0
    current = None  # the map as the updates carry it
    last_grid = None
    pending = {}
    for topic, t, m in msgs:
        if topic == "/map":
            info = m.info
            data = np.array(m.data, dtype=np.int8)
            if data.size != info.width * info.height:
                fail(f"/map at {t}: {data.size} cells, not {info.width} x {info.height}")
            data = data.reshape(info.height, info.width)
            if current is not None and not np.array_equal(current, data):
                diff = int(np.count_nonzero(current != data))
                fail(f"/map at {t}: the updates since the last /map give {diff} cells that differ")
            current = data.copy()
            pending.setdefault(t, {})["map"] = (info, data)
            maps += 1
        elif topic == "/map_updates":
            if current is None:
                fail(f"/map_updates at {t} before the first /map")
            d = np.array(m.data, dtype=np.int8).reshape(m.height, m.width)
            current[m.y : m.y + m.height, m.x : m.x + m.width] = d
            updates += 1
        elif topic == "/map_grid":
            pending.setdefault(t, {})["grid"] = m
            grids += 1
        else:
            fail(f"unexpected topic {topic}")
        for when, both in list(pending.items()):
            if "map" in both and "grid" in both:
                info, data = both["map"]
                g = both["grid"]
                p = grid_probabilities(g)
                if p.shape != data.shape:
                    fail(f"at {when}: /map_grid is {p.shape}, /map {data.shape}")
                if (g["pose"]["position"]["x"], g["pose"]["position"]["y"]) != (
                    info.origin.position.x,
                    info.origin.position.y,
                ) or F32(g["cell_size"]["x"]) != F32(info.resolution):
                    fail(f"at {when}: /map_grid and /map are placed differently")
                bad = int(np.count_nonzero(percent(p) != data))
                if bad:
                    fail(f"at {when}: {bad} cells of /map differ from the rule applied to /map_grid")
                last_grid = (g, p, info)
                del pending[when]
    if pending:
        fail(f"{len(pending)} /map without its /map_grid (or the reverse)")
    if maps == 0:
        fail("no /map message")
    print(f"ok: {path}: {len(msgs)} messages decode ({maps} /map, {updates} /map_updates, {grids} /map_grid)")
    print(f"ok: every /map equals the occupancy rule on its /map_grid; the updates rebuild every /map")
    return last_grid


def check_ros_map(yaml_path, last):
    g, p, info = last
    fields = {}
    for line in Path(yaml_path).read_text().splitlines():
        if ":" in line:
            k, v = line.split(":", 1)
            fields[k.strip()] = v.strip()
    origin = [float(x) for x in fields["origin"].strip("[]").split(",")]
    if F32(float(fields["resolution"])) != F32(info.resolution) or (F32(origin[0]), F32(origin[1])) != (
        F32(info.origin.position.x),
        F32(info.origin.position.y),
    ):
        fail(f"{yaml_path}: resolution or origin differ from the last /map")
    pgm = (Path(yaml_path).parent / fields["image"]).read_bytes()
    parts = pgm.split(b"\n", 4)
    if parts[0] != b"P5":
        fail("not a binary PGM")
    header = [l for l in parts[1:4] if not l.startswith(b"#")]
    w, h = (int(x) for x in header[0].split())
    pixels = np.frombuffer(pgm[-w * h :], dtype=np.uint8).reshape(h, w)[::-1]
    if (h, w) != p.shape:
        fail(f"PGM is {w} x {h}, the map {p.shape[1]} x {p.shape[0]}")
    want = np.floor(F32(255.0) * (F32(1.0) - np.clip(p, F32(0.0), F32(1.0))) + F32(0.5)).astype(np.uint8)
    bad = int(np.count_nonzero(want != pixels))
    if bad:
        fail(f"{bad} PGM pixels differ from round(255 (1 - p)) of the last /map_grid")
    print(f"ok: {yaml_path}: the map_server pair holds the last /map_grid's map, {w} x {h} cells")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap", type=Path)
    ap.add_argument("--ros-map", type=Path)
    ap.add_argument("--same-as", type=Path)
    args = ap.parse_args()
    last = check(args.mcap)
    if args.ros_map:
        check_ros_map(args.ros_map, last)
    if args.same_as:
        other = check(args.same_as)
        a, b = last[1], other[1]
        if a.shape != b.shape:
            fail(f"the final maps differ in size: {a.shape} and {b.shape}")
        bad = int(np.count_nonzero(a.view(np.uint32) != b.view(np.uint32)))
        if bad:
            fail(f"{bad} of {a.size} cells of the final maps differ")
        print(f"ok: the final maps of {args.mcap} and {args.same_as} are the same, bit for bit ({a.size} cells)")


if __name__ == "__main__":
    main()

"""Writes the same robot-like messages with the Python peers into OUT_DIR, then prints a JSON
manifest of what each file holds: channels and every message (topic, log time, raw sha256).

Written by: rosbags (ROS 2 .db3, ROS 2 .db3 zstd per file and per message, ROS 2 .mcap bag,
ROS 1 .bag) and mcap (a plain MCAP with ros2msg schemas, an attachment and a metadata record).
Used by tests/interop_python.rs; run as `python write_recordings.py OUT_DIR`.
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer as Bag2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

T0 = 1_700_000_000_000_000_000


def messages(ts, ros1):
    """(topic, msgtype, log_time_ns, message) in write order."""
    t = ts.types
    ns = "" if ros1 else "/msg"

    def header(i, frame):
        stamp = t["builtin_interfaces/msg/Time"](sec=1_700_000_000 + i // 10, nanosec=(i % 10) * 100_000_000)
        if ros1:
            return t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id=frame)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    out = []
    for i in range(30):
        log = T0 + i * 33_000_000
        js = t["sensor_msgs/msg/JointState"](
            header=header(i, ""),
            name=[f"joint{k}" for k in range(1, 7)] + ["gripper"],
            position=np.arange(7, dtype=np.float64) * 0.1 + i,
            velocity=np.zeros(7, dtype=np.float64),
            effort=np.ones(7, dtype=np.float64),
        )
        out.append(("/joint_states", "sensor_msgs/msg/JointState", log, js))
        if i % 3 == 0:
            rgb = np.arange(4 * 3 * 3, dtype=np.uint8) + i
            img = t["sensor_msgs/msg/Image"](header=header(i, "camera_color_optical_frame"), height=3, width=4, encoding="rgb8", is_bigendian=0, step=12, data=rgb)
            out.append(("/camera/color/image_raw", "sensor_msgs/msg/Image", log + 1, img))
            depth = (np.arange(12, dtype=np.uint16) * 100 + i).view(np.uint8)
            dimg = t["sensor_msgs/msg/Image"](header=header(i, "camera_color_optical_frame"), height=3, width=4, encoding="16UC1", is_bigendian=0, step=8, data=depth)
            out.append(("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", log + 2, dimg))
        if i % 5 == 0:
            tr = t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=0.1 * i, y=0.2, z=0.3),
                rotation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            tfs = t["geometry_msgs/msg/TransformStamped"](header=header(i, "base"), child_frame_id="assembly_plate", transform=tr)
            out.append(("/tf", "tf2_msgs/msg/TFMessage", log + 3, t["tf2_msgs/msg/TFMessage"](transforms=[tfs])))
    return out


def camera_info(ts, ros1):
    t = ts.types
    stamp = t["builtin_interfaces/msg/Time"](sec=1_700_000_000, nanosec=0)
    hdr = t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="camera_color_optical_frame") if ros1 else t["std_msgs/msg/Header"](stamp=stamp, frame_id="camera_color_optical_frame")
    roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    kw = dict(header=hdr, height=480, width=640, distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi)
    d = np.array([0.1, -0.2, 0.001, 0.002, 0.0])
    k = np.array([615.0, 0, 320, 0, 615, 240, 0, 0, 1])
    r = np.eye(3).flatten()
    p = np.array([615.0, 0, 320, 0, 0, 615, 240, 0, 0, 0, 1, 0])
    if ros1:
        return t["sensor_msgs/msg/CameraInfo"](D=d, K=k, R=r, P=p, **kw)
    return t["sensor_msgs/msg/CameraInfo"](d=d, k=k, r=r, p=p, **kw)


def entry(topic, log, data):
    return {"topic": topic, "log_time_ns": log, "len": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def write_rosbag2(path, storage):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    items = [("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", T0 - 1, camera_info(ts, False))] + messages(ts, False)
    written = []
    with Bag2Writer(path, version=9, storage_plugin=storage) as w:
        conns = {}
        for topic, msgtype, log, msg in items:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_cdr(msg, msgtype)
            w.write(conns[topic], log, data)
            written.append(entry(topic, log, bytes(data)))
    return written


def write_rosbag2_compressed(path, mode):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    items = messages(ts, False)
    written = []
    w = Bag2Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3)
    w.set_compression(mode, CompressionFormat.ZSTD)
    with w:
        conns = {}
        for topic, msgtype, log, msg in items:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_cdr(msg, msgtype)
            w.write(conns[topic], log, data)
            written.append(entry(topic, log, bytes(data)))
    return written


def write_rosbag1(path):
    ts = get_typestore(Stores.ROS1_NOETIC)
    # The noetic store has no tf2_msgs; register TFMessage from its definition.
    ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    items = [("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", T0 - 1, camera_info(ts, True))] + messages(ts, True)
    written = []
    w = Bag1Writer(path)
    w.set_compression(Bag1Writer.CompressionFormat.LZ4)
    with w:
        conns = {}
        for topic, msgtype, log, msg in items:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
            data = ts.serialize_ros1(msg, msgtype)
            w.write(conns[topic], log, data)
            written.append(entry(topic, log, bytes(data)))
    return written


def write_mcap(path):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    items = messages(ts, False)
    written = []
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=4096, compression=CompressionType.LZ4)
        w.start(profile="ros2", library="python-mcap")
        channels = {}
        for topic, msgtype, log, msg in items:
            if topic not in channels:
                schema = w.register_schema(name=msgtype, encoding="ros2msg", data=ts.generate_msgdef(msgtype)[0].encode())
                channels[topic] = w.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
            data = bytes(ts.serialize_cdr(msg, msgtype))
            w.add_message(channel_id=channels[topic], log_time=log, publish_time=log, data=data, sequence=len(written))
            written.append(entry(topic, log, data))
        w.add_attachment(create_time=T0, log_time=T0, name="target.yaml", media_type="application/yaml", data=b"blocks: []\n")
        w.add_metadata(name="duplo", data={"robot": "ur5", "tier": "1"})
        w.finish()
    return written


def main():
    out = Path(sys.argv[1])
    manifest = {
        "rosbag2_db3": {"path": str(out / "ros2_db3"), "messages": write_rosbag2(out / "ros2_db3", StoragePlugin.SQLITE3)},
        "rosbag2_mcap": {"path": str(out / "ros2_mcap"), "messages": write_rosbag2(out / "ros2_mcap", StoragePlugin.MCAP)},
        "rosbag2_zstd_file": {"path": str(out / "ros2_zstd_file"), "messages": write_rosbag2_compressed(out / "ros2_zstd_file", CompressionMode.FILE)},
        "rosbag2_zstd_message": {"path": str(out / "ros2_zstd_message"), "messages": write_rosbag2_compressed(out / "ros2_zstd_message", CompressionMode.MESSAGE)},
        "rosbag1": {"path": str(out / "ros1.bag"), "messages": write_rosbag1(out / "ros1.bag")},
        "mcap": {"path": str(out / "plain.mcap"), "messages": write_mcap(out / "plain.mcap")},
    }
    json.dump(manifest, sys.stdout)


if __name__ == "__main__":
    main()

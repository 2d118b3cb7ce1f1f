"""Writes an MCAP with `mcap_ros2.writer.Writer` (mcap-ros2-support: its own CDR encoder, driven
by ros2msg schema text registered here) and prints a JSON manifest of every message it wrote,
field by field: raw rgb8 and 16UC1 images (pixels as hex), camera info, joint states and TF.

Floats travel as their IEEE-754 bit patterns (`*_bits`, unsigned 64-bit integers) so the Rust
side compares them exactly. Used by tests/interop_mcap_ros2.rs; run as
`python write_mcap_ros2.py OUT.mcap [zstd|lz4|none]`.
"""

import json
import struct
import sys

import numpy as np
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

T0 = 1_700_000_000_000_000_000

TIME = """
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""

HEADER = """
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id""" + TIME

IMAGE = """std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data""" + HEADER

CAMERA_INFO = """std_msgs/Header header
uint32 height
uint32 width
string distortion_model
float64[] d
float64[9] k
float64[9] r
float64[12] p
uint32 binning_x
uint32 binning_y
RegionOfInterest roi""" + HEADER + """
================================================================================
MSG: sensor_msgs/RegionOfInterest
uint32 x_offset
uint32 y_offset
uint32 height
uint32 width
bool do_rectify"""

JOINT_STATE = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort""" + HEADER

TF = """geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
Transform transform
================================================================================
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1""" + HEADER


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def header(i, frame):
    # A negative second on the first message: int32 sec is signed.
    return {"stamp": {"sec": 1_700_000_000 + i if i else -3, "nanosec": 123_456_789 * (i % 8)}, "frame_id": frame}


def header_json(h):
    return {"sec": h["stamp"]["sec"], "nanosec": h["stamp"]["nanosec"], "frame_id": h["frame_id"]}


def main():
    out = sys.argv[1]
    compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[
        sys.argv[2] if len(sys.argv) > 2 else "zstd"
    ]
    rng = np.random.default_rng(7)
    written = []
    with open(out, "wb") as f:
        # Small chunks: the recording spans many of them, so chunks are decompressed ahead.
        w = Writer(f, chunk_size=16 * 1024, compression=compression)
        s_img = w.register_msgdef("sensor_msgs/msg/Image", IMAGE)
        s_info = w.register_msgdef("sensor_msgs/msg/CameraInfo", CAMERA_INFO)
        s_js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        s_tf = w.register_msgdef("tf2_msgs/msg/TFMessage", TF)
        seq = 0

        def put(topic, schema, msg, log, fields):
            nonlocal seq
            w.write_message(topic, schema, msg, log_time=log, publish_time=log + 7, sequence=seq)
            written.append({"topic": topic, "log_time_ns": log, "publish_time_ns": log + 7, "sequence": seq, "fields": fields})
            seq += 1

        info_hdr = header(1, "camera_color_optical_frame")
        d = [0.1, -0.2, 0.001, 0.002, 1e-300]
        k = [615.25, 0.0, 320.5, 0.0, 615.75, 240.125, 0.0, 0.0, 1.0]
        r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        p = [615.25, 0.0, 320.5, -0.05, 0.0, 615.75, 240.125, 0.0, 0.0, 0.0, 1.0, 0.0]
        roi = {"x_offset": 1, "y_offset": 2, "height": 3, "width": 4, "do_rectify": True}
        info = {"header": info_hdr, "height": 48, "width": 64, "distortion_model": "plumb_bob", "d": d, "k": k, "r": r, "p": p,
                "binning_x": 2, "binning_y": 3, "roi": roi}
        put("/camera/color/camera_info", s_info, info, T0 - 1, {
            "header": header_json(info_hdr), "height": 48, "width": 64, "distortion_model": "plumb_bob",
            "d_bits": [bits(x) for x in d], "k_bits": [bits(x) for x in k], "r_bits": [bits(x) for x in r],
            "p_bits": [bits(x) for x in p], "binning_x": 2, "binning_y": 3, "roi": roi})

        names = [f"panda_joint{k}" for k in range(1, 8)] + ["panda_finger_joint1"]
        for i in range(60):
            log = T0 + i * 2_000_000
            hdr = header(i, "")
            pos = rng.normal(size=8)
            vel = rng.normal(size=8) * 1e-3
            eff = [] if i % 7 == 3 else list(rng.normal(size=8) * 10)
            put("/joint_states", s_js, {"header": hdr, "name": names, "position": list(pos), "velocity": list(vel), "effort": eff}, log, {
                "header": header_json(hdr), "name": names, "position_bits": [bits(x) for x in pos],
                "velocity_bits": [bits(x) for x in vel], "effort_bits": [bits(x) for x in eff]})
            if i % 10 == 0:
                hdr = header(i, "camera_color_optical_frame")
                # rgb8 64x48, rows padded to 200 bytes (step > width * 3).
                rgb = rng.integers(0, 256, size=200 * 48, dtype=np.uint8).tobytes()
                put("/camera/color/image_raw", s_img, {"header": hdr, "height": 48, "width": 64, "encoding": "rgb8", "is_bigendian": 0,
                    "step": 200, "data": rgb}, log + 1, {
                    "header": header_json(hdr), "height": 48, "width": 64, "encoding": "rgb8", "is_bigendian": 0, "step": 200, "data_hex": rgb.hex()})
                depth = rng.integers(0, 65536, size=64 * 48, dtype=np.uint16).astype("<u2").tobytes()
                put("/camera/aligned_depth_to_color/image_raw", s_img, {"header": hdr, "height": 48, "width": 64, "encoding": "16UC1",
                    "is_bigendian": 0, "step": 128, "data": depth}, log + 2, {
                    "header": header_json(hdr), "height": 48, "width": 64, "encoding": "16UC1", "is_bigendian": 0, "step": 128, "data_hex": depth.hex()})
            if i % 4 == 0:
                transforms, fields = [], []
                for j, child in enumerate(["panda_link0", "panda_hand", "assembly_plate"]):
                    hdr = header(i + j, "base" if j else "world")
                    t = [float(x) for x in rng.normal(size=3)]
                    q = rng.normal(size=4)
                    q = [float(x) for x in q / np.linalg.norm(q)]
                    transforms.append({"header": hdr, "child_frame_id": child, "transform": {
                        "translation": {"x": t[0], "y": t[1], "z": t[2]},
                        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}}})
                    fields.append({"header": header_json(hdr), "child_frame_id": child,
                                   "translation_bits": [bits(x) for x in t], "rotation_bits": [bits(x) for x in q]})
                put("/tf", s_tf, {"transforms": transforms}, log + 3, {"transforms": fields})
        w.finish()
    json.dump({"path": out, "messages": written}, sys.stdout)


if __name__ == "__main__":
    main()

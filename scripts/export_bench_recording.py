"""Write the recording the `export` timing in reports/benchmarks.md uses.

Usage: .venv/bin/python scripts/export_bench_recording.py OUT.mcap [SECONDS]

A ROS 2 MCAP (zstd chunks, written with the `mcap` package of tests/requirements.txt) of
SECONDS (default 10) of a RealSense-like session: 640x480 rgb8 colour and 16UC1 depth at
30 Hz, joint states (7 joints) at 500 Hz, TF (one transform) at 100 Hz. Pixels are seeded
noise over a gradient, so they compress about as badly as real images. CDR is built by hand
from the standard definitions (schemas/ros/); the schemas are left empty, so the shipped
definitions decode them.
"""

import struct
import sys
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

T0 = 1_700_000_000_000_000_000


class Cdr:
    def __init__(self):
        self.b = bytearray(b'\x00\x01\x00\x00')

    def align(self, n):
        while (len(self.b) - 4) % n:
            self.b.append(0)

    def u32(self, v):
        self.align(4)
        self.b += struct.pack('<I', v)

    def i32(self, v):
        self.align(4)
        self.b += struct.pack('<i', v)

    def f64s(self, vs):
        self.u32(len(vs))
        if vs:
            self.align(8)
            self.b += struct.pack(f'<{len(vs)}d', *vs)

    def string(self, s):
        raw = s.encode() + b'\x00'
        self.u32(len(raw))
        self.b += raw

    def header(self, t, frame):
        self.i32(t // 1_000_000_000)
        self.u32(t % 1_000_000_000)
        self.string(frame)


def image(t, frame, w, h, enc, step, data):
    c = Cdr()
    c.header(t, frame)
    c.u32(h)
    c.u32(w)
    c.string(enc)
    c.b.append(0)
    c.u32(step)
    c.u32(len(data))
    c.b += data
    return bytes(c.b)


def joint_state(t, q):
    c = Cdr()
    c.header(t, '')
    c.u32(len(q))
    for i in range(len(q)):
        c.string(f'panda_joint{i + 1}')
    c.f64s(q)
    c.f64s([0.0] * len(q))
    c.f64s([])
    return bytes(c.b)


def tf(t, x):
    c = Cdr()
    c.u32(1)
    c.header(t, 'base')
    c.string('camera_color_optical_frame')
    c.align(8)
    c.b += struct.pack('<7d', x, 0.1, 0.5, 0.0, 0.0, 0.0, 1.0)
    return bytes(c.b)


def main():
    out = Path(sys.argv[1])
    seconds = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    rng = np.random.default_rng(2026)
    gradient = np.linspace(0, 200, 640 * 480 * 3).astype(np.uint8)
    with out.open('wb') as f:
        w = Writer(f, compression=CompressionType.ZSTD, chunk_size=4 << 20)
        w.start(profile='ros2', library='duplo-batch export bench')
        ids = {}
        for topic, ty in [('/camera/color/image_raw', 'sensor_msgs/msg/Image'),
                          ('/camera/aligned_depth_to_color/image_raw', 'sensor_msgs/msg/Image'),
                          ('/joint_states', 'sensor_msgs/msg/JointState'),
                          ('/tf', 'tf2_msgs/msg/TFMessage')]:
            # An empty ros2msg schema: the shipped definitions decode it.
            sid = w.register_schema(ty, 'ros2msg', b'')
            ids[topic] = w.register_channel(topic, 'cdr', sid)
        events = []
        for i in range(30 * seconds):
            events.append((T0 + i * 33_333_333, 'color', i))
            events.append((T0 + i * 33_333_333 + 1, 'depth', i))
        events += [(T0 + i * 2_000_000, 'joint', i) for i in range(500 * seconds)]
        events += [(T0 + i * 10_000_000, 'tf', i) for i in range(100 * seconds)]
        events.sort()
        for t, kind, i in events:
            if kind == 'color':
                noise = rng.integers(0, 48, 640 * 480 * 3, dtype=np.uint8)
                data = image(t, 'camera_color_optical_frame', 640, 480, 'rgb8', 1920,
                             (gradient + noise).tobytes())
                w.add_message(ids['/camera/color/image_raw'], t, data, t, i)
            elif kind == 'depth':
                depth = rng.integers(400, 1500, 640 * 480, dtype=np.uint16)
                data = image(t, 'camera_color_optical_frame', 640, 480, '16UC1', 1280,
                             depth.tobytes())
                w.add_message(ids['/camera/aligned_depth_to_color/image_raw'], t, data, t, i)
            elif kind == 'joint':
                q = [0.1 * k + 1e-4 * i for k in range(7)]
                w.add_message(ids['/joint_states'], t, joint_state(t, q), t, i)
            else:
                w.add_message(ids['/tf'], t, tf(t, 0.4 + 1e-5 * i), t, i)
        w.finish()


if __name__ == '__main__':
    main()

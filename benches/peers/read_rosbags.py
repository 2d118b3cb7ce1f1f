"""Reads and decodes every message of a recording with the Python `rosbags` package (issue 3,
"Speed"; the peer of `examples/read_all.rs`): `rosbags.highlevel.AnyReader` in log-time order,
`reader.deserialize` (CDR, types from the recording's own definitions), touching the decoded
fields as ours does. Prints one JSON object with the same keys as `read_all`.

Usage: python read_rosbags.py RECORDING (an .mcap file, a rosbag2 directory or a ROS 1 .bag)
"""

import json
import os
import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader


def touch(msg, msgtype):
    """A cheap fold over some fields, so every message is really decoded and looked at."""
    if msgtype == "sensor_msgs/msg/Image":
        data = msg.data
        return len(data) + int(data[-1] if len(data) else 0) + msg.width
    if msgtype == "sensor_msgs/msg/JointState":
        return len(msg.name) + int(sum(msg.position) + sum(msg.velocity) + sum(msg.effort)) % 256
    if msgtype == "tf2_msgs/msg/TFMessage":
        return len(msg.transforms) + int(sum(t.transform.translation.z + t.transform.rotation.w for t in msg.transforms))
    return 1


def main():
    path = Path(sys.argv[1])
    t0 = time.perf_counter()
    n = nbytes = checksum = 0
    with AnyReader([path]) as reader:
        open_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        for conn, _timestamp, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, conn.msgtype)
            checksum += touch(msg, conn.msgtype)
            n += 1
            nbytes += len(raw)
    read_s = time.perf_counter() - t1
    seconds = time.perf_counter() - t0
    size = os.path.getsize(path) if path.is_file() else sum(p.stat().st_size for p in path.iterdir())
    print(json.dumps({
        "tool": "rosbags", "messages": n, "bytes": nbytes, "file_bytes": size,
        "open_s": round(open_s, 3), "read_s": round(read_s, 3), "seconds": round(seconds, 3),
        "mb_s": round(size / 1e6 / seconds, 1), "msgs_s": round(n / seconds), "checksum": checksum,
    }))


if __name__ == "__main__":
    main()

"""Reads and decodes every message of an MCAP file with the Python `mcap` and
`mcap-ros2-support` packages (issue 3, "Speed"; the peer of `examples/read_all.rs`):
`mcap.reader.make_reader` with `mcap_ros2.decoder.DecoderFactory`, `iter_decoded_messages` in
log-time order, touching the decoded fields as ours does. Prints one JSON object with the same
keys as `read_all`.

Usage: python read_mcap.py FILE.mcap
"""

import json
import os
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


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
    path = sys.argv[1]
    t0 = time.perf_counter()
    n = nbytes = checksum = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        open_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        for schema, _channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            checksum += touch(msg, schema.name)
            n += 1
            nbytes += len(message.data)
    read_s = time.perf_counter() - t1
    seconds = time.perf_counter() - t0
    size = os.path.getsize(path)
    print(json.dumps({
        "tool": "mcap", "messages": n, "bytes": nbytes, "file_bytes": size,
        "open_s": round(open_s, 3), "read_s": round(read_s, 3), "seconds": round(seconds, 3),
        "mb_s": round(size / 1e6 / seconds, 1), "msgs_s": round(n / seconds), "checksum": checksum,
    }))


if __name__ == "__main__":
    main()

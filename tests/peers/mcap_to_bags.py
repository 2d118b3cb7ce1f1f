"""Converts an MCAP recording into the two ROS bag formats with rosbags' own converter (the one
`rosbags-convert` runs): OUT/run.bag (ROS 1, lz4 chunks, the messages re-serialised from CDR to
ROS 1 with rosbags' Noetic typestore plus the recording's own message definitions) and OUT/run_ros2
(a ROS 2 bag folder, sqlite3 storage, zstd per message). A bag holds no attachments, so the
recording's `target.yaml` attachment is written to OUT/target.yaml (extracted with the mcap
package). Usage: mcap_to_bags.py IN.mcap OUT ; prints JSON: each bag's path and message count."""
import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from rosbags.convert import convert
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

src, out = Path(sys.argv[1]), Path(sys.argv[2])
out.mkdir(parents=True, exist_ok=True)
with open(src, "rb") as f:
    for a in make_reader(f).iter_attachments():
        if a.name == "target.yaml":
            (out / "target.yaml").write_bytes(a.data)
bags = [
    (out / "run.bag", "lz4", "chunk", get_typestore(Stores.ROS1_NOETIC)),
    (out / "run_ros2", "zstd", "message", get_typestore(Stores.ROS2_HUMBLE)),
]
result = {}
for dst, compress, mode, store in bags:
    convert([src], dst, "sqlite3", 9, compress, mode, store, None, [], [], [], [])
    with AnyReader([dst]) as r:
        result[dst.name] = {"path": str(dst), "messages": r.message_count}
print(json.dumps(result))

"""Print, as JSON, what Python `rosbags` reads from recordings, for the Rust peer tests.

Usage: rosbags_dump.py RECORDING... (a ROS 1 .bag file or a rosbag2 directory). For the
first messages of every connection (at most 30): {"path", "topic", "type", "format" (cdr |
ros1), "schema_encoding" (ros2msg | ros2idl | ros1msg | ""), "schema" (the definition the
recording carries), "hex" (raw message bytes), "value" (rosbags' decoding, as JSON) or
"error" (why rosbags could not decode it)}.
"""

import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

from rosbags_serialize import to_json

PER_CONNECTION = 30


def schema_of(conn, ros1):
    if ros1:
        return 'ros1msg', conn.msgdef.data if conn.msgdef else ''
    if not conn.msgdef or conn.msgdef.format.name == 'NONE':
        return '', ''
    return {'MSG': 'ros2msg', 'IDL': 'ros2idl'}[conn.msgdef.format.name], conn.msgdef.data


def dump(path):
    out = []
    ros1 = path.suffix == '.bag'
    with AnyReader([path]) as reader:
        seen = {}
        for conn, _, raw in reader.messages():
            if seen.get(conn.id, 0) >= PER_CONNECTION:
                continue
            seen[conn.id] = seen.get(conn.id, 0) + 1
            encoding, text = schema_of(conn, ros1)
            case = {'path': str(path), 'topic': conn.topic, 'type': conn.msgtype,
                    'format': 'ros1' if ros1 else conn.ext.serialization_format,
                    'big_endian': False, 'schema_encoding': encoding, 'schema': text,
                    'hex': bytes(raw).hex()}
            try:
                case['value'] = to_json(reader.typestore, reader.deserialize(raw, conn.msgtype))
            except Exception as err:  # noqa: BLE001 - the error is the result
                case['error'] = str(err)
            out.append(case)
    return out


def main():
    cases = []
    for arg in sys.argv[1:]:
        cases.extend(dump(Path(arg)))
    json.dump(cases, sys.stdout, allow_nan=False, ensure_ascii=False)


if __name__ == '__main__':
    main()

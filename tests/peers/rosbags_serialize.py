"""Serialise messages with Python `rosbags` and print them as JSON for the Rust peer tests.

Output: a JSON list of cases, each {"type", "format" ("cdr" | "ros1"), "big_endian",
"schema_encoding" ("ros2msg" | "ros1msg"), "schema" (definition text as rosbags writes it),
"hex" (the serialised bytes), "value" (the message as JSON)}. Values are deterministic
pseudo-random fills of every field (a fixed seed), so each run prints the same cases.
Non-finite floats never occur; `time` values are {"sec", "nanosec"} objects. rosbags reads and
writes `byte` as int8 (ROS 2 defines it as an unsigned octet), so its values here are signed.
"""

import dataclasses
import json
import random
import sys

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

PACKAGES = (
    'builtin_interfaces', 'std_msgs', 'geometry_msgs', 'sensor_msgs', 'tf2_msgs', 'nav_msgs',
    'trajectory_msgs', 'visualization_msgs', 'diagnostic_msgs', 'shape_msgs', 'stereo_msgs',
    'duplo_test',
)

# Edge cases the standard types do not have: bounds, fixed arrays of every primitive kind.
EXTRA_MSG = """
int8 i8
uint8 u8
byte b
char c
int16 i16
uint16 u16
int32 i32
uint32 u32
int64 i64
uint64 u64
float32 f32
float64 f64
bool flag
string<=12 short_text
int32[<=5] bounded
float32[3] fixed_f32
uint8[2] fixed_u8
int64[] longs
string[] texts
string<=4[<=3] short_texts
bool[2] flags
geometry_msgs/Point[<=2] points
std_msgs/Empty empty
uint16 last
"""

INT_RANGES = {
    'int8': (-128, 127), 'uint8': (0, 255), 'byte': (-128, 127), 'char': (0, 255),
    'int16': (-2**15, 2**15 - 1), 'uint16': (0, 2**16 - 1),
    'int32': (-2**31, 2**31 - 1), 'uint32': (0, 2**32 - 1),
    'int64': (-2**63, 2**63 - 1), 'uint64': (0, 2**64 - 1),
}
DTYPES = {
    'bool': np.bool_, 'int8': np.int8, 'uint8': np.uint8, 'byte': np.int8, 'char': np.uint8,
    'int16': np.int16, 'uint16': np.uint16, 'int32': np.int32, 'uint32': np.uint32,
    'int64': np.int64, 'uint64': np.uint64, 'float32': np.float32, 'float64': np.float64,
}


def scalar(rng, typ, bound):
    if typ == 'bool':
        return rng.random() < 0.5
    if typ in INT_RANGES:
        lo, hi = INT_RANGES[typ]
        return rng.choice([lo, hi, 0, rng.randint(lo, hi)])
    if typ == 'float32':
        return float(np.float32(rng.uniform(-1e6, 1e6)))
    if typ == 'float64':
        return rng.uniform(-1e9, 1e9)
    if typ == 'string':
        # A bound counts bytes (rmw rejects longer): bounded strings stay ASCII.
        n = rng.randint(0, bound or 9)
        return ''.join(rng.choice('abcxyz_/ AZ' if bound else 'abcxyz_/ AZé') for _ in range(n))
    raise ValueError(typ)


def fill(ts, rng, desc, depth=0):
    kind, rest = desc
    if kind == Nodetype.BASE:
        return scalar(rng, rest[0], rest[1])
    if kind == Nodetype.NAME:
        return make(ts, rng, rest, depth + 1)
    sub, length = rest
    if kind == Nodetype.SEQUENCE:
        length = rng.randint(0, length or 3)
    if sub[0] == Nodetype.BASE and sub[1][0] != 'string':
        return np.array([scalar(rng, sub[1][0], 0) for _ in range(length)], dtype=DTYPES[sub[1][0]])
    return [fill(ts, rng, sub, depth) for _ in range(length)]


def make(ts, rng, typename, depth=0):
    _, fields = ts.fielddefs[typename]
    cls = ts.types[typename]
    if typename == 'builtin_interfaces/msg/Time' or typename == 'builtin_interfaces/msg/Duration':
        lo = 0 if typename.endswith('Time') and ts.is_ros1 else -2**31
        return cls(sec=rng.randint(lo, 2**31 - 1), nanosec=rng.randint(0, 999_999_999))
    return cls(**{name: fill(ts, rng, desc, depth) for name, desc in fields})


def to_json(ts, value):
    """The message's fields (by its definition: constants are not values) as JSON."""
    if dataclasses.is_dataclass(value):
        _, fields = ts.fielddefs[value.__msgtype__]
        return {name: to_json(ts, getattr(value, name)) for name, _ in fields}
    if isinstance(value, np.ndarray):
        return [to_json(ts, v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [to_json(ts, v) for v in value]
    if isinstance(value, (np.generic,)):
        return value.item()
    return value


def cases_for(store, ros1):
    ts = get_typestore(store)
    ts.is_ros1 = ros1
    ts.register(get_types_from_msg(EXTRA_MSG if not ros1 else EXTRA_MSG.replace('<=12', '')
                                   .replace('[<=5]', '[]').replace('string<=4[<=3]', 'string[]')
                                   .replace('[<=2]', '[]'), 'duplo_test/msg/Extra'))
    if 'tf2_msgs/msg/TFMessage' not in ts.fielddefs:
        # rosbags' ROS 1 store lacks tf2_msgs; its definition is one line in ROS 1 too.
        ts.register(get_types_from_msg('geometry_msgs/TransformStamped[] transforms\n',
                                       'tf2_msgs/msg/TFMessage'))
    rng = random.Random(20261212)
    out = []
    for typename in sorted(ts.fielddefs):
        if typename.split('/')[0] not in PACKAGES or '/msg/' not in typename:
            continue
        msg = make(ts, rng, typename)
        value = to_json(ts, msg)
        if ros1:
            text, _ = ts.generate_msgdef(typename)
            variants = [('ros1', False, ts.serialize_ros1(msg, typename))]
            schema_encoding = 'ros1msg'
        else:
            text, _ = ts.generate_msgdef(typename, ros_version=2)
            variants = [('cdr', big, ts.serialize_cdr(msg, typename, little_endian=not big))
                        for big in (False, True)]
            schema_encoding = 'ros2msg'
        for fmt, big, raw in variants:
            out.append({'type': typename, 'format': fmt, 'big_endian': big,
                        'schema_encoding': schema_encoding, 'schema': text,
                        'hex': bytes(raw).hex(), 'value': value})
    return out


def main():
    cases = cases_for(Stores.ROS2_HUMBLE, False) + cases_for(Stores.ROS1_NOETIC, True)
    json.dump(cases, sys.stdout, allow_nan=False, ensure_ascii=False)


if __name__ == '__main__':
    main()

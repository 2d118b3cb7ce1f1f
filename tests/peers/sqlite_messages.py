"""Messages of rosbag2 .db3 files that carry no definitions, decoded by Python `rosbags`.

Usage: sqlite_messages.py MSGDEFS_DIR FILE.db3... The `.msg` files under MSGDEFS_DIR/PKG/msg/
complete rosbags' ROS 2 Humble type store; each file's `topics` and `messages` tables are
read with Python's own sqlite3 (first 30 messages per topic) and every message is decoded
with `Typestore.deserialize_cdr`. Prints the same JSON cases as `rosbags_dump.py`, with an
empty `schema` (the file has none: the reader must fall back to shipped definitions).
"""

import json
import sqlite3
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from rosbags_serialize import to_json

PER_TOPIC = 30


def typestore_with(msgdefs):
    store = get_typestore(Stores.ROS2_HUMBLE)
    for msg in sorted(Path(msgdefs).glob('*/msg/*.msg')):
        name = f'{msg.parent.parent.name}/msg/{msg.stem}'
        store.register(get_types_from_msg(msg.read_text(encoding='utf-8'), name))
    return store


def canonical(name):
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[-1]}' if len(parts) == 2 else name


def dump(store, path):
    con = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    out = []
    for topic_id, topic, typ, fmt in con.execute(
        'SELECT id, name, type, serialization_format FROM topics ORDER BY id'
    ).fetchall():
        rows = con.execute(
            'SELECT data FROM messages WHERE topic_id = ? ORDER BY timestamp LIMIT ?',
            (topic_id, PER_TOPIC),
        ).fetchall()
        for (raw,) in rows:
            case = {'path': str(path), 'topic': topic, 'type': typ, 'format': fmt,
                    'big_endian': False, 'schema_encoding': '', 'schema': '', 'hex': raw.hex()}
            try:
                case['value'] = to_json(store, store.deserialize_cdr(raw, canonical(typ)))
            except Exception as err:  # noqa: BLE001 - the error is the result
                case['error'] = str(err)
            out.append(case)
    return out


def main():
    store = typestore_with(sys.argv[1])
    cases = []
    for arg in sys.argv[2:]:
        cases.extend(dump(store, arg))
    json.dump(cases, sys.stdout, allow_nan=False, ensure_ascii=False)


if __name__ == '__main__':
    main()

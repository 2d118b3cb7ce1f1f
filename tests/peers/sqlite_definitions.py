"""Print the message definitions a rosbag2 .db3 file stores, as JSON, for the Rust tests.

Usage: sqlite_definitions.py FILE.db3 -> [{"type", "schema_encoding", "schema", ...}] from its
`message_definitions` table (rosbag2 Iron and later), read with Python's own sqlite3; the
other keys ("format": "cdr", no bytes) make each row a case like the other peers print.
"""

import json
import sqlite3
import sys


def main():
    con = sqlite3.connect(f'file:{sys.argv[1]}?mode=ro', uri=True)
    rows = con.execute(
        'SELECT topic_type, encoding, encoded_message_definition FROM message_definitions'
    ).fetchall()
    json.dump([{'type': t, 'schema_encoding': e, 'schema': d, 'format': 'cdr', 'big_endian': False,
                'hex': ''} for t, e, d in rows], sys.stdout)


if __name__ == '__main__':
    main()

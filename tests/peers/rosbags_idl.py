"""Write every standard type as rosbag2-style `ros2idl` schemas and serialise a message of it.

rosbag2 stores IDL schemas as one block per type: a line of 80 `=`, `IDL: pkg/msg/Type`, and
the IDL file `rosidl_adapter` generates from the `.msg` (typedefs for fixed arrays, a
`Type_Constants` module, `sequence<T, N>`, `string<N>`, `@verbatim` comments). This script
generates those files from rosbags' Humble type store the way `rosidl_adapter`'s template
does, checks that rosbags' own IDL parser reads each block back to the very field
definitions it came from (so the text is valid IDL to an independent parser), and prints the
same JSON cases as `rosbags_serialize.py`, with `schema_encoding` `ros2idl`.
"""

import json
import random
import sys

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

from rosbags_serialize import EXTRA_MSG, PACKAGES, make, to_json

SEPARATOR = '=' * 80
IDL_NAMES = {
    'bool': 'boolean', 'byte': 'octet', 'char': 'uint8', 'float32': 'float', 'float64': 'double',
}


def base(typ, bound):
    if typ == 'string':
        return f'string<{bound}>' if bound else 'string'
    return IDL_NAMES.get(typ, typ)


def element(desc):
    kind, rest = desc
    if kind == Nodetype.BASE:
        return base(*rest)
    return rest.replace('/', '::')


def member(name, desc, typedefs):
    kind, rest = desc
    if kind in (Nodetype.BASE, Nodetype.NAME):
        return f'{element(desc)} {name};'
    sub, length = rest
    elem = element(sub)
    if kind == Nodetype.ARRAY:
        alias = f'{elem.replace("::", "__").replace("<", "_").replace(">", "")}__{length}'
        typedefs[alias] = f'typedef {elem} {alias}[{length}];'
        return f'{alias} {name};'
    return f'sequence<{elem}, {length}> {name};' if length else f'sequence<{elem}> {name};'


def literal(typ, value):
    if typ == 'string':
        return json.dumps(value)
    if typ == 'bool':
        return 'TRUE' if value else 'FALSE'
    return repr(value)


def idl_file(ts, typename):
    consts, fields = ts.fielddefs[typename]
    pkg, _, name = typename.split('/')
    typedefs = {}
    members = [member(n, d, typedefs) for n, d in fields] or [
        'uint8 structure_needs_at_least_one_member;']
    deps = sorted({d[1] if d[0] == Nodetype.NAME else d[1][0][1] for _, d in fields
                   if d[0] == Nodetype.NAME or (d[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE)
                                                and d[1][0][0] == Nodetype.NAME)})
    lines = ['// generated from rosidl_adapter/resource/msg.idl.em',
             f'// with input from {typename}.msg', '// generated code does not contain a copyright notice', '']
    lines += [f'#include "{d}.idl"' for d in deps] + ['', f'module {pkg} {{', '  module msg {']
    lines += [f'    {t}' for t in typedefs.values()]
    if consts:
        lines.append(f'    module {name}_Constants {{')
        lines += [f'      const {base(t, 0)} {n} = {literal(t, v)};' for n, t, v in consts]
        lines.append('    };')
    lines += ['    @verbatim (language="comment", text=', f'      "{name}, generated for the peer test.")',
              f'    struct {name} {{'] + [f'      {m}' for m in members] + ['    };', '  };', '};', '']
    return '\n'.join(lines), deps


def schema(ts, typename):
    blocks, todo, done = [], [typename], set()
    while todo:
        t = todo.pop(0)
        if t in done:
            continue
        done.add(t)
        text, deps = idl_file(ts, t)
        # rosbags' IDL grammar has no preprocessor: give it the text without `#include`s.
        parsed = get_types_from_idl('\n'.join(x for x in text.splitlines() if not x.startswith('#')))
        want = ts.fielddefs[t]
        if not ts.fielddefs[t][1]:
            want = (want[0], [('structure_needs_at_least_one_member', (Nodetype.BASE, ('uint8', 0)))])
        got = parsed[t]
        # rosidl_adapter writes `.msg` char as IDL uint8, and rosbags reads it back as uint8.
        want_fields = [(n, d) for n, d in want[1]]
        want_fields = json.loads(json.dumps(want_fields).replace('"char"', '"uint8"'))
        if json.loads(json.dumps(got[1])) != want_fields or len(got[0]) != len(want[0]):
            raise SystemExit(f'rosbags reads the IDL of {t} differently:\n{text}\n{got}\n{want}')
        blocks.append(f'{SEPARATOR}\nIDL: {t}\n{text}')
        todo += deps
    return '\n'.join(blocks)


def main():
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.is_ros1 = False
    ts.register(get_types_from_msg(EXTRA_MSG, 'duplo_test/msg/Extra'))
    rng = random.Random(20261213)
    out = []
    for typename in sorted(ts.fielddefs):
        if typename.split('/')[0] not in PACKAGES or '/msg/' not in typename:
            continue
        text = schema(ts, typename)
        msg = make(ts, rng, typename)
        for big in (False, True):
            raw = ts.serialize_cdr(msg, typename, little_endian=not big)
            out.append({'type': typename, 'format': 'cdr', 'big_endian': big,
                        'schema_encoding': 'ros2idl', 'schema': text, 'hex': bytes(raw).hex(),
                        'value': to_json(ts, msg)})
    json.dump(out, sys.stdout, allow_nan=False, ensure_ascii=False)


if __name__ == '__main__':
    main()

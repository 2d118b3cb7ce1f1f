"""Read an MCAP written by duplo-batch's synth recorder with the Python peers; print JSON.

Usage: synth_record_read.py RECORDING.mcap

Three independent readers, each from the file alone (no type store of our own):

- "mcap_ros2": `mcap` (SeekingReader, chunk CRCs validated, so through the chunk indexes of
  the summary) + `mcap-ros2-support`, which parses our `ros2msg` schemas and decodes CDR;
- "rosbags": `rosbags.highlevel.AnyReader` on the .mcap, which registers the types from the
  embedded definitions (`get_types_from_msg`) and deserialises CDR;
- "validation": a `NonSeekingReader`/`StreamReader` pass over every record with chunk and
  data-section CRCs validated, then the summary (statistics, indexes) checked against what
  that pass saw. Any mismatch is listed in "problems" (the Rust test asserts it is empty).

Values: message fields as JSON; `uint8[]` as {"len", "sha256"}; float arrays as lists.
"""

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import SeekingReader
from mcap.records import (
    Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header,
    Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset,
)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader


def blob(b):
    b = bytes(b)
    return {'len': len(b), 'sha256': hashlib.sha256(b).hexdigest()}


def to_json(value, ts=None):
    """Fields of a decoded message: rosbags dataclasses by the type store's field list (its
    dataclasses also carry `__msgtype__` and the constants), mcap_ros2 objects by `__slots__`."""
    if isinstance(value, (bytes, bytearray)):
        return blob(value)
    if isinstance(value, np.ndarray):
        if value.dtype == np.uint8:
            return blob(value.tobytes())
        return [to_json(v) for v in value.tolist()]
    if dataclasses.is_dataclass(value) and ts is not None:
        _, fields = ts.fielddefs[value.__msgtype__]
        return {name: to_json(getattr(value, name), ts) for name, _ in fields}
    if hasattr(value, '__slots__') and not isinstance(value, (int, float, str)):
        return {name: to_json(getattr(value, name), ts) for name in value.__slots__}
    if isinstance(value, (list, tuple)):
        if value and all(isinstance(v, int) for v in value) and len(value) > 64:
            return blob(bytes(value))
        return [to_json(v, ts) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_mcap_ros2(path):
    out = []
    with open(path, 'rb') as f:
        reader = SeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.append({
                'topic': channel.topic,
                'type': schema.name,
                'schema_encoding': schema.encoding,
                'message_encoding': channel.message_encoding,
                'log_time_ns': message.log_time,
                'publish_time_ns': message.publish_time,
                'sequence': message.sequence,
                'value': to_json(decoded),
            })
        attachments = [{
            'name': a.name, 'media_type': a.media_type, 'log_time': a.log_time,
            'create_time': a.create_time, **blob(a.data),
        } for a in reader.iter_attachments()]
        metadata = [{'name': m.name, 'metadata': dict(m.metadata)}
                    for m in reader.iter_metadata()]
        header = reader.get_header()
    return out, attachments, metadata, {'library': header.library, 'profile': header.profile}


def read_rosbags(path):
    out = []
    with AnyReader([Path(path)]) as reader:
        for conn, timestamp, raw in reader.messages():
            out.append({
                'topic': conn.topic,
                'type': conn.msgtype,
                'log_time_ns': timestamp,
                'value': to_json(reader.deserialize(raw, conn.msgtype), reader.typestore),
            })
    return out


def validate(path):
    """Every record with CRCs checked, then the summary compared with what was seen."""
    problems = []
    seen = {'messages': {}, 'chunks': [], 'attachments': [], 'metadata': [], 'schemas': {},
            'channels': {}, 'times': []}
    summary = {'statistics': None, 'chunk_indexes': [], 'attachment_indexes': [],
               'metadata_indexes': [], 'summary_offsets': [], 'schemas': 0, 'channels': 0}
    in_summary = False
    with open(path, 'rb') as f:
        data = f.read()
    with open(path, 'rb') as f:
        for record in StreamReader(f, emit_chunks=True, validate_crcs=True).records:
            if isinstance(record, DataEnd):
                in_summary = True
            elif isinstance(record, Chunk):
                seen['chunks'].append(record)
                for inner in breakup_chunk(record, validate_crc=True):
                    if isinstance(inner, Message):
                        seen['messages'][inner.channel_id] = \
                            seen['messages'].get(inner.channel_id, 0) + 1
                        seen['times'].append(inner.log_time)
                    elif isinstance(inner, Channel):
                        seen['channels'][inner.id] = inner
                    elif isinstance(inner, Schema):
                        seen['schemas'][inner.id] = inner
            elif isinstance(record, Attachment):
                seen['attachments'].append(record)
            elif isinstance(record, Metadata):
                seen['metadata'].append(record)
            elif isinstance(record, Statistics):
                summary['statistics'] = record
            elif isinstance(record, ChunkIndex):
                summary['chunk_indexes'].append(record)
            elif isinstance(record, AttachmentIndex):
                summary['attachment_indexes'].append(record)
            elif isinstance(record, MetadataIndex):
                summary['metadata_indexes'].append(record)
            elif isinstance(record, SummaryOffset):
                summary['summary_offsets'].append(record)
            elif isinstance(record, Schema) and in_summary:
                summary['schemas'] += 1
            elif isinstance(record, Channel) and in_summary:
                summary['channels'] += 1
            elif isinstance(record, Schema):
                seen['schemas'][record.id] = record
            elif isinstance(record, Channel):
                seen['channels'][record.id] = record
            elif isinstance(record, (Header, Footer, MessageIndex)):
                pass
    stats = summary['statistics']
    total = sum(seen['messages'].values())
    if stats is None:
        problems.append('no Statistics record')
    else:
        def check(what, got, want):
            if got != want:
                problems.append(f'statistics {what}: {got} != {want} seen')
        check('message_count', stats.message_count, total)
        check('channel_message_counts', dict(stats.channel_message_counts), seen['messages'])
        check('chunk_count', stats.chunk_count, len(seen['chunks']))
        check('attachment_count', stats.attachment_count, len(seen['attachments']))
        check('metadata_count', stats.metadata_count, len(seen['metadata']))
        check('schema_count', stats.schema_count, len(seen['schemas']))
        check('channel_count', stats.channel_count, len(seen['channels']))
        if seen['times']:
            check('message_start_time', stats.message_start_time, min(seen['times']))
            check('message_end_time', stats.message_end_time, max(seen['times']))
    if len(summary['chunk_indexes']) != len(seen['chunks']):
        problems.append(f"{len(summary['chunk_indexes'])} chunk indexes for "
                        f"{len(seen['chunks'])} chunks")
    for ci in summary['chunk_indexes']:
        if data[ci.chunk_start_offset] != 0x06:
            problems.append(f'chunk index points at offset {ci.chunk_start_offset}, not a chunk')
        if not ci.message_index_offsets:
            problems.append(f'chunk at {ci.chunk_start_offset} has no message indexes')
        if ci.compression != 'zstd':
            problems.append(f'chunk at {ci.chunk_start_offset}: compression {ci.compression!r}')
    for what, indexes, opcode in [('attachment', summary['attachment_indexes'], 0x09),
                                  ('metadata', summary['metadata_indexes'], 0x0C)]:
        n = len(seen['attachments'] if what == 'attachment' else seen['metadata'])
        if len(indexes) != n:
            problems.append(f'{len(indexes)} {what} indexes for {n} records')
        for ix in indexes:
            if data[ix.offset] != opcode:
                problems.append(f'{what} index points at {ix.offset}, not a {what}')
    if summary['schemas'] != len(seen['schemas']) or summary['channels'] != len(seen['channels']):
        problems.append('summary does not repeat every schema and channel')
    if not summary['summary_offsets']:
        problems.append('no summary offsets')
    return {'problems': problems, 'chunks': len(seen['chunks']), 'messages': total}


def main():
    path = sys.argv[1]
    mcap_ros2, attachments, metadata, header = read_mcap_ros2(path)
    json.dump({
        'header': header,
        'mcap_ros2': mcap_ros2,
        'rosbags': read_rosbags(path),
        'attachments': attachments,
        'metadata': metadata,
        'validation': validate(path),
    }, sys.stdout, allow_nan=False, ensure_ascii=False)


if __name__ == '__main__':
    main()

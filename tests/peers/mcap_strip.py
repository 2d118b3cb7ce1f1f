"""Copies an MCAP with the mcap package, leaving out the topics under the given prefixes and the
generator's verdicts (`faults`, `status`, `reason`) from the `duplo` metadata: a recording as a
robot would have made it. Usage: mcap_strip.py IN OUT PREFIX... ; a PREFIX of the form @NAME
leaves out the attachment NAME instead. Prints JSON of what it kept."""
import json
import sys

from mcap.reader import make_reader
from mcap.writer import Writer

src, dst, args = sys.argv[1], sys.argv[2], sys.argv[3:]
prefixes = [a for a in args if not a.startswith("@")]
no_attachments = {a[1:] for a in args if a.startswith("@")}
dropped = lambda topic: any(topic.startswith(p) for p in prefixes)
kept = {}
with open(src, "rb") as f, open(dst, "wb") as out:
    reader = make_reader(f)
    summary = reader.get_summary()
    w = Writer(out)
    w.start(profile=reader.get_header().profile, library="mcap_strip.py")
    schema_ids, channel_ids = {}, {}
    for sch, ch, msg in reader.iter_messages(log_time_order=True):
        if dropped(ch.topic):
            continue
        if sch.id not in schema_ids:
            schema_ids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
        if ch.id not in channel_ids:
            channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, schema_ids[sch.id], ch.metadata)
        w.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        kept[ch.topic] = kept.get(ch.topic, 0) + 1
    f.seek(0)
    for a in make_reader(f).iter_attachments():
        if a.name in no_attachments:
            continue
        w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
    f.seek(0)
    for m in make_reader(f).iter_metadata():
        meta = {k: v for k, v in m.metadata.items() if m.name != "duplo" or k not in ("faults", "status", "reason")}
        w.add_metadata(m.name, meta)
    w.finish()
print(json.dumps(kept))

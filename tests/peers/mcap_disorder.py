"""Copies an MCAP with the mcap package, damaging one topic's stream the way a real recorder
can: every 7th message of TOPIC written twice, and every 10th swapped in log time with the one
after it (its header stamp is unchanged: the log now runs backwards against the stamps there).
Usage: mcap_disorder.py IN OUT TOPIC ; prints JSON {duplicated, swapped}."""
import json
import sys

from mcap.reader import make_reader
from mcap.writer import Writer

src, dst, topic = sys.argv[1], sys.argv[2], sys.argv[3]
with open(src, "rb") as f, open(dst, "wb") as out:
    reader = make_reader(f)
    w = Writer(out)
    w.start(profile=reader.get_header().profile, library="mcap_disorder.py")
    schema_ids, channel_ids = {}, {}
    pending = []
    for sch, ch, msg in reader.iter_messages(log_time_order=True):
        if sch.id not in schema_ids:
            schema_ids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
        if ch.id not in channel_ids:
            channel_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, schema_ids[sch.id], ch.metadata)
        pending.append((ch.topic, channel_ids[ch.id], msg))
    of_topic = [i for i, (t, _, _) in enumerate(pending) if t == topic]
    times = {i: pending[i][2].log_time for i in of_topic}
    swapped = 0
    for k in range(0, len(of_topic) - 1, 10):
        a, b = of_topic[k], of_topic[k + 1]
        times[a], times[b] = times[b], times[a]
        swapped += 1
    duplicated = 0
    for i, (t, cid, msg) in enumerate(pending):
        log_time = times.get(i, msg.log_time)
        w.add_message(cid, log_time, msg.data, msg.publish_time, msg.sequence)
        if t == topic and i in times and of_topic.index(i) % 7 == 0:
            w.add_message(cid, log_time, msg.data, msg.publish_time, msg.sequence)
            duplicated += 1
    f.seek(0)
    for a in make_reader(f).iter_attachments():
        w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
    f.seek(0)
    for m in make_reader(f).iter_metadata():
        w.add_metadata(m.name, m.metadata)
    w.finish()
print(json.dumps({"duplicated": duplicated, "swapped": swapped}))

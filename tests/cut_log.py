"""An MCAP log with one topic's messages dropped over a span: a hole as a real log has one (a node's
restart, a full queue, a bag split). Copied record by record with the mcap library's reader and
writer, so every other message is the original's, bytes and times.

    python tests/cut_log.py IN.mcap OUT.mcap TOPIC START_S END_S

START_S, END_S: seconds from the log's first message; the messages of TOPIC logged in [START, END)
are left out (END past the log's end: to the end)."""

from __future__ import annotations

import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer


def drop_span(src: Path, dst: Path, topic: str, start_s: float, end_s: float) -> int:
    """Copy src to dst without TOPIC's messages logged over [start_s, end_s) after the first message;
    the number of messages left out."""
    dropped = 0
    with src.open("rb") as f_in, dst.open("wb") as f_out:
        reader = make_reader(f_in)
        summary = reader.get_summary()
        stats = summary.statistics if summary is not None else None
        assert stats is not None, f"{src}: no summary"
        t0 = stats.message_start_time
        lo, hi = t0 + round(start_s * 1e9), t0 + round(end_s * 1e9)
        writer = Writer(f_out)
        writer.start(reader.get_header().profile, "vsfs tests/cut_log.py")
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in channels:
                if schema is not None and schema.id not in schemas:
                    schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
                sid = schemas[schema.id] if schema is not None else 0
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, sid, dict(channel.metadata)
                )
            if channel.topic == topic and lo <= message.log_time < hi:
                dropped += 1
                continue
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time, message.sequence
            )
        writer.finish()
    return dropped


if __name__ == "__main__":
    a = sys.argv[1:]
    print(drop_span(Path(a[0]), Path(a[1]), a[2], float(a[3]), float(a[4])), "messages dropped")

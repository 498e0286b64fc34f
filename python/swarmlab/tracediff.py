"""Whether two traces hold the same run, byte for byte where a run decides the bytes.

    python -m swarmlab.tracediff OLD.mcap NEW.mcap

compares, through the stock `mcap` reader, every channel (topic, encodings, metadata, schema
name, encoding and bytes), every message (topic, log and publish time, sequence, bytes, in
file order) and every metadata record, leaving out only what a recording stamps of itself:
when it started (`started_utc`), the build's commit and version (`swarmlab_commit`,
`swarmlab_version`) and the measured rate (`ticks_per_second`). Chunking and compression are
not compared (they do not change what a reader gets). Exit 0 when the two hold the same run,
1 when they differ (the first differences are printed), 2 when a file cannot be read. It needs
the `trace` extra's `mcap`.
"""

import sys

#: Metadata keys a recording stamps of itself, not of the run.
OWN_STAMPS = frozenset({"started_utc", "swarmlab_commit", "swarmlab_version", "ticks_per_second"})


def contents(path):
    """The channels (sorted by topic), the messages (file order) and the metadata records
    (name -> dict, the recording's own stamps left out) of the trace at `path`."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.id: (s.name, s.encoding, bytes(s.data)) for s in summary.schemas.values()}
        channels = {
            c.id: (c.topic, c.message_encoding, dict(c.metadata), schemas.get(c.schema_id))
            for c in summary.channels.values()
        }
        messages = [
            (channels[m.channel_id][0], m.log_time, m.publish_time, m.sequence, bytes(m.data))
            for _, _, m in reader.iter_messages(log_time_order=False)
        ]
        metadata = {
            m.name: {k: v for k, v in m.metadata.items() if k not in OWN_STAMPS}
            for m in reader.iter_metadata()
        }
    return sorted(channels.values(), key=lambda c: c[0]), messages, metadata


def differences(a, b, most=10):
    """Up to `most` lines saying where the traces at `a` and `b` differ; empty when they hold
    the same run."""
    (ca, ma, da), (cb, mb, db) = contents(a), contents(b)
    out = []
    if ca != cb:
        out.append(f"channels differ: {[c[0] for c in ca]} against {[c[0] for c in cb]}")
    if len(ma) != len(mb):
        out.append(f"{len(ma)} messages against {len(mb)}")
    for i, (x, y) in enumerate(zip(ma, mb)):
        if x != y:
            out.append(f"message {i} differs: {x[0]} at {x[1]} ns against {y[0]} at {y[1]} ns")
            if len(out) >= most:
                break
    for name in sorted(set(da) | set(db)):
        if da.get(name) != db.get(name):
            keys = sorted(k for k in set(da.get(name, {})) | set(db.get(name, {}))
                          if da.get(name, {}).get(k) != db.get(name, {}).get(k))
            out.append(f"metadata {name} differs in {keys}")
    return out[:most]


def main(argv=None):
    """The command line: two traces in, exit 0 (same run), 1 (different) or 2 (unreadable)."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m swarmlab.tracediff OLD.mcap NEW.mcap", file=sys.stderr)
        return 2
    try:
        found = differences(*argv)
    except Exception as e:  # an unreadable file, whatever the reader raised
        print(f"tracediff: cannot read the traces: {e}", file=sys.stderr)
        return 2
    if found:
        print("\n".join(found))
        return 1
    print(f"the same run: every channel, message and metadata record of {argv[0]} equals {argv[1]}'s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

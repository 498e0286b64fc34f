"""Reading a swarmlab trace (format 2) into pandas, through the stock `mcap` reader and the
protobuf descriptors embedded in the file: no swarmlab Rust code and no generated code.

    >>> from swarmlab import trace
    >>> t = trace.load("runs/history2-seed1.mcap")
    >>> t.robots.groupby("tick")["foraged_red"].sum().iloc[-1]

`load` needs the `trace` extra (`pip install 'swarmlab[trace]'`: mcap, mcap-protobuf-support,
pandas); the agent side of the package does not.
"""

from dataclasses import dataclass, field

#: The first bytes of every MCAP file.
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: The trace format this reader knows (`trace_format` of the `recording`/`scenario` records).
TRACE_FORMAT = "2"


@dataclass
class Trace:
    """A trace as tables: one row per robot per tick (`robots`), per puck per tick the puck
    set was sent (`pucks`: the set at the first tick and at every tick where it changed),
    per event (`events`); the metadata records as dicts of strings."""

    path: str
    robots: "object"
    pucks: "object"
    events: "object"
    scenario: dict = field(default_factory=dict)
    run_end: dict = field(default_factory=dict)
    recording: dict = field(default_factory=dict)

    @property
    def truncated(self):
        """The file has no `run_end` record: its recorder was killed, or the disk filled."""
        return not self.run_end


def _enum_names(proto, name):
    """The value names of enum field `name` of message `proto`, lower-case, by number."""
    enum = proto.DESCRIPTOR.fields_by_name[name].enum_type
    return {v.number: v.name.lower() for v in enum.values}


def load(path):
    """Reads the trace at `path`. Raises ValueError naming the file when it is not a swarmlab
    trace of format 2."""
    import pandas as pd
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path = str(path)
    robots, pucks, events = {}, {"tick": []}, []
    meta = {}
    with open(path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise ValueError(f"{path} is not an MCAP file (no MCAP magic at its start)")
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        try:
            for m in reader.iter_metadata():
                meta[m.name] = dict(m.metadata)
        except Exception:  # a cut file has no summary section; metadata come with messages
            meta = {}
        enums = {}
        for _schema, channel, message, proto in reader.iter_decoded_messages(
            topics=["/robots", "/pucks", "/events"]
        ):
            topic = channel.topic
            if topic == "/robots":
                if not robots:
                    for fd in proto.DESCRIPTOR.fields:
                        robots[fd.name] = []
                        if fd.enum_type is not None:
                            enums[fd.name] = _enum_names(proto, fd.name)
                n = len(proto.id)
                robots["tick"].extend([proto.tick] * n)
                for name, col in robots.items():
                    if name != "tick":
                        col.extend(getattr(proto, name))
            elif topic == "/pucks":
                for p in proto.pucks:
                    pucks["tick"].append(proto.tick)
                    for fd in p.DESCRIPTOR.fields:
                        pucks.setdefault(fd.name, []).append(getattr(p, fd.name))
                    enums.setdefault("puck_color", _enum_names(p, "color"))
            else:
                for e in proto.events:
                    row = {"tick": proto.tick}
                    for fd in e.DESCRIPTOR.fields:
                        row[fd.name] = getattr(e, fd.name)
                    enums.setdefault("kind", _enum_names(e, "kind"))
                    enums.setdefault("event_color", _enum_names(e, "color"))
                    events.append(row)
    fmt = meta.get("recording", meta.get("scenario", {})).get("trace_format")
    if "scenario" not in meta and not robots:
        raise ValueError(f"{path}: no scenario record and no /robots message: not a swarmlab trace")
    if fmt is not None and fmt != TRACE_FORMAT:
        raise ValueError(
            f"{path}: a swarmlab trace of format {fmt}; this reader reads format {TRACE_FORMAT}"
        )

    robots_df = pd.DataFrame(robots)
    for name, names in enums.items():
        if name in robots_df:
            robots_df[name] = robots_df[name].map(names)
    if "id" in robots_df:
        robots_df = robots_df[["tick", "id"] + [c for c in robots_df if c not in ("tick", "id")]]
    pucks_df = pd.DataFrame(pucks)
    if "color" in pucks_df:
        pucks_df["color"] = pucks_df["color"].map(enums["puck_color"])
    events_df = pd.DataFrame(events)
    if len(events_df):
        events_df["kind"] = events_df["kind"].map(enums["kind"])
        for c in ("color", "from", "to"):
            events_df[c] = events_df[c].map(enums["event_color"])
    return Trace(
        path=path,
        robots=robots_df,
        pucks=pucks_df,
        events=events_df,
        scenario=meta.get("scenario", {}),
        run_end=meta.get("run_end", {}),
        recording=meta.get("recording", {}),
    )

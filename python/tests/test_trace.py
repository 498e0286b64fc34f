"""swarmlab.trace.load against `swarm analyze`: the same run read by the stock mcap reader and
the descriptors in the file, and by the Rust analysis, gives the same counts."""

import json

import pytest

from conftest import finish
from swarmlab import trace


def test_the_trace_reader_agrees_with_swarm_analyze(swarm, procs, prefix, tmp_path):
    path = tmp_path / "t.mcap"
    p = procs.start([swarm, "run", "--run-prefix", prefix, "--robots", "10", "--agents", "2",
                     "--steps", "600", "--seed", "5", "--json", "--record", str(path)])
    code, summary, err = finish(p)
    assert code == 0, err
    p = procs.start([swarm, "analyze", "--no-plots", "--out", str(tmp_path / "an"), str(path)])
    code, _, err = finish(p)
    assert code == 0, err
    analysed = json.loads((tmp_path / "an" / "summary.json").read_text())

    t = trace.load(path)
    assert not t.truncated and t.run_end["reason"] == "final"
    assert t.scenario["seed"] == "5" and t.scenario["robots"] == "10"
    assert t.run_end["state_digest"] == analysed["state_digest"] == summary["state_digest"]
    assert sorted(t.robots.tick.unique()) == list(range(601))
    assert len(t.robots) == 601 * 10
    last = t.robots[t.robots.tick == 600].set_index("id")
    for r in analysed["robots"]:
        row = last.loc[r["id"]]
        for key in ("foraged_red", "foraged_green", "changes_to_red", "changes_to_green"):
            assert row[key] == r[key], (r["id"], key)
        assert row["color"] == r["final_color"]
    assert analysed["foraged"] == {"red": int(last.foraged_red.sum()),
                                   "green": int(last.foraged_green.sum())}
    # Every grasp and colour change is an event, and the event rows say so.
    grasps = t.events[t.events.kind == "grasp"]
    assert len(grasps) == sum(analysed["foraged"].values())
    changes = t.events[t.events.kind == "color_change"]
    assert len(changes) == sum(analysed["task_changes"].values())
    assert set(t.pucks.color.unique()) <= {"red", "green"}


def test_a_file_that_is_not_a_trace_is_refused_by_name(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(ValueError, match="junk.mcap is not an MCAP file"):
        trace.load(junk)


def test_swarm_export_tables_load_in_pandas_as_the_trace_reader_reads_them(swarm, procs, prefix,
                                                                          tmp_path):
    pd = pytest.importorskip("pandas")
    path = tmp_path / "t.mcap"
    p = procs.start([swarm, "run", "--run-prefix", prefix, "--robots", "6", "--agents", "2",
                     "--steps", "300", "--seed", "3", "--json", "--record", str(path)])
    code, summary, err = finish(p)
    assert code == 0, err
    tables = {}
    for fmt in ("csv", "parquet"):
        p = procs.start([swarm, "export", str(path), "--format", fmt,
                         "--out", str(tmp_path / fmt)])
        code, _, err = finish(p)
        assert code == 0, err
        read = pd.read_csv if fmt == "csv" else pd.read_parquet
        tables[fmt] = {t: read(tmp_path / fmt / f"{t}.{fmt}")
                       for t in ("robots", "pucks", "events")}
    t = trace.load(path)
    for fmt, (robots, pucks, events) in ((f, tables[f].values()) for f in tables):
        assert len(robots) == 301 * 6, fmt
        last = robots[robots.tick == robots.tick.max()]
        assert int(last.foraged_red.sum()) == summary["foraged"]["red"], fmt
        assert int(last.foraged_green.sum()) == summary["foraged"]["green"], fmt
        assert len(pucks) == len(t.pucks), fmt
        assert (events.kind == "grasp").sum() == (t.events.kind == "grasp").sum(), fmt
    # Parquet keeps the types: counts unsigned, colours as text, absent fields as nulls.
    robots = tables["parquet"]["robots"]
    assert str(robots.foraged_red.dtype) == "uint32"
    assert set(robots.color.unique()) <= {"red", "green"}
    grasps = tables["parquet"]["events"].query("kind == 'grasp'")
    assert grasps.reason.isna().all() and grasps.robot.notna().all()


def test_tracediff_finds_the_same_run_in_two_recordings_and_a_different_seed(swarm, procs, prefix, tmp_path):
    from swarmlab import tracediff

    paths = []
    for k, (seed, flags) in enumerate([("3", []), ("3", []), ("4", [])]):
        path = tmp_path / f"r{k}.mcap"
        p = procs.start([swarm, "run", "--run-prefix", f"{prefix}{k}", "--robots", "6", "--agents", "2",
                         "--steps", "200", "--seed", seed, "-q", "--record", str(path)] + flags)
        code, _, err = finish(p)
        assert code == 0, err
        paths.append(str(path))
    # Two runs of one seed and layout: the same trace but for the recording's own stamps.
    assert tracediff.differences(paths[0], paths[1]) == []
    assert tracediff.main([paths[0], paths[1]]) == 0
    assert tracediff.differences(paths[0], paths[2]), "another seed is another run"
    assert tracediff.main([paths[0], paths[2]]) == 1
    assert tracediff.main([paths[0], str(tmp_path / "missing.mcap")]) == 2

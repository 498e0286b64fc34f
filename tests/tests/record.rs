//! End to end: `swarm run` records a trace by default, through real world-server,
//! robot-agent and recorder processes, and `swarm analyze` on that file alone recomputes
//! what `swarm run --json` printed; a recorder killed mid-run leaves a trace that still
//! analyses, flagged truncated.

use serde_json::Value;
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

use swarmlab_tests::{prefix, setup, Setup};

/// Longest a `swarm` command of these tests may take before it is killed (a hang, not a
/// speed limit).
const LIMIT: Duration = Duration::from_secs(300);

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "failed ({}): {err}", out.status);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn run_json(t: &mut Setup, dir: &Path, extra: &[&str], test: &str) -> Value {
    let mut cmd = t.swarm();
    cmd.args([
        "run",
        "--json",
        "--steps",
        "300",
        "--schedule",
        "0:0.3,150:0.8",
    ])
    .args(["--run-prefix", &prefix(test)])
    .args(extra)
    .current_dir(dir);
    let out = t.output(cmd, LIMIT);
    serde_json::from_str(ok(&out).trim()).unwrap()
}

/// `swarm analyze TRACE --out DIR/OUT`, its output.
fn analyze_into(t: &mut Setup, trace: &Path, out: &str) -> Output {
    let mut cmd = t.swarm();
    cmd.arg("analyze")
        .arg(trace)
        .arg("--out")
        .arg(t.dir.join(out));
    t.output(cmd, LIMIT)
}

fn analyze(t: &mut Setup, trace: &Path) -> Value {
    ok(&analyze_into(t, trace, "analysis"));
    let text = std::fs::read_to_string(t.dir.join("analysis/summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

const SAME: [&str; 12] = [
    "config",
    "engine",
    "ticks",
    "aborted",
    "foraged",
    "task_changes",
    "red_robot_share",
    "robots",
    "agents",
    "commands_rejected",
    "commands_missed",
    "faults",
];

#[test]
fn a_recorded_multi_process_run_analyses_to_its_own_summary() {
    let mut t = setup("mp");
    let dir = t.dir.clone();
    let run = run_json(&mut t, &dir, &["--agents", "4"], "mp");
    // Recorded by default, under runs/ of the working folder.
    let trace = dir.join(run["trace"].as_str().expect("the summary names its trace"));
    assert!(trace.starts_with(dir.join("runs")), "{}", trace.display());
    let a = analyze(&mut t, &trace);
    for key in SAME {
        if key == "faults" {
            // Kills are counted by the launcher, not in traces.
            let (mut x, y) = (a[key].clone(), &run[key]);
            x["kills"] = y["kills"].clone();
            assert_eq!(&x, y, "faults");
            continue;
        }
        assert_eq!(
            a[key], run[key],
            "{key} differs between the trace and swarm run --json"
        );
    }
    let rec = &a["recording"];
    assert_eq!(rec["truncated"], false);
    assert_eq!(rec["gaps"].as_array().unwrap().len(), 0, "no sample lost");
    assert_eq!(rec["ended"], "final");
    assert_eq!(rec["first_tick"], 0);
    assert_eq!(rec["events_match_counters"], true);
    assert_eq!(
        a["state_digest"], run["state_digest"],
        "the world's final trace sample carries its digest"
    );
    for fig in ["fig2-foraged.png", "fig5-red-robot-share.svg", "summary.md"] {
        assert!(dir.join("analysis").join(fig).is_file(), "{fig}");
    }
}

#[test]
fn an_in_process_recording_carries_the_digest() {
    let mut t = setup("inproc");
    let dir = t.dir.clone();
    let trace = dir.join("t.mcap");
    let run = run_json(
        &mut t,
        &dir,
        &["--in-process", "--record", trace.to_str().unwrap()],
        "inproc",
    );
    assert_eq!(run["trace"].as_str().unwrap(), trace.to_str().unwrap());
    let a = analyze(&mut t, &trace);
    for key in SAME {
        assert_eq!(a[key], run[key], "{key}");
    }
    assert_eq!(a["state_digest"], run["state_digest"]);
    robots_are_columns_of_the_run(&trace, &run);
    // --no-record writes nothing.
    let none = dir.join("none");
    std::fs::create_dir_all(&none).unwrap();
    let run = run_json(&mut t, &none, &["--in-process", "--no-record"], "norec");
    assert!(run.get("trace").is_none());
    assert!(!none.join("runs").exists());
}

/// Every `/robots` message of `trace`, read as plain JSON (as a reader without this
/// project's code does), is one array per field with one element per robot, and the last
/// one holds the run's totals.
fn robots_are_columns_of_the_run(trace: &Path, run: &Value) {
    let bytes = std::fs::read(trace).unwrap();
    let robots = run["robots"].as_array().unwrap();
    let mut last = None;
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/robots" {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(v["tick"].as_u64(), Some(m.log_time / 10_000_000));
        for c in swarmlab_trace::messages::ROBOT_COLUMNS {
            assert_eq!(v[c].as_array().map(Vec::len), Some(robots.len()), "{c}");
        }
        // The project's reader turns it back into rows.
        let rows = swarmlab_trace::messages::RobotsIn::from_json(&m.data).unwrap();
        assert_eq!(rows.robots.len(), robots.len());
        last = Some(v);
        n += 1;
    }
    assert_eq!(n, 301, "one message per tick, 0..=300");
    let last = last.unwrap();
    let sum = |col: &str, k: usize| -> u64 {
        last[col]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p[k].as_u64().unwrap())
            .sum()
    };
    assert_eq!(sum("foraged", 0), run["foraged"]["red"].as_u64().unwrap());
    assert_eq!(sum("foraged", 1), run["foraged"]["green"].as_u64().unwrap());
    assert_eq!(
        sum("changes_to", 0),
        run["task_changes"]["to_red"].as_u64().unwrap()
    );
    for (i, r) in robots.iter().enumerate() {
        assert_eq!(last["id"][i], r["id"]);
        assert_eq!(last["color"][i], r["final_color"]);
    }
}

/// A trace of a two-robot scenario whose `/robots` messages are `messages` (tick, JSON).
fn handmade_trace(path: &Path, messages: &[(u64, String)]) {
    let config = swarmlab_services::Scenario {
        robots: Some(2),
        pucks: Some(2),
        steps: Some(2),
        ..swarmlab_services::Scenario::default()
    }
    .validate()
    .unwrap();
    let meta = swarmlab_trace::TraceMeta {
        config,
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
    };
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let schema = swarmlab_trace::schema::robots().to_string();
    let schema = w
        .add_schema(
            swarmlab_trace::schema::ROBOTS,
            "jsonschema",
            schema.as_bytes(),
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/robots", "json", &Default::default())
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "scenario".into(),
        metadata: swarmlab_trace::writer::scenario_metadata(&meta),
    })
    .unwrap();
    for (tick, json) in messages {
        let t = tick * 10_000_000;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: *tick as u32,
                log_time: t,
                publish_time: t,
            },
            json.as_bytes(),
        )
        .unwrap();
    }
    w.finish().unwrap();
}

/// Two robots at `tick`, in the column form; `x` with only `xs` entries.
fn robots_json(tick: u64, xs: &str) -> String {
    format!(
        concat!(
            r#"{{"tick":{},"id":[0,1],"x":[{}],"y":[0.5,-0.5],"heading":[0.1,0.2],"#,
            r#""odometry":[0.0,0.0],"color":["red","green"],"behaviour":["idle","idle"],"#,
            r#""online":[true,true],"blocked":[false,false],"foraged":[[0,0],[0,0]],"#,
            r#""changes_to":[[0,0],[0,0]],"rejected":[0,0],"missed":[0,0],"#,
            r#""shares":[[0.5,0.5],[0.5,0.5]],"scores":[[1.0,1.0],[1.0,1.0]],"#,
            r#""thresholds":[[0.5,0.5],[0.5,0.5]],"shots":[0,0]}}"#
        ),
        tick, xs
    )
}

#[test]
fn analyze_names_the_column_of_a_ragged_robots_message() {
    let mut t = setup("ragged");
    let dir = t.dir.clone();
    // One ragged message among good ones: analysed without it, and the summary says why.
    let some = dir.join("some.mcap");
    handmade_trace(
        &some,
        &[
            (0, robots_json(0, "1.0,2.0")),
            (1, robots_json(1, "1.0")),
            (2, robots_json(2, "1.5,2.5")),
        ],
    );
    let a = analyze(&mut t, &some);
    let rec = &a["recording"];
    assert_eq!(rec["undecodable"], 1);
    let why = rec["decode_error"].as_str().unwrap();
    assert!(
        why.contains("/robots") && why.contains("tick 1") && why.contains("`x`"),
        "{why}"
    );
    let md = std::fs::read_to_string(dir.join("analysis/summary.md")).unwrap();
    assert!(md.contains("`x`"), "{md}");
    // Nothing decodable: the file is refused with the reason.
    let none = dir.join("none.mcap");
    handmade_trace(&none, &[(0, robots_json(0, "1.0,2.0,3.0"))]);
    let out = analyze_into(&mut t, &none, "b");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("none.mcap")
            && err.contains("tick 0")
            && err.contains("column `x` has 3 entries"),
        "{err}"
    );
}

#[test]
fn a_killed_recorder_leaves_a_trace_that_still_analyses() {
    let mut t = setup("kill");
    let trace = t.dir.join("k.mcap");
    let mut world = t.world();
    world.args(["--agents", "1", "--steps", "100000", "--expect-recorder"]);
    let world = t.spawn(world);
    let agent = t.agent(0);
    let agent = t.spawn(agent);
    let mut rec = t.swarm();
    rec.args(["record", "--run", &t.prefix, "--quiet", "--out"])
        .arg(&trace);
    let rec = t.spawn(rec);
    // Let it record a few simulated seconds (chunks close every 100 ticks and every second).
    wait_for_size(&trace, 200_000);
    let now = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(t.wait_for_tick(now + 50, LIMIT), "the world goes on");
    t.procs.signal(rec, libc::SIGKILL);
    t.procs.wait(rec, LIMIT);
    // The world goes on without the recorder; stop it.
    t.procs.signal(world, libc::SIGINT);
    t.procs.wait(world, LIMIT);
    t.procs.wait(agent, LIMIT);
    let a = analyze(&mut t, &trace);
    let rec = &a["recording"];
    assert_eq!(rec["truncated"], true);
    assert!(rec["ended"].is_null());
    assert!(a["ticks"].as_u64().unwrap() >= 100, "{}", a["ticks"]);
    assert_eq!(rec["gaps"].as_array().unwrap().len(), 0);
    let md = std::fs::read_to_string(t.dir.join("analysis/summary.md")).unwrap();
    assert!(md.contains("TRUNCATED"), "{md}");
}

#[test]
fn analyze_refuses_a_file_that_is_not_a_trace_by_name() {
    let mut t = setup("garbage");
    let junk = t.dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let out = analyze_into(&mut t, &junk, "a");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("junk.mcap") && err.contains("not an MCAP file"),
        "{err}"
    );
}

fn wait_for_size(path: &Path, bytes: u64) {
    let until = Instant::now() + Duration::from_secs(30);
    while std::fs::metadata(path).map(|m| m.len()).unwrap_or(0) < bytes {
        assert!(Instant::now() < until, "{} stays small", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_stopped_recorder_finishes_its_file_and_a_resumed_one_continues() {
    let mut t = setup("resume");
    let (first, second) = (t.dir.join("first.mcap"), t.dir.join("second.mcap"));
    let mut world = t.world();
    world.args(["--agents", "1", "--steps", "10000000", "--expect-recorder"]);
    let world = t.spawn(world);
    let agent = t.agent(0);
    let agent = t.spawn(agent);
    let record = |t: &mut Setup, out: &Path, resume: bool| {
        let mut cmd = t.swarm();
        cmd.args(["record", "--run", &t.prefix, "--quiet", "--out"])
            .arg(out);
        if resume {
            cmd.arg("--resume");
        }
        t.spawn(cmd)
    };
    let a = record(&mut t, &first, false);
    wait_for_size(&first, 100_000);
    t.procs.signal(a, libc::SIGTERM);
    let out = t.procs.wait(a, LIMIT);
    assert_eq!(out.status.code(), Some(130), "stopped by a signal");
    let b = record(&mut t, &second, true);
    wait_for_size(&second, 100_000);
    // The world ends the run: the resumed recorder gets the final sample and exits 0.
    t.procs.signal(world, libc::SIGINT);
    assert!(t.procs.wait(b, LIMIT).status.success());
    t.procs.wait(world, LIMIT);
    t.procs.wait(agent, LIMIT);
    let a1 = analyze(&mut t, &first);
    assert_eq!(a1["recording"]["ended"], "interrupted");
    assert_eq!(a1["recording"]["truncated"], false);
    let a2 = analyze(&mut t, &second);
    let rec = &a2["recording"];
    assert_eq!(rec["ended"], "final");
    assert!(rec["first_tick"].as_u64().unwrap() > a1["ticks"].as_u64().unwrap());
    assert_eq!(rec["gaps"].as_array().unwrap().len(), 0);
    assert_eq!(rec["events_match_counters"], true);
}

//! End to end: `swarm run` records a trace by default, through real world-server,
//! robot-agent and recorder processes, and `swarm analyze` on that file alone recomputes
//! what `swarm run --json` printed; a recorder killed mid-run leaves a trace that still
//! analyses, flagged truncated.

use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::RowAccessor;
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor};
use serde_json::Value;
use std::collections::BTreeMap;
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
    // With the Foxglove scene drawn into the file (`--scene`; not the default).
    let run = run_json(&mut t, &dir, &["--agents", "4", "--scene"], "mp");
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
    every_topic_decodes_from_its_descriptors(&trace, &run, true);
    // The same seed again: the same message data on every topic, byte for byte (only the
    // metadata's start time and the chunking may differ).
    let again = dir.join("again.mcap");
    run_json(
        &mut t,
        &dir,
        &[
            "--agents",
            "4",
            "--scene",
            "--record",
            again.to_str().unwrap(),
        ],
        "mp2",
    );
    let (a, b) = (message_data(&trace), message_data(&again));
    assert_eq!(a.len(), b.len(), "messages");
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            x, y,
            "{} at {} differs between two runs of the seed",
            x.0, x.1
        );
    }
    for topic in swarmlab_trace::TOPICS {
        assert!(a.iter().any(|m| m.0 == topic), "{topic}");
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
    // Without --scene: the file holds no scene.
    every_topic_decodes_from_its_descriptors(&trace, &run, false);
    info_and_export_describe_the_run(&mut t, &trace, &run);
    // --no-record writes nothing.
    let none = dir.join("none");
    std::fs::create_dir_all(&none).unwrap();
    let run = run_json(&mut t, &none, &["--in-process", "--no-record"], "norec");
    assert!(run.get("trace").is_none());
    // -q prints nothing on a clean run, and nothing is recorded with --no-record.
    let mut cmd = t.swarm();
    cmd.args(["run", "-q", "--in-process", "--no-record", "--steps", "20"])
        .current_dir(&none);
    let out = t.output(cmd, LIMIT);
    assert_eq!(ok(&out), "", "-q prints no summary");
    assert!(!none.join("runs").exists());
}

/// Every message of every topic of `trace`, decoded with a protobuf reader built only from
/// the descriptors embedded in the file (as a reader without this project's code does):
/// topic → messages, in file order.
fn decode_with_embedded_schemas(trace: &Path) -> BTreeMap<String, Vec<DynamicMessage>> {
    let bytes = std::fs::read(trace).unwrap();
    let mut out: BTreeMap<String, Vec<DynamicMessage>> = BTreeMap::new();
    let mut pools: BTreeMap<u16, MessageDescriptor> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(
            m.channel.message_encoding, "protobuf",
            "{}",
            m.channel.topic
        );
        let desc = pools.entry(m.channel.id).or_insert_with(|| {
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            assert_eq!(schema.encoding, "protobuf", "{}", m.channel.topic);
            let pool = DescriptorPool::decode(&schema.data[..]).unwrap();
            pool.get_message_by_name(&schema.name)
                .unwrap_or_else(|| panic!("{} not in its own descriptor set", schema.name))
        });
        let msg = DynamicMessage::decode(desc.clone(), &m.data[..])
            .unwrap_or_else(|e| panic!("{} at {}: {e}", m.channel.topic, m.log_time));
        out.entry(m.channel.topic.clone()).or_default().push(msg);
    }
    out
}

fn field(m: &DynamicMessage, name: &str) -> prost_reflect::Value {
    m.get_field_by_name(name)
        .unwrap_or_else(|| panic!("no field {name}"))
        .into_owned()
}

fn list(m: &DynamicMessage, name: &str) -> Vec<prost_reflect::Value> {
    field(m, name).as_list().unwrap().to_vec()
}

/// Every topic of `trace` decodes from its embedded descriptors alone: `/robots` is one
/// column per field with one element per robot (the last message holds the run's totals),
/// `/pucks` and `/events` are there, and when `scene`, `/scene` (one entity per robot at
/// tick 0) and `/transforms` (one frame per robot); without it, neither.
fn every_topic_decodes_from_its_descriptors(trace: &Path, run: &Value, scene: bool) {
    let topics = decode_with_embedded_schemas(trace);
    let names: Vec<&str> = topics.keys().map(String::as_str).collect();
    if scene {
        assert_eq!(
            names,
            ["/events", "/pucks", "/robots", "/scene", "/transforms"]
        );
    } else {
        assert_eq!(names, ["/events", "/pucks", "/robots"]);
    }
    let robots = run["robots"].as_array().unwrap();
    let ticks = &topics["/robots"];
    assert_eq!(ticks.len(), 301, "one message per tick, 0..=300");
    for (k, m) in ticks.iter().enumerate() {
        assert_eq!(field(m, "tick").as_u64(), Some(k as u64));
        for c in swarmlab_trace::proto::Robots::default().column_lengths() {
            assert_eq!(list(m, c.0).len(), robots.len(), "{}", c.0);
        }
    }
    let last = ticks.last().unwrap();
    let sum = |col: &str| -> u64 {
        list(last, col)
            .iter()
            .map(|v| v.as_u32().unwrap() as u64)
            .sum()
    };
    assert_eq!(sum("foraged_red"), run["foraged"]["red"].as_u64().unwrap());
    assert_eq!(
        sum("foraged_green"),
        run["foraged"]["green"].as_u64().unwrap()
    );
    assert_eq!(
        sum("changes_to_red"),
        run["task_changes"]["to_red"].as_u64().unwrap()
    );
    let colors = list(last, "color");
    for (i, r) in robots.iter().enumerate() {
        assert_eq!(
            list(last, "id")[i].as_u32().map(u64::from),
            r["id"].as_u64()
        );
        let name = if colors[i].as_enum_number() == Some(0) {
            "red"
        } else {
            "green"
        };
        assert_eq!(name, r["final_color"]);
    }
    let pucks = &topics["/pucks"][0];
    assert_eq!(
        list(pucks, "pucks").len(),
        run["config"]["pucks"].as_u64().unwrap() as usize
    );
    assert!(!topics["/events"].is_empty());
    if !scene {
        return;
    }
    let scene = &topics["/scene"][0];
    let ids: Vec<String> = list(scene, "entities")
        .iter()
        .map(|e| {
            e.as_message()
                .unwrap()
                .get_field_by_name("id")
                .unwrap()
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    for r in robots {
        let id = format!("robot_{}", r["id"]);
        assert_eq!(
            ids.iter().filter(|i| **i == id).count(),
            1,
            "{id} in {ids:?}"
        );
    }
    assert!(ids.contains(&"arena".to_string()));
    let puck_slots = ids.iter().filter(|i| i.starts_with("puck_")).count();
    assert_eq!(puck_slots as u64, run["config"]["pucks"].as_u64().unwrap());
    let tf = topics["/transforms"].last().unwrap();
    assert_eq!(list(tf, "transforms").len(), robots.len());
    // The final tick is drawn.
    let first = list(tf, "transforms")[0].as_message().unwrap().clone();
    let ts = field(&first, "timestamp");
    // Foxglove's time is google.protobuf.Timestamp.
    let sec = field(ts.as_message().unwrap(), "seconds").as_i64().unwrap();
    assert_eq!(sec, 3, "the last transforms are at tick 300, 3 s");
}

/// `swarm info --json` and `swarm export` on a fresh trace: the topics, ticks and
/// scenario; one CSV row per robot per tick, every puck set, every event.
fn info_and_export_describe_the_run(t: &mut Setup, trace: &Path, run: &Value) {
    let mut cmd = t.swarm();
    cmd.args(["info", "--json"]).arg(trace);
    let info: Value = serde_json::from_str(ok(&t.output(cmd, LIMIT)).trim()).unwrap();
    assert_eq!(info["format"], 2);
    assert_eq!(info["truncated"], false);
    assert_eq!(
        (info["first_tick"].clone(), info["last_tick"].clone()),
        (0.into(), 300.into())
    );
    assert_eq!(info["ticks"], 301);
    assert_eq!(info["simulated_seconds"], 3.0);
    assert_eq!(info["scenario"]["seed"], run["config"]["seed"].to_string());
    assert_eq!(info["run_end"]["reason"], "final");
    assert!(info["recording"]["started_utc"]
        .as_str()
        .unwrap()
        .ends_with('Z'));
    let topics = info["topics"].as_array().unwrap();
    let robots = topics.iter().find(|t| t["topic"] == "/robots").unwrap();
    assert_eq!(robots["messages"], 301);
    assert_eq!(robots["schema"], "swarmlab.Robots");
    assert_eq!(robots["message_encoding"], "protobuf");
    assert!(
        topics.iter().all(|t| t["topic"] != "/scene"),
        "recorded without --scene"
    );
    let bytes = std::fs::metadata(trace).unwrap().len();
    assert_eq!(info["bytes"], bytes);
    // The text form says the same.
    let mut cmd = t.swarm();
    cmd.arg("info").arg(trace);
    let text = ok(&t.output(cmd, LIMIT));
    assert!(
        text.contains("0..=300 (301 ticks, 3.00 s simulated)"),
        "{text}"
    );
    assert!(text.contains("swarmlab.Robots"), "{text}");
    assert!(!text.contains("foxglove.FrameTransforms"), "{text}");

    let out = t.dir.join("tables");
    let mut cmd = t.swarm();
    cmd.args(["export", "--format", "csv", "--out"])
        .arg(&out)
        .arg(trace);
    ok(&t.output(cmd, LIMIT));
    let robots = std::fs::read_to_string(out.join("robots.csv")).unwrap();
    let n = run["robots"].as_array().unwrap().len();
    let lines: Vec<&str> = robots.lines().collect();
    assert_eq!(
        lines.len(),
        1 + 301 * n,
        "a header and a row per robot per tick"
    );
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header.len(), 23);
    assert!(lines.iter().all(|l| l.split(',').count() == 23));
    // The last tick's rows hold the run's totals.
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let foraged: u64 = lines[lines.len() - n..]
        .iter()
        .map(|l| {
            l.split(',')
                .nth(col("foraged_red"))
                .unwrap()
                .parse::<u64>()
                .unwrap()
        })
        .sum();
    assert_eq!(foraged, run["foraged"]["red"].as_u64().unwrap());
    let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let grasps = events
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("grasp"))
        .count();
    assert!(grasps as u64 >= run["foraged"]["red"].as_u64().unwrap());
    let pucks = std::fs::read_to_string(out.join("pucks.csv")).unwrap();
    assert!(
        pucks.starts_with("tick,id,color,x_m,y_m\n0,"),
        "{}",
        &pucks[..60]
    );

    // Parquet: the same tables, the same columns, the same rows, read back by the parquet
    // crate's own reader.
    let pq = t.dir.join("parquet");
    let mut cmd = t.swarm();
    cmd.args(["export", "--format", "parquet", "--out"])
        .arg(&pq)
        .arg(trace);
    ok(&t.output(cmd, LIMIT));
    let csv_rows = |name: &str| {
        std::fs::read_to_string(out.join(format!("{name}.csv")))
            .unwrap()
            .lines()
            .count()
            - 1
    };
    for name in ["robots", "pucks", "events"] {
        let csv = std::fs::read_to_string(out.join(format!("{name}.csv"))).unwrap();
        let header: Vec<String> = csv
            .lines()
            .next()
            .unwrap()
            .split(',')
            .map(String::from)
            .collect();
        let file = std::fs::File::open(pq.join(format!("{name}.parquet"))).unwrap();
        let reader = SerializedFileReader::new(file).unwrap();
        let meta = reader.metadata().file_metadata();
        assert_eq!(meta.num_rows() as usize, csv_rows(name), "{name}: rows");
        let columns: Vec<String> = meta
            .schema_descr()
            .columns()
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        assert_eq!(columns, header, "{name}: the columns of the CSV table");
    }
    // The last tick's rows hold the run's totals, as in the CSV.
    let file = std::fs::File::open(pq.join("robots.parquet")).unwrap();
    let reader = SerializedFileReader::new(file).unwrap();
    let red: u64 = reader
        .get_row_iter(None)
        .unwrap()
        .map(|row| row.unwrap())
        .filter(|row| row.get_long(0).unwrap() == 300)
        .map(|row| row.get_uint(10).unwrap() as u64)
        .sum();
    assert_eq!(red, run["foraged"]["red"].as_u64().unwrap());
}

/// The message data of every topic of `trace`: topic, log time, sequence, bytes.
fn message_data(trace: &Path) -> Vec<(String, u64, u32, Vec<u8>)> {
    let bytes = std::fs::read(trace).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.log_time,
                m.sequence,
                m.data.into_owned(),
            )
        })
        .collect()
}

/// A trace of a two-robot scenario whose `/robots` messages are `messages` (tick,
/// protobuf bytes).
fn handmade_trace(path: &Path, messages: &[(u64, Vec<u8>)]) {
    let config = swarmlab_protocol::Scenario {
        robots: Some(2),
        pucks: Some(2),
        steps: Some(2),
        ..swarmlab_protocol::Scenario::default()
    }
    .validate()
    .unwrap();
    let meta = swarmlab_trace::TraceMeta {
        config,
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: "2026-01-01T00:00:00Z".into(),
    };
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let schema = w
        .add_schema(
            swarmlab_trace::schema::ROBOTS,
            "protobuf",
            &swarmlab_trace::schema::swarmlab_descriptor_set(),
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/robots", "protobuf", &Default::default())
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "scenario".into(),
        metadata: swarmlab_trace::writer::scenario_metadata(&meta),
    })
    .unwrap();
    for (tick, data) in messages {
        let t = tick * 10_000_000;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: *tick as u32,
                log_time: t,
                publish_time: t,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

/// Two robots at `tick`, in the column form; `x_mm` with only `xs` entries.
fn robots_message(tick: u64, xs: &[i32]) -> Vec<u8> {
    use prost::Message;
    fn two<T: Clone>(v: T) -> Vec<T> {
        vec![v; 2]
    }
    swarmlab_trace::proto::Robots {
        tick,
        id: vec![0, 1],
        x_mm: xs.to_vec(),
        y_mm: vec![500, -500],
        heading_mrad: vec![100, 200],
        odometry_mm: two(0),
        color: vec![0, 1],
        behaviour: two(4),
        online: two(true),
        blocked: two(false),
        foraged_red: two(0),
        foraged_green: two(0),
        changes_to_red: two(0),
        changes_to_green: two(0),
        rejected: two(0),
        missed: two(0),
        shares_red: two(0.5),
        shares_green: two(0.5),
        scores_red: two(1.0),
        scores_green: two(1.0),
        thresholds_red: two(0.5),
        thresholds_green: two(0.5),
        shots: two(0),
    }
    .encode_to_vec()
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
            (0, robots_message(0, &[1000, 2000])),
            (1, robots_message(1, &[1000])),
            (2, robots_message(2, &[1500, 2500])),
        ],
    );
    let a = analyze(&mut t, &some);
    let rec = &a["recording"];
    assert_eq!(rec["undecodable"], 1);
    let why = rec["decode_error"].as_str().unwrap();
    assert!(
        why.contains("/robots") && why.contains("tick 1") && why.contains("`x_mm`"),
        "{why}"
    );
    let md = std::fs::read_to_string(dir.join("analysis/summary.md")).unwrap();
    assert!(md.contains("`x_mm`"), "{md}");
    // Nothing decodable: the file is refused with the reason.
    let none = dir.join("none.mcap");
    handmade_trace(&none, &[(0, robots_message(0, &[1000, 2000, 3000]))]);
    let out = analyze_into(&mut t, &none, "b");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("none.mcap")
            && err.contains("tick 0")
            && err.contains("column `x_mm` has 3 entries"),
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
    // Let it record a few simulated seconds (chunks close every 300 ticks and every second).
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
    let w = swarmlab_tests::stderr(&t.procs.wait(world, LIMIT));
    t.procs.wait(agent, LIMIT);
    // The first recorder's last acknowledgement detached it: the world published nothing
    // until the second attached.
    assert!(
        w.contains("the recorder finished its file; going on without it"),
        "{w}"
    );
    assert_eq!(w.matches("recorder attached at tick").count(), 2, "{w}");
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

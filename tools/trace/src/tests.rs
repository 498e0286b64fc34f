//! Round trips of the recorder core: every message type written with [`TraceWriter`] into
//! memory, read back with the MCAP crate, with a protobuf reader built only from the
//! descriptors embedded in the file, and with the analysis reader, and compared.

use super::messages::{EventJson, PuckJson, PucksIn, RobotJson, RobotsIn};
use super::writer::{RecorderOptions, RunEnd, TickSample, TraceMeta, TraceWriter, TICK_NS};
use crate::read::{read_trace_bytes, ReadError};
use prost_reflect::{DescriptorPool, DynamicMessage, ReflectMessage, Value};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;
use swarmlab_protocol::{
    Color, Config, ModelReport, PuckRecord, Rejection, RobotRecord, Scenario, Tick, TraceEvent,
    TraceEventKind,
};

fn config() -> Config {
    Scenario {
        robots: Some(2),
        pucks: Some(2),
        steps: Some(4),
        schedule: Some("0:0.5,2:1".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap()
}

fn robot(id: u32, color: Color, behaviour: u8, x: f64) -> RobotRecord {
    RobotRecord {
        x,
        y: -1.25,
        heading: 0.5,
        odometry: 3.0,
        robot: id,
        color: color.to_wire(),
        behaviour,
        online: 1,
        blocked: (id == 1) as u8,
        foraged: [id, 2],
        changes_to: [1, id],
        rejected: 4,
        missed: 5,
        report: ModelReport {
            shares: [0.25, 0.75],
            scores: [0.5, 1.5],
            thresholds: [0.375, 0.625],
            shots: 7,
        },
    }
}

fn every_event() -> Vec<TraceEvent> {
    let blank = TraceEvent::default();
    vec![
        TraceEvent {
            kind: TraceEventKind::Grasp as u8,
            color: Color::Red.to_wire(),
            robot: 1,
            a: 10,
            b: 11,
            x: 2.5,
            y: -3.5,
            ..blank
        },
        TraceEvent {
            kind: TraceEventKind::ColorChange as u8,
            color: Color::Green.to_wire(),
            robot: 0,
            a: Color::Red.to_wire() as u32,
            ..blank
        },
        TraceEvent {
            kind: TraceEventKind::ScheduleChange as u8,
            a: 3,
            value: 0.75,
            ..blank
        },
        TraceEvent {
            kind: TraceEventKind::PuckRecolored as u8,
            color: Color::Red.to_wire(),
            a: 4,
            b: 12,
            x: 1.0,
            y: 2.0,
            ..blank
        },
        TraceEvent {
            kind: TraceEventKind::Rejected as u8,
            robot: 1,
            a: Rejection::PuckTooFar.code(),
            ..blank
        },
        TraceEvent::agent(TraceEventKind::AgentJoined, 0, 0, 0),
        TraceEvent::agent(TraceEventKind::AgentLeft, 1, 1, 1),
        TraceEvent::agent(TraceEventKind::DeadlineMissed, 1, 1, 1),
        TraceEvent { kind: 200, ..blank },
    ]
}

fn expected_events() -> Vec<EventJson> {
    vec![
        EventJson::Grasp {
            robot: 1,
            puck: 10,
            color: Color::Red,
            replacement: 11,
            x: 2.5,
            y: -3.5,
        },
        EventJson::ColorChange {
            robot: 0,
            from: Color::Red,
            to: Color::Green,
        },
        EventJson::ScheduleChange {
            red_share: 0.75,
            recolored: 3,
        },
        EventJson::PuckRecolored {
            old: 4,
            new: 12,
            color: Color::Red,
            x: 1.0,
            y: 2.0,
        },
        EventJson::Rejected {
            robot: 1,
            reason: Cow::Borrowed("puck_too_far"),
        },
        EventJson::AgentJoined {
            agent: 0,
            first_robot: 0,
            last_robot: 0,
        },
        EventJson::AgentLeft {
            agent: 1,
            first_robot: 1,
            last_robot: 1,
        },
        EventJson::DeadlineMissed {
            agent: 1,
            first_robot: 1,
            last_robot: 1,
        },
        EventJson::Unknown { code: 200 },
    ]
}

fn pucks(x: f32) -> Vec<PuckRecord> {
    vec![
        PuckRecord {
            id: 10,
            color: Color::Red.to_wire(),
            pad: [0; 3],
            x,
            y: 1.5,
        },
        PuckRecord {
            id: 4,
            color: Color::Green.to_wire(),
            pad: [0; 3],
            x: -2.0,
            y: 0.25,
        },
    ]
}

/// The trace metadata of the sample scenario.
fn sample_meta() -> TraceMeta {
    TraceMeta {
        config: config(),
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: "2026-06-15T04:30:00Z".into(),
    }
}

/// The default options with the scene drawn into the file (`swarm record --scene`).
fn with_scene() -> RecorderOptions {
    RecorderOptions {
        scene: true,
        ..RecorderOptions::default()
    }
}

/// A trace writer of the sample scenario into memory.
fn memory_writer(options: RecorderOptions) -> TraceWriter<Cursor<Vec<u8>>> {
    TraceWriter::new(Cursor::new(Vec::new()), &sample_meta(), options).unwrap()
}

/// Writes ticks 0..=2: the pucks change at tick 2 only; every event at tick 1.
fn write_sample_trace(options: RecorderOptions) -> Vec<u8> {
    let mut w = memory_writer(options);
    let robots = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)];
    let events = every_event();
    let (p0, p2) = (pucks(0.5), pucks(0.75));
    for (tick, p, e) in [
        (0u64, &p0, &events[..0]),
        (1, &p0, &events[..]),
        (2, &p2, &events[..0]),
    ] {
        w.write_tick(&TickSample {
            seq: tick,
            tick: Tick(tick),
            robots: &robots,
            pucks: Some(p),
            events: Some(e),
        })
        .unwrap();
    }
    let end = RunEnd {
        reason: "final".into(),
        state_digest: Some("abc".into()),
        ticks_per_second: Some(1234.5),
        input_gaps: 0,
    };
    let (stats, out) = w.finish(&end).unwrap();
    assert_eq!(stats.ticks, 3);
    out.into_inner()
}

/// Topic → (sequence, log time, data), in file order.
type ByTopic = BTreeMap<String, Vec<(u32, u64, Vec<u8>)>>;

fn by_topic(bytes: &[u8]) -> ByTopic {
    let mut out = ByTopic::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        out.entry(m.channel.topic.clone()).or_default().push((
            m.sequence,
            m.log_time,
            m.data.into_owned(),
        ));
    }
    out
}

/// Every message of `bytes` decoded with a reflection reader built from the descriptor set
/// its channel's schema embeds (no code generated from our types): topic → messages.
fn reflect(bytes: &[u8]) -> BTreeMap<String, Vec<DynamicMessage>> {
    let mut out: BTreeMap<String, Vec<DynamicMessage>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "protobuf");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "protobuf");
        let pool = DescriptorPool::decode(&schema.data[..]).unwrap();
        let desc = pool.get_message_by_name(&schema.name).unwrap();
        let msg = DynamicMessage::decode(desc, &m.data[..]).unwrap();
        out.entry(m.channel.topic.clone()).or_default().push(msg);
    }
    out
}

fn get(m: &DynamicMessage, name: &str) -> Value {
    m.get_field_by_name(name)
        .unwrap_or_else(|| panic!("no field {name} in {}", m.descriptor().full_name()))
        .into_owned()
}

fn list(m: &DynamicMessage, name: &str) -> Vec<Value> {
    get(m, name).as_list().unwrap().to_vec()
}

#[test]
fn every_message_type_round_trips() {
    let bytes = write_sample_trace(RecorderOptions {
        scene_every: 1,
        ..with_scene()
    });
    let topics = by_topic(&bytes);
    let robots = &topics["/robots"];
    assert_eq!(robots.len(), 3);
    let want = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)]
        .map(|r| RobotJson::from_record(&r));
    for (k, (seq, time, data)) in robots.iter().enumerate() {
        assert_eq!((*seq, *time), (k as u32, k as u64 * TICK_NS));
        let msg = RobotsIn::decode(data).unwrap();
        assert_eq!(msg.tick, Tick(k as u64));
        assert_eq!(msg.robots, want);
    }
    // Pucks: at the first tick and when they changed (tick 2), not at tick 1.
    let p = &topics["/pucks"];
    assert_eq!(p.iter().map(|m| m.0).collect::<Vec<_>>(), vec![0, 2]);
    let last = PucksIn::decode(&p[1].2).unwrap();
    let want_pucks: Vec<PuckJson> = pucks(0.75).iter().map(PuckJson::from_record).collect();
    assert_eq!(last.pucks, want_pucks);
    // Events: at the first tick (empty) and at tick 1, not at the empty tick 2.
    let e = &topics["/events"];
    assert_eq!(e.iter().map(|m| m.0).collect::<Vec<_>>(), vec![0, 1]);
    let events = crate::messages::EventsIn::decode(&e[1].2).unwrap();
    assert_eq!(events.events, expected_events());

    // The same bytes as a reader with only the embedded descriptors sees them: field names
    // and values at face value (what a plot path like `/robots.x_mm[1]` reads).
    let dynamic = reflect(&bytes);
    let r = &dynamic["/robots"][1];
    assert_eq!(get(r, "tick").as_u64(), Some(1));
    let ints = |name: &str| -> Vec<i64> {
        list(r, name)
            .iter()
            .map(|v| match v {
                Value::I32(i) => *i as i64,
                Value::U32(u) => *u as i64,
                Value::EnumNumber(n) => *n as i64,
                other => panic!("{name}: {other:?}"),
            })
            .collect()
    };
    assert_eq!(ints("id"), [0, 1]);
    assert_eq!(ints("x_mm"), [1000, 2500]);
    assert_eq!(ints("y_mm"), [-1250, -1250]);
    assert_eq!(ints("heading_mrad"), [500, 500]);
    assert_eq!(ints("odometry_mm"), [3000, 3000]);
    assert_eq!(ints("color"), [0, 1]);
    assert_eq!(ints("behaviour"), [3, 1]);
    assert_eq!(ints("foraged_red"), [0, 1]);
    assert_eq!(ints("foraged_green"), [2, 2]);
    assert_eq!(list(r, "blocked"), [Value::Bool(false), Value::Bool(true)]);
    assert_eq!(list(r, "thresholds_green")[0], Value::F32(0.625));
    let desc = r.descriptor();
    let color = desc.get_field_by_name("color").unwrap();
    let names: Vec<String> = color
        .kind()
        .as_enum()
        .unwrap()
        .values()
        .map(|v| v.name().to_string())
        .collect();
    assert_eq!(names, ["RED", "GREEN"]);
    // Every column the prost struct writes is in the descriptor, under its name.
    let columns = crate::proto::Robots::default().column_lengths();
    assert_eq!(desc.fields().count(), columns.len() + 1);
    for (c, _) in columns {
        assert!(desc.get_field_by_name(c).is_some(), "{c}");
    }
    let ev = &dynamic["/events"][1];
    let evs = list(ev, "events");
    assert_eq!(evs.len(), expected_events().len());
    let grasp = evs[0].as_message().unwrap();
    assert_eq!(get(grasp, "kind"), Value::EnumNumber(1));
    assert_eq!(get(grasp, "replacement"), Value::U32(11));
    assert_eq!(get(grasp, "x_mm"), Value::I32(2500));
    let rejected = evs[4].as_message().unwrap();
    assert_eq!(get(rejected, "reason").as_str(), Some("puck_too_far"));
    let pk = &dynamic["/pucks"][0];
    let first = list(pk, "pucks")[0].as_message().unwrap().clone();
    assert_eq!(get(&first, "x_mm"), Value::I32(500));

    // The scene: arena, every puck slot and every robot at tick 0 (a keyframe), then
    // nothing new (same colours) but, at the final tick, the puck slot that changed;
    // transforms at every tick.
    let ids = |k: usize| -> Vec<String> {
        list(&dynamic["/scene"][k], "entities")
            .iter()
            .map(|e| {
                get(e.as_message().unwrap(), "id")
                    .as_str()
                    .unwrap()
                    .to_string()
            })
            .collect()
    };
    assert_eq!(dynamic["/scene"].len(), 2);
    assert_eq!(ids(0), ["arena", "puck_0", "puck_1", "robot_0", "robot_1"]);
    assert_eq!(
        ids(1),
        ["puck_0"],
        "the final tick draws the puck slot that changed"
    );
    assert_eq!(topics["/scene"][1].1, 2 * TICK_NS);
    let scene = crate::scene::decode_scene(&topics["/scene"][0].2).unwrap();
    let robot1 = &scene.entities[4];
    assert_eq!(robot1.frame_id, "robot_1");
    assert!(robot1.frame_locked);
    assert_eq!(robot1.texts[0].text, "1");
    assert_eq!(robot1.arrows.len(), 1);
    let c = robot1.cylinders[0].color.unwrap();
    assert_eq!((c.g > c.r, c.a), (true, 1.0), "green, opaque");
    // One sphere per puck slot, where its puck is, in its colour.
    let slot1 = &scene.entities[2].spheres;
    assert_eq!((scene.entities[1].spheres.len(), slot1.len()), (1, 1));
    let at = slot1[0].pose.unwrap().position.unwrap();
    assert_eq!((at.x, at.y), (-2.0, 0.25));
    let c = slot1[0].color.unwrap();
    assert!(c.g > c.r, "the green puck");
    assert_eq!(scene.entities[0].lines[0].points.len(), 97, "a closed wall");
    let tf = &dynamic["/transforms"];
    assert_eq!(tf.len(), 3);
    let t1 = list(&tf[2], "transforms");
    let t1 = t1[1].as_message().unwrap();
    assert_eq!(get(t1, "parent_frame_id").as_str(), Some("arena"));
    assert_eq!(get(t1, "child_frame_id").as_str(), Some("robot_1"));
    let tr = get(t1, "translation");
    assert_eq!(get(tr.as_message().unwrap(), "x"), Value::F64(2.5));

    // Summary: chunked, zstd, indexed, every schema.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));
    let mut names: Vec<_> = summary.schemas.values().map(|s| s.name.clone()).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "foxglove.FrameTransforms",
            "foxglove.SceneUpdate",
            "swarmlab.Events",
            "swarmlab.Pucks",
            "swarmlab.Robots"
        ]
    );

    // Metadata, through the analysis reader.
    let t = read_trace_bytes(&bytes, Path::new("mem.mcap")).unwrap();
    assert!(!t.truncated);
    assert!(t.gaps.is_empty());
    assert_eq!(t.format, 2);
    assert_eq!(t.config().unwrap(), config());
    assert_eq!(t.scenario["engine"], "in-process");
    assert_eq!(t.scenario["trace_format"], "2");
    let end = t.run_end.unwrap();
    assert_eq!(end["reason"], "final");
    assert_eq!(end["state_digest"], "abc");
    assert_eq!(end["last_tick"], "2");
    let rec = mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == "recording" => Some(m.metadata),
            _ => None,
        })
        .next()
        .expect("a recording record");
    assert_eq!(rec["started_utc"], "2026-06-15T04:30:00Z");
    assert_eq!(rec["swarmlab_version"], env!("CARGO_PKG_VERSION"));
    assert!(!rec["swarmlab_commit"].is_empty());
}

/// Ticks `from..to` of one robot, through a writer with `options`; the topics' ticks.
fn scene_ticks(options: RecorderOptions, from: u64, to: u64) -> (Vec<u64>, Vec<u64>) {
    let mut w = memory_writer(options);
    for tick in from..to {
        // A colour change at tick 7 is drawn at the next scene tick.
        let c = if tick >= 7 { Color::Green } else { Color::Red };
        let robots = [robot(0, c, 3, 1.0)];
        w.write_tick(&TickSample {
            seq: tick,
            tick: Tick(tick),
            robots: &robots,
            pucks: None,
            events: Some(&[]),
        })
        .unwrap();
    }
    let bytes = w.finish(&RunEnd::default()).unwrap().1.into_inner();
    let topics = by_topic(&bytes);
    let ticks = |t: &str| -> Vec<u64> {
        topics
            .get(t)
            .map_or(vec![], |m| m.iter().map(|m| m.1 / TICK_NS).collect())
    };
    (ticks("/scene"), ticks("/transforms"))
}

#[test]
fn the_scene_comes_at_multiples_of_its_rate_and_at_the_last_tick() {
    let five = || RecorderOptions {
        scene_every: 5,
        ..with_scene()
    };
    let (scene, tf) = scene_ticks(with_scene(), 0, 12);
    assert_eq!(tf, [0, 10, 11], "every 10 ticks by default, and the last");
    assert_eq!(scene, [0, 10]);
    let (scene, tf) = scene_ticks(five(), 0, 12);
    assert_eq!(tf, [0, 5, 10, 11]);
    // Tick 0 draws all; the colour change of tick 7 at tick 10; nothing changed after.
    assert_eq!(scene, [0, 10]);
    // A file that starts later (a continuation) keys its scenes to the tick, not to its
    // first tick: the same ticks as the whole run has.
    let (scene, tf) = scene_ticks(five(), 3, 12);
    assert_eq!(tf, [3, 5, 10, 11]);
    assert_eq!(scene, [3, 10]);
}

#[test]
fn the_scene_does_not_depend_on_when_chunks_close() {
    // The recorder closes a chunk on a wall-clock timer too: the messages must not change.
    let write = |flush_at: &[u64]| -> ByTopic {
        let mut w = memory_writer(with_scene());
        for tick in 0..250 {
            let robots = [robot(0, Color::Red, 3, tick as f64 / 100.0)];
            w.write_tick(&TickSample {
                seq: tick,
                tick: Tick(tick),
                robots: &robots,
                pucks: Some(&pucks(tick as f32 / 50.0)),
                events: Some(&[]),
            })
            .unwrap();
            if flush_at.contains(&tick) {
                w.flush().unwrap();
            }
        }
        by_topic(&w.finish(&RunEnd::default()).unwrap().1.into_inner())
    };
    assert_eq!(write(&[]), write(&[3, 42, 77, 150, 151]));
}

#[test]
fn by_default_the_file_holds_no_scene_and_no_scene_channels() {
    let bytes = write_sample_trace(RecorderOptions::default());
    let topics = by_topic(&bytes);
    assert!(!topics.contains_key("/scene") && !topics.contains_key("/transforms"));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut channels: Vec<_> = summary.channels.values().map(|c| c.topic.clone()).collect();
    channels.sort();
    assert_eq!(channels, ["/events", "/pucks", "/robots"]);
    assert!(summary
        .schemas
        .values()
        .all(|s| !s.name.starts_with("foxglove.")));
}

#[test]
fn ticks_out_of_order_are_refused() {
    let mut w = memory_writer(RecorderOptions::default());
    let robots = [robot(0, Color::Red, 3, 0.0)];
    let s = |tick| TickSample {
        seq: tick,
        tick: Tick(tick),
        robots: &robots,
        pucks: None,
        events: None,
    };
    w.write_tick(&s(3)).unwrap();
    assert!(w.write_tick(&s(3)).is_err());
}

#[test]
fn a_ragged_robots_message_is_an_error_naming_the_column() {
    use prost::Message;
    let mut m = crate::proto::Robots::default();
    m.fill(
        4,
        &[robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)],
    );
    m.shots.pop();
    let err = RobotsIn::decode(&m.encode_to_vec()).unwrap_err();
    assert_eq!(err.column(), Some("shots"));
    assert_eq!(
        err.to_string(),
        "/robots message at tick 4: column `shots` has 1 entries, `id` has 2"
    );
    // Bytes that are not protobuf are an error, never a panic.
    let err = RobotsIn::decode(&[0xff, 0xff, 0xff]).unwrap_err();
    assert!(err.to_string().contains("swarmlab.Robots"), "{err}");
}

mod encoders;
mod formats;

#[test]
fn every_chunk_holds_messages_and_has_a_message_index() {
    // Foxglove Studio 1.x and Lichtblick refuse a chunk without a message index; a chunk of
    // only schemas and channels (closed by a metadata record) has none.
    for options in [RecorderOptions::default(), with_scene()] {
        let bytes = write_sample_trace(options);
        let summary = mcap::Summary::read(&bytes)
            .expect("a summary")
            .expect("the file has a summary section");
        assert!(!summary.chunk_indexes.is_empty());
        for chunk in &summary.chunk_indexes {
            assert!(
                !chunk.message_index_offsets.is_empty(),
                "a chunk without messages at {}",
                chunk.chunk_start_offset
            );
        }
        // The metadata records stand before the first chunk, where a linear reader meets
        // them before any message.
        let first_chunk = summary.chunk_indexes[0].chunk_start_offset;
        let metadata: Vec<u64> = summary.metadata_indexes.iter().map(|m| m.offset).collect();
        assert!(
            metadata.iter().take(2).all(|&m| m < first_chunk),
            "{metadata:?}"
        );
    }
}

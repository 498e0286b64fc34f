//! Round trips of the recorder core: every message type written with [`TraceWriter`] into
//! memory, read back with the MCAP crate and the analysis reader, and compared.

use super::messages::{EventJson, PuckJson, RobotJson, RobotsIn};
use super::writer::{RecorderOptions, RunEnd, TickSample, TraceMeta, TraceWriter, TICK_NS};
use crate::analysis::read_trace_bytes;
use services::{
    Color, Config, ModelReport, PuckRecord, RobotRecord, Scenario, TraceEvent, TraceEventKind,
};
use std::borrow::Cow;
use std::io::Cursor;
use std::path::Path;
use world_server::trace::{agent_event, rejection_code};
use world_server::Rejection;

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
            a: rejection_code(Rejection::PuckTooFar),
            ..blank
        },
        agent_event(TraceEventKind::AgentJoined, 0, 0, 0),
        agent_event(TraceEventKind::AgentLeft, 1, 1, 1),
        agent_event(TraceEventKind::DeadlineMissed, 1, 1, 1),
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

/// Writes ticks 0..=2: the pucks change at tick 2 only; every event at tick 1.
fn write_sample_trace(options: RecorderOptions) -> Vec<u8> {
    let options_scene = options.scene;
    let options_every = options.scene_every;
    let meta = TraceMeta {
        config: config(),
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
    };
    let mut w = TraceWriter::new(Cursor::new(Vec::new()), &meta, options).unwrap();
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
            tick,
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
    let scenes = match (options_scene, options_every) {
        (false, _) => 0,
        (true, 1) => 3,
        (true, _) => 2,
    };
    assert_eq!(stats.messages, [3, 2, 3, scenes]);
    out.into_inner()
}

#[test]
fn every_message_type_round_trips() {
    let bytes = write_sample_trace(RecorderOptions {
        scene_every: 1,
        ..RecorderOptions::default()
    });
    let mut by_topic: std::collections::BTreeMap<String, Vec<(u32, u64, Vec<u8>)>> =
        Default::default();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        serde_json::from_slice::<serde_json::Value>(&schema.data).unwrap();
        by_topic.entry(m.channel.topic.clone()).or_default().push((
            m.sequence,
            m.log_time,
            m.data.into_owned(),
        ));
    }
    let robots = &by_topic["/robots"];
    assert_eq!(robots.len(), 3);
    for (k, (seq, time, data)) in robots.iter().enumerate() {
        assert_eq!((*seq, *time), (k as u32, k as u64 * TICK_NS));
        let msg: RobotsIn = serde_json::from_slice(data).unwrap();
        assert_eq!(msg.tick, k as u64);
        let want = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)]
            .map(|r| RobotJson::from_record(&r));
        assert_eq!(msg.robots, want);
        assert_eq!(msg.robots[1].color, Color::Green);
        assert_eq!(msg.robots[0].thresholds, [0.375, 0.625]);
    }
    // Pucks: at the first tick and when they changed (tick 2), not at tick 1.
    let p = &by_topic["/pucks"];
    assert_eq!(p.iter().map(|m| m.0).collect::<Vec<_>>(), vec![0, 2]);
    let last: super::messages::PucksIn = serde_json::from_slice(&p[1].2).unwrap();
    assert_eq!(
        last.pucks,
        pucks(0.75)
            .iter()
            .map(PuckJson::from_record)
            .collect::<Vec<_>>()
    );
    let events: super::messages::EventsIn =
        serde_json::from_slice(&by_topic["/events"][1].2).unwrap();
    assert_eq!(events.events, expected_events());
    // The scene: arena, pucks and robots at tick 0; then the robots only (the pucks changed
    // at tick 2, but are redrawn at most every SCENE_PUCKS_EVERY ticks).
    let ids = |k: usize| -> Vec<String> {
        let v: serde_json::Value = serde_json::from_slice(&by_topic["/scene"][k].2).unwrap();
        v["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                assert_eq!(e["frame_id"], "arena");
                e["id"].as_str().unwrap().to_string()
            })
            .collect()
    };
    assert_eq!(ids(0), ["arena", "pucks", "robots"]);
    assert_eq!(ids(1), ["robots"]);
    assert_eq!(ids(2), ["robots"]);
    let scene: serde_json::Value = serde_json::from_slice(&by_topic["/scene"][1].2).unwrap();
    let cyl = &scene["entities"][0]["cylinders"];
    assert_eq!(cyl.as_array().unwrap().len(), 2);
    assert_eq!(cyl[1]["pose"]["position"]["x"], 2.5);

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
            "foxglove.SceneUpdate",
            "swarmlab.Events",
            "swarmlab.Pucks",
            "swarmlab.Robots"
        ]
    );
    assert_eq!(summary.stats.unwrap().message_count, 11);
    assert!(t_gapless(&bytes));

    // Metadata, through the analysis reader.
    let t = read_trace_bytes(&bytes, Path::new("mem.mcap")).unwrap();
    assert!(!t.truncated);
    assert!(t.gaps.is_empty());
    assert_eq!(t.config().unwrap(), config());
    assert_eq!(t.scenario["engine"], "in-process");
    let end = t.run_end.unwrap();
    assert_eq!(end["reason"], "final");
    assert_eq!(end["state_digest"], "abc");
    assert_eq!(end["last_tick"], "2");
}

#[test]
fn the_scene_comes_every_other_tick_by_default() {
    let bytes = write_sample_trace(RecorderOptions::default());
    let ticks: Vec<u64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| m.log_time / TICK_NS)
        .collect();
    assert_eq!(ticks, [0, 2]);
}

#[test]
fn the_scene_can_be_left_out() {
    let bytes = write_sample_trace(RecorderOptions {
        scene: false,
        ..RecorderOptions::default()
    });
    let topics: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap().channel.topic.clone())
        .collect();
    assert!(!topics.iter().any(|t| t == "/scene"));
}

#[test]
fn ticks_out_of_order_are_refused() {
    let meta = TraceMeta {
        config: config(),
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
    };
    let mut w =
        TraceWriter::new(Cursor::new(Vec::new()), &meta, RecorderOptions::default()).unwrap();
    let robots = [robot(0, Color::Red, 3, 0.0)];
    let s = |tick| TickSample {
        seq: tick,
        tick,
        robots: &robots,
        pucks: None,
        events: None,
    };
    w.write_tick(&s(3)).unwrap();
    assert!(w.write_tick(&s(3)).is_err());
}

fn t_gapless(bytes: &[u8]) -> bool {
    read_trace_bytes(bytes, Path::new("mem.mcap"))
        .unwrap()
        .gaps
        .is_empty()
}

//! Round trips of the recorder core: every message type written with [`TraceWriter`] into
//! memory, read back with the MCAP crate and the analysis reader, and compared.

use super::messages::{
    EventJson, MapSeq, PuckJson, PucksOut, RobotJson, RobotsError, RobotsIn, RobotsOut,
    ROBOT_COLUMNS,
};
use super::writer::{
    scenario_metadata, PuckCache, RecorderOptions, RunEnd, TickSample, TraceMeta, TraceWriter,
    TICK_NS,
};
use crate::read::read_trace_bytes;
use std::borrow::Cow;
use std::io::Cursor;
use std::path::Path;
use swarmlab_services::{
    Color, Config, ModelReport, PuckRecord, Rejection, RobotRecord, Scenario, TraceEvent,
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
    }
}

/// A trace writer of the sample scenario into memory.
fn memory_writer(options: RecorderOptions) -> TraceWriter<Cursor<Vec<u8>>> {
    TraceWriter::new(Cursor::new(Vec::new()), &sample_meta(), options).unwrap()
}

/// Writes ticks 0..=2: the pucks change at tick 2 only; every event at tick 1.
fn write_sample_trace(options: RecorderOptions) -> Vec<u8> {
    let options_scene = options.scene;
    let options_every = options.scene_every;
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
    // A scene at tick 0, then every `scene_every` ticks.
    let scenes = if options_scene {
        (0..3).filter(|t| t % options_every == 0).count() as u64
    } else {
        0
    };
    // Events at the first tick (empty) and at tick 1, not at the empty tick 2.
    assert_eq!(stats.messages, [3, 2, 2, scenes]);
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
        let msg = RobotsIn::from_json(data).unwrap();
        assert_eq!(msg.tick, k as u64);
        let want = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)]
            .map(|r| RobotJson::from_record(&r));
        assert_eq!(msg.robots, want);
        assert_eq!(msg.robots[1].color, Color::Green);
        assert_eq!(msg.robots[0].thresholds, [0.375, 0.625]);
    }
    // As a reader without this project's code sees it: one array per field, column i is
    // robot id[i] (what a plot path like `/robots.x[1]` reads).
    let v: serde_json::Value = serde_json::from_slice(&robots[1].2).unwrap();
    let obj = v.as_object().unwrap();
    let mut want_keys = vec!["tick"];
    want_keys.extend_from_slice(ROBOT_COLUMNS);
    assert_eq!(obj.len(), want_keys.len());
    let text = std::str::from_utf8(&robots[1].2).unwrap();
    let at: Vec<usize> = want_keys
        .iter()
        .map(|k| text.find(&format!("\"{k}\":")).unwrap())
        .collect();
    assert!(
        at.windows(2).all(|w| w[0] < w[1]),
        "fields in the documented order: {text}"
    );
    for c in ROBOT_COLUMNS {
        assert_eq!(v[c].as_array().unwrap().len(), 2, "{c}");
    }
    assert_eq!(v["tick"], 1);
    assert_eq!(v["id"], serde_json::json!([0, 1]));
    assert_eq!(v["x"], serde_json::json!([1.0, 2.5]));
    assert_eq!(v["y"][1], -1.25);
    assert_eq!(v["heading"][0], 0.5);
    assert_eq!(v["color"], serde_json::json!(["red", "green"]));
    assert_eq!(v["behaviour"], serde_json::json!(["wander", "grasp"]));
    assert_eq!(v["blocked"], serde_json::json!([false, true]));
    assert_eq!(v["foraged"], serde_json::json!([[0, 2], [1, 2]]));
    assert_eq!(v["shares"][1], serde_json::json!([0.25, 0.75]));
    // ... and as its embedded schema says: every required field, arrays where it says so.
    let schema = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/robots")
        .and_then(|m| m.channel.schema.clone())
        .unwrap();
    let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
    for key in schema["required"].as_array().unwrap() {
        let key = key.as_str().unwrap();
        let prop = &schema["properties"][key];
        assert!(obj.contains_key(key), "{key} is required");
        if prop["type"] == "array" {
            assert!(v[key].is_array(), "{key} is an array");
        }
    }
    assert_eq!(
        schema["properties"].as_object().unwrap().len(),
        obj.len(),
        "the schema describes every field"
    );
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
    assert_eq!(cyl[1]["pose"]["position"]["y"], -1.25);
    // Only what differs from Foxglove's defaults: no deletions, lifetimes, orientations,
    // empty primitive lists, opaque alphas or unit scales.
    assert_eq!(scene.as_object().unwrap().len(), 1, "{scene}");
    let robots_entity = scene["entities"][0].as_object().unwrap();
    let keys: Vec<&str> = robots_entity.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        ["cylinders", "frame_id", "id", "timestamp"],
        "(sorted)"
    );
    assert_eq!(
        scene["entities"][0]["timestamp"],
        serde_json::json!({"sec": 0, "nsec": TICK_NS})
    );
    let c = cyl[0].as_object().unwrap();
    let keys: Vec<&str> = c.keys().map(String::as_str).collect();
    assert_eq!(keys, ["color", "pose", "size", "top_scale"], "(sorted)");
    assert_eq!(
        cyl[0]["pose"].as_object().unwrap().len(),
        1,
        "position only"
    );
    assert_eq!(cyl[0]["color"].as_object().unwrap().len(), 3, "r, g, b");
    // The first scene draws everything; the arena's wall is a closed loop on the floor.
    let first: serde_json::Value = serde_json::from_slice(&by_topic["/scene"][0].2).unwrap();
    let arena = &first["entities"][0];
    assert_eq!(arena["lines"][0]["type"], 1);
    assert!(arena["lines"][0]["points"].as_array().unwrap().len() > 10);
    assert_eq!(first["entities"][1]["spheres"].as_array().unwrap().len(), 2);
    assert_eq!(
        first["entities"][1]["spheres"][0]["pose"]["position"]["x"],
        0.5
    );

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
    assert_eq!(summary.stats.unwrap().message_count, 10);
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
fn the_scene_comes_every_fifth_tick_by_default() {
    let mut w = memory_writer(RecorderOptions::default());
    let robots = [robot(0, Color::Red, 3, 1.0)];
    for tick in 0..12 {
        w.write_tick(&TickSample {
            seq: tick,
            tick,
            robots: &robots,
            pucks: None,
            events: Some(&[]),
        })
        .unwrap();
    }
    let bytes = w.finish(&RunEnd::default()).unwrap().1.into_inner();
    let ticks: Vec<u64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| m.log_time / TICK_NS)
        .collect();
    assert_eq!(ticks, [0, 5, 10]);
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
    let mut w = memory_writer(RecorderOptions::default());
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

/// The trace formatter writes exactly what serde_json writes, fast path or not.
#[test]
fn the_fast_number_path_spells_numbers_as_serde_json_does() {
    use crate::numbers::{quantize, TraceFormatter};
    use serde::Serialize;
    let fast = |v: f32| {
        let mut out = Vec::new();
        v.serialize(&mut serde_json::Serializer::with_formatter(
            &mut out,
            TraceFormatter,
        ))
        .unwrap();
        String::from_utf8(out).unwrap()
    };
    let check = |v: f32| assert_eq!(fast(v), serde_json::to_string(&v).unwrap(), "{v:e}");
    // Every thousandth up to ±30 m, then a sparser sweep to the end of the fast range.
    for k in -30_000i64..=30_000 {
        check(quantize(k as f64 / 1000.0, 1000.0));
    }
    for k in (-1_000_000i64..=1_000_000).step_by(997) {
        check(quantize(k as f64 / 1000.0, 1000.0));
    }
    for v in [
        0.0f32,
        -0.0,
        0.001,
        -0.001,
        999.999,
        1000.0,
        -1000.0,
        123_456.79,
        1e-7,
        0.31303835,
        f32::MAX,
        f32::MIN_POSITIVE,
        0.1,
        0.6,
        2.0,
    ] {
        check(v);
    }
    // Values that are no thousandths go to serde_json's formatting.
    let mut x = 0.123_456_79f32;
    for _ in 0..1000 {
        check(x);
        x = x * 1.618 + 0.1;
        if x > 1e6 {
            x /= 1e6;
        }
    }
}

/// The inline rounding is `f64::round`, bit for bit (signed zeros, halves, huge, NaN).
#[test]
fn the_inline_round_is_f64_round() {
    use crate::numbers::round;
    let mut xs = vec![
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        -2.5,
        0.49999999999999994,
        -0.49999999999999994,
        4_503_599_627_370_495.5,
        4_503_599_627_370_496.0,
        -4_503_599_627_370_497.0,
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
    ];
    let mut x = 0.000_123_4f64;
    while x < 1e18 {
        xs.extend([x, -x, x + 0.5, -x - 0.5, (x * 1000.0).floor() + 0.5]);
        x *= 1.37;
    }
    for k in -20_000..20_000 {
        xs.push(k as f64 * 0.25);
        xs.push(k as f64 * 0.001 * 1000.0);
    }
    for x in xs {
        assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x:e}");
    }
    assert!(round(f64::NAN).is_nan());
}

/// A `/robots` message of the two sample robots at `tick`, as written, as a JSON value.
fn robots_message(tick: u64) -> serde_json::Value {
    let robots = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)];
    serde_json::to_value(RobotsOut {
        tick,
        robots: &robots,
    })
    .unwrap()
}

/// The JSON of a message, `tick` first as the recorder writes it (a `Value` sorts keys).
fn message_bytes(v: &serde_json::Value) -> Vec<u8> {
    let mut fields: Vec<String> = Vec::new();
    if let Some(t) = v.get("tick") {
        fields.push(format!("\"tick\":{t}"));
    }
    for (k, x) in v.as_object().unwrap() {
        if k != "tick" {
            fields.push(format!("{}:{x}", serde_json::Value::from(k.as_str())));
        }
    }
    format!("{{{}}}", fields.join(",")).into_bytes()
}

fn decode(v: &serde_json::Value) -> Result<RobotsIn, RobotsError> {
    RobotsIn::from_json(&message_bytes(v))
}

#[test]
fn a_column_of_the_wrong_length_is_an_error_naming_it() {
    let mut v = robots_message(7);
    v["x"].as_array_mut().unwrap().pop();
    let err = decode(&v).unwrap_err();
    assert!(
        matches!(
            err,
            RobotsError::Ragged {
                tick: 7,
                column: "x",
                len: 1,
                robots: 2
            }
        ),
        "{err:?}"
    );
    assert_eq!(err.column(), Some("x"));
    let msg = err.to_string();
    assert!(
        msg.contains("/robots") && msg.contains("tick 7") && msg.contains("`x`"),
        "{msg}"
    );
    // A column longer than `id` too, and a pair column.
    let mut v = robots_message(8);
    v["thresholds"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!([0.5, 0.5]));
    assert_eq!(decode(&v).unwrap_err().column(), Some("thresholds"));
}

#[test]
fn a_malformed_robots_message_is_an_error_naming_the_column_never_a_panic() {
    // A missing column.
    let mut v = robots_message(3);
    v.as_object_mut().unwrap().remove("heading");
    let err = decode(&v).unwrap_err();
    assert!(
        matches!(
            err,
            RobotsError::Missing {
                tick: Some(3),
                column: "heading"
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("`heading` is missing"), "{err}");
    // A missing tick.
    let mut v = robots_message(3);
    v.as_object_mut().unwrap().remove("tick");
    assert_eq!(decode(&v).unwrap_err().column(), Some("tick"));
    // A value of the wrong type inside a column.
    let mut v = robots_message(4);
    v["color"][1] = serde_json::json!("blue");
    let err = decode(&v).unwrap_err();
    assert!(
        matches!(
            err,
            RobotsError::BadColumn {
                tick: Some(4),
                column: "color",
                ..
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("tick 4") && msg.contains("`color`"), "{msg}");
    let mut v = robots_message(4);
    v["foraged"][0] = serde_json::json!([1, 2, 3]);
    assert_eq!(decode(&v).unwrap_err().column(), Some("foraged"));
    let mut v = robots_message(4);
    v["online"] = serde_json::json!(true);
    assert_eq!(decode(&v).unwrap_err().column(), Some("online"));
    // Not an object, not JSON, cut short, trailing bytes: errors without a column.
    for bad in [
        &b"[1, 2]"[..],
        b"",
        b"{\"tick\": 1,",
        b"nonsense",
        b"{\"tick\":1} x",
    ] {
        let err = RobotsIn::from_json(bad).unwrap_err();
        assert!(err.to_string().starts_with("/robots message"), "{err}");
    }
    // Unknown fields are ignored (a later recorder may add columns).
    let mut v = robots_message(5);
    v["battery"] = serde_json::json!([1, 2]);
    assert_eq!(decode(&v).unwrap().robots.len(), 2);
    // No robots at all is a message of no robots.
    let empty = serde_json::to_vec(&RobotsOut {
        tick: 9,
        robots: &[],
    })
    .unwrap();
    assert_eq!(RobotsIn::from_json(&empty).unwrap().robots, []);
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any bytes, and a real message with bytes overwritten or cut: decoded or refused,
        /// never a panic.
        #[test]
        fn fuzz_robots_messages_never_panic(
            junk in prop::collection::vec(any::<u8>(), 0..64),
            cut in 0.0f64..=1.0,
            flips in prop::collection::vec((0.0f64..1.0, any::<u8>()), 0..8),
        ) {
            let _ = RobotsIn::from_json(&junk);
            let mut bytes = message_bytes(&robots_message(1));
            bytes.truncate((bytes.len() as f64 * cut) as usize);
            for (at, b) in flips {
                if !bytes.is_empty() {
                    let i = ((bytes.len() - 1) as f64 * at) as usize;
                    bytes[i] = b;
                }
            }
            let _ = RobotsIn::from_json(&bytes);
        }
    }
}

/// The cached `/pucks` message is byte for byte what serialising the pucks gives.
#[test]
fn the_puck_cache_writes_what_the_serialiser_writes() {
    let mut cache = PuckCache::default();
    let reference = |tick: u64, p: &[PuckRecord]| {
        serde_json::to_vec(&PucksOut {
            tick,
            pucks: MapSeq(p, PuckJson::from_record),
        })
        .unwrap()
    };
    let mut p = pucks(0.5);
    p.push(PuckRecord {
        id: 99,
        color: Color::Red.to_wire(),
        pad: [0; 3],
        x: -0.0005,
        y: 7.123,
    });
    let mut sets = vec![p.clone()];
    p[1].x = 3.25; // one moved
    sets.push(p.clone());
    sets.push(p.clone()); // unchanged
    p[0].id = 1000; // replaced
    p[2].color = Color::Green.to_wire();
    sets.push(p.clone());
    p.pop(); // fewer
    sets.push(p.clone());
    p.push(PuckRecord::default()); // more, equal to the default record
    sets.push(p.clone());
    sets.push(Vec::new());
    sets.push(pucks(0.75));
    let mut buf = Vec::new();
    let mut last: Option<Vec<PuckRecord>> = None;
    for (tick, set) in sets.iter().enumerate() {
        let changed = cache.update(set).unwrap();
        assert_eq!(changed, last.as_ref() != Some(set), "tick {tick}");
        assert_eq!(cache.records(), set.as_slice());
        cache.message_into(tick as u64 * 1234, &mut buf);
        assert_eq!(
            String::from_utf8(buf.clone()).unwrap(),
            String::from_utf8(reference(tick as u64 * 1234, set)).unwrap()
        );
        last = Some(set.clone());
    }
}

/// An MCAP file with the sample scenario and the given `/robots` messages (tick, JSON).
fn trace_with_robots(messages: &[(u64, serde_json::Value)]) -> Vec<u8> {
    let meta = sample_meta();
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema(
            super::schema::ROBOTS,
            "jsonschema",
            super::schema::robots().to_string().as_bytes(),
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/robots", "json", &Default::default())
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "scenario".into(),
        metadata: scenario_metadata(&meta),
    })
    .unwrap();
    for (tick, v) in messages {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: *tick as u32,
                log_time: tick * TICK_NS,
                publish_time: tick * TICK_NS,
            },
            &message_bytes(v),
        )
        .unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

#[test]
fn a_ragged_robots_message_is_skipped_and_named_by_topic_tick_and_column() {
    let mut ragged = robots_message(1);
    ragged["odometry"].as_array_mut().unwrap().pop();
    let bytes = trace_with_robots(&[(0, robots_message(0)), (1, ragged), (2, robots_message(2))]);
    let t = read_trace_bytes(&bytes, Path::new("ragged.mcap")).unwrap();
    assert_eq!(t.robots.iter().map(|m| m.tick).collect::<Vec<_>>(), [0, 2]);
    assert_eq!(t.undecodable, 1);
    let why = t.decode_error.clone().unwrap();
    assert!(
        why.contains("/robots") && why.contains("tick 1") && why.contains("`odometry`"),
        "{why}"
    );
}

/// Traces written before the column form (`"robots": [{...}, ...]`) still read.
#[test]
fn the_row_form_of_earlier_traces_still_reads() {
    let rows = [robot(0, Color::Red, 3, 1.0), robot(1, Color::Green, 1, 2.5)]
        .map(|r| RobotJson::from_record(&r));
    let old = serde_json::json!({"tick": 4, "robots": rows});
    let msg = decode(&old).unwrap();
    assert_eq!(msg.tick, 4);
    assert_eq!(msg.robots, rows);
    // The same robots in both forms decode the same.
    assert_eq!(decode(&robots_message(4)).unwrap(), msg);
    // A broken row is an error naming the field.
    let mut bad = old.clone();
    bad["robots"][1]["color"] = serde_json::json!(7);
    assert_eq!(decode(&bad).unwrap_err().column(), Some("robots"));
}

#[test]
fn a_trace_from_before_the_readings_reads_as_it_was_recorded() {
    // The scenario of a trace written before the reading keys existed: no ratio_own or
    // ratio_rule, recorded when the ratio model pushed its own colour and switched
    // probabilistically (today's defaults are none and step).
    let old = "robots = 20\npucks = 50\nsteps = 3000\nagents = 20\nmodel = \"ratio\"\n\
               queue_len = 20\nseed = 1\nschedule = \"0:0.3,1000:0.8,2000:0.5\"\n\
               deadline_ms = 1000\narena_radius = 10.01\n";
    let mut trace = crate::read::Trace::default();
    trace.scenario.insert("scenario_toml".into(), old.into());
    let c = trace.config().unwrap();
    assert_eq!(c.readings, swarmlab_services::readings::BEFORE_KEYS);
    assert_ne!(c.readings, swarmlab_services::Readings::default());
    // A trace that names its readings keeps them.
    let mut now = crate::read::Trace::default();
    let mut cfg = c.clone();
    cfg.readings = swarmlab_services::Readings::default();
    now.scenario.insert("scenario_toml".into(), cfg.to_toml());
    assert_eq!(now.config().unwrap().readings, cfg.readings);
}

//! The analysis against counts worked out by hand on a tiny trace, against the in-process
//! engine's own summary for a recorded run, and on damaged files: a trace cut in half still
//! analyses (flagged truncated), garbage is a clear error.

use std::io::Cursor;
use std::path::Path;
use swarmlab_analysis::{analyse, read_trace, read_trace_bytes, AnalyzeError, ReadError};
use swarmlab_engine::capture::Capture;
use swarmlab_engine::Engine;
use swarmlab_protocol::{
    Behaviour, Color, Config, Rejection, RobotRecord, Scenario, Tick, TraceEvent, TraceEventKind,
};
use swarmlab_trace::{RecorderOptions, RunEnd, TickSample, TraceMeta, TraceWriter};

fn tiny_config() -> Config {
    Scenario {
        robots: Some(2),
        pucks: Some(2),
        steps: Some(4),
        agents: Some(1),
        schedule: Some("0:0.5,2:1".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap()
}

fn meta(config: Config) -> TraceMeta {
    TraceMeta {
        config,
        scenario_source: "test".into(),
        engine: "multi-process".into(),
        resumed: false,
        started_utc: "2026-01-01T00:00:00Z".into(),
    }
}

/// Robot state: colour, behaviour, foraged `[r, g]`, changes `[r, g]`, rejected.
fn r(
    id: u32,
    c: Color,
    b: Behaviour,
    foraged: [u32; 2],
    changes: [u32; 2],
    rej: u32,
) -> RobotRecord {
    RobotRecord {
        robot: id,
        color: c.to_wire(),
        behaviour: b as u8,
        online: 1,
        foraged,
        changes_to: changes,
        rejected: rej,
        ..RobotRecord::default()
    }
}

fn ev(kind: TraceEventKind, robot: u32, color: Color, a: u32) -> TraceEvent {
    TraceEvent {
        kind: kind as u8,
        robot,
        color: color.to_wire(),
        a,
        ..TraceEvent::default()
    }
}

/// Five states of two robots (see the hand count in `a_tiny_trace_gives_the_hand_counts`).
fn tiny_trace() -> Vec<u8> {
    use Behaviour::*;
    use Color::*;
    use TraceEventKind as K;
    let ticks: Vec<(Vec<RobotRecord>, Vec<TraceEvent>)> = vec![
        (
            vec![
                r(0, Red, Idle, [0, 0], [0, 0], 0),
                r(1, Green, Idle, [0, 0], [0, 0], 0),
            ],
            vec![TraceEvent::agent(K::AgentJoined, 0, 0, 1)],
        ),
        (
            vec![
                r(0, Red, Grasp, [1, 0], [0, 0], 0),
                r(1, Green, Wander, [0, 0], [0, 0], 0),
            ],
            vec![ev(K::Grasp, 0, Red, 5)],
        ),
        (
            vec![
                r(0, Red, Wander, [1, 0], [0, 0], 1),
                r(1, Red, Approach, [0, 0], [1, 0], 0),
            ],
            vec![
                ev(K::ColorChange, 1, Red, Green as u32),
                ev(K::Rejected, 0, Red, Rejection::PuckTooFar.code()),
                ev(K::ScheduleChange, 0, Red, 1),
            ],
        ),
        (
            vec![
                r(0, Green, Wander, [1, 0], [0, 1], 1),
                r(1, Red, Wander, [0, 0], [1, 0], 0),
            ],
            vec![ev(K::ColorChange, 0, Green, Red as u32)],
        ),
        (
            vec![
                r(0, Green, Wander, [1, 0], [0, 1], 1),
                r(1, Red, Grasp, [1, 0], [1, 0], 0),
            ],
            vec![ev(K::Grasp, 1, Red, 6)],
        ),
    ];
    let mut w = TraceWriter::new(
        Cursor::new(Vec::new()),
        &meta(tiny_config()),
        RecorderOptions::default(),
    )
    .unwrap();
    for (k, (robots, events)) in ticks.iter().enumerate() {
        w.write_tick(&TickSample {
            seq: k as u64,
            tick: Tick(k as u64),
            robots,
            pucks: Some(&[]),
            events: Some(events),
        })
        .unwrap();
    }
    w.finish(&RunEnd {
        reason: "final".into(),
        ..RunEnd::default()
    })
    .unwrap()
    .1
    .into_inner()
}

#[test]
fn a_tiny_trace_gives_the_hand_counts() {
    let t = read_trace_bytes(&tiny_trace(), Path::new("tiny.mcap")).unwrap();
    let a = analyse(&t).unwrap();
    assert_eq!(a.ticks, 4);
    assert!(!a.aborted);
    assert_eq!((a.foraged.red, a.foraged.green), (2, 0));
    assert_eq!((a.task_changes.to_red, a.task_changes.to_green), (1, 1));
    // Sample k counts in the phase of tick k-1: phase 1 (ticks 0, 1) holds samples 1 and 2
    // with shares 1/2 and 2/2; phase 2 (ticks 2, 3) samples 3 and 4, 1/2 each.
    assert_eq!(a.red_robot_share.per_phase_mean, vec![0.75, 0.5]);
    assert_eq!(a.red_robot_share.per_phase_target, vec![0.5, 1.0]);
    assert_eq!(a.red_robot_share.final_share, 0.5);
    assert_eq!(a.commands_rejected.get("puck_too_far"), Some(&1));
    assert_eq!(a.commands_rejected.len(), 1);
    assert_eq!(a.faults.commands_rejected, 1);
    assert_eq!(a.faults.restarts, 0, "the joins at tick 0 are no restarts");
    // Wandering: 1 (tick 1) + 1 (tick 2) + 2 (tick 3) + 1 (tick 4).
    assert_eq!(a.recording.wandering_robot_ticks, 5);
    // By the start of phase 2 (tick 2), 1 red and 0 green pucks were foraged.
    assert_eq!(a.recording.first_phase_red_foraged_share, Some(1.0));
    assert!(a.recording.events_match_counters);
    assert!(a.recording.gaps.is_empty());
    assert_eq!(a.robots[0].final_color, Color::Green);
    assert_eq!(a.robots[1].foraged_red, 1);
    assert_eq!(a.robots[0].commands_rejected, 1);
    assert_eq!(a.agents.processes, 1);
    assert_eq!(a.state_digest, None);
}

#[test]
fn a_sequence_gap_is_reported() {
    let mut w = TraceWriter::new(
        Cursor::new(Vec::new()),
        &meta(tiny_config()),
        RecorderOptions::default(),
    )
    .unwrap();
    let robots = [r(0, Color::Red, Behaviour::Idle, [0, 0], [0, 0], 0)];
    for (seq, tick) in [(0, 0), (1, 1), (4, 4)] {
        w.write_tick(&TickSample {
            seq,
            tick: Tick(tick),
            robots: &robots,
            pucks: None,
            events: Some(&[]),
        })
        .unwrap();
    }
    let bytes = w.finish(&RunEnd::default()).unwrap().1.into_inner();
    let a = analyse(&read_trace_bytes(&bytes, Path::new("gap.mcap")).unwrap()).unwrap();
    let robots_gaps: Vec<_> = a
        .recording
        .gaps
        .iter()
        .filter(|g| g.topic == "/robots")
        .collect();
    assert_eq!(robots_gaps.len(), 1);
    assert_eq!((robots_gaps[0].after, robots_gaps[0].missing), (1, 2));
}

/// A real 400-tick run of the in-process engine, recorded, chunks closed every 100 ticks.
fn recorded_run() -> (Vec<u8>, swarmlab_protocol::RunSummary) {
    let config = Scenario {
        steps: Some(400),
        schedule: Some("0:0.3,200:0.8".into()),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    let mut engine = Engine::new(&config).unwrap();
    let mut w = TraceWriter::new(
        Cursor::new(Vec::new()),
        &meta(config.clone()),
        RecorderOptions {
            flush_ticks: 100,
            ..RecorderOptions::default()
        },
    )
    .unwrap();
    let mut cap = Capture::new(engine.world());
    let summary = engine
        .run_observed(
            None,
            |_| {},
            |world, events| cap.sample(world, events, &mut w),
        )
        .unwrap();
    (
        w.finish(&RunEnd::default()).unwrap().1.into_inner(),
        summary,
    )
}

#[test]
fn a_recorded_run_analyses_to_its_summary() {
    let (bytes, s) = recorded_run();
    let a = analyse(&read_trace_bytes(&bytes, Path::new("run.mcap")).unwrap()).unwrap();
    assert_eq!(a.ticks, s.ticks);
    assert_eq!(a.foraged, s.foraged);
    assert_eq!(a.task_changes, s.task_changes);
    assert_eq!(a.red_robot_share, s.red_robot_share);
    assert_eq!(a.robots, s.robots);
    assert_eq!(a.commands_rejected, s.commands_rejected);
    assert!(a.recording.events_match_counters);
}

#[test]
fn a_trace_cut_in_half_still_analyses_and_says_so() {
    let (bytes, s) = recorded_run();
    let half = &bytes[..bytes.len() / 2];
    let dir = std::env::temp_dir().join(format!("swarm-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("half.mcap");
    std::fs::write(&path, half).unwrap();
    let t = read_trace(&path).unwrap();
    assert!(t.truncated);
    assert!(t.run_end.is_none());
    let a = analyse(&t).unwrap();
    assert!(a.recording.truncated);
    assert!(
        a.ticks > 0 && a.ticks < s.ticks,
        "{} of {}",
        a.ticks,
        s.ticks
    );
    assert!(a.aborted);
    assert!(
        a.recording.gaps.is_empty(),
        "a cut loses the end, not the middle"
    );
    // Every length of cut reads without a panic.
    for cut in (0..bytes.len()).step_by(bytes.len() / 97 + 1) {
        if let Ok(t) = read_trace_bytes(&bytes[..cut], Path::new("cut.mcap")) {
            let _ = analyse(&t);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_trace_missing_only_its_last_bytes_is_truncated() {
    let (bytes, _) = recorded_run();
    let whole = read_trace_bytes(&bytes, Path::new("whole.mcap")).unwrap();
    assert!(!whole.truncated);
    // The closing magic, the footer and the summary before it, cut byte by byte.
    for cut in 1..=64 {
        let t = read_trace_bytes(&bytes[..bytes.len() - cut], Path::new("cut.mcap")).unwrap();
        assert!(t.truncated, "missing its last {cut} bytes");
        assert!(analyse(&t).unwrap().recording.truncated);
    }
}

#[test]
fn only_regular_files_are_read() {
    let err = read_trace(Path::new("/dev/zero")).unwrap_err();
    assert!(matches!(err, ReadError::NotAFile { .. }), "{err}");
    assert!(err.to_string().contains("/dev/zero"), "{err}");
    let dir = std::env::temp_dir().join(format!("swarm-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("trace.mcap");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo(3) with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    // No writer: the open must not block, and the FIFO is refused.
    let err = read_trace(&fifo).unwrap_err();
    assert!(err.to_string().contains("FIFO"), "{err}");
    let err = read_trace(&dir).unwrap_err();
    assert!(err.to_string().contains("folder"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn messages_that_did_not_decode_are_reported_and_the_rest_analysed() {
    let mut t = read_trace_bytes(&tiny_trace(), Path::new("ragged.mcap")).unwrap();
    let why = "/robots at tick 5: column `odometry` has 1 value for 2 robots".to_string();
    t.undecodable = 1;
    t.decode_error = Some(why.clone());
    let a = analyse(&t).unwrap();
    assert_eq!(a.recording.undecodable, 1);
    assert_eq!(a.recording.decode_error.as_deref(), Some(why.as_str()));
    // With nothing decodable, the error says why.
    t.robots.clear();
    let err = analyse(&t).unwrap_err().to_string();
    assert!(err.contains("ragged.mcap") && err.contains(&why), "{err}");
}

#[test]
fn a_file_that_is_not_mcap_is_a_clear_error() {
    let err = read_trace_bytes(b"this is not a trace at all", Path::new("notes.txt")).unwrap_err();
    assert!(matches!(err, ReadError::NotMcap(_)));
    let msg = err.to_string();
    assert!(
        msg.contains("notes.txt") && msg.contains("not an MCAP file"),
        "{msg}"
    );
    assert!(matches!(
        read_trace_bytes(b"", Path::new("empty.mcap")),
        Err(ReadError::NotMcap(_))
    ));
    // The magic followed by garbage: read as far as it goes, then no scenario.
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend_from_slice(&[0xff; 64]);
    let t = read_trace_bytes(&bytes, Path::new("junk.mcap")).unwrap();
    assert!(t.truncated);
    assert!(matches!(
        analyse(&t),
        Err(AnalyzeError::Read(ReadError::NoScenario(_)))
    ));
    let missing = read_trace(Path::new("/nonexistent/trace.mcap")).unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/trace.mcap"));
}

/// Fuzzing the trace reader: a real trace cut anywhere, with bytes overwritten anywhere, is
/// read as far as it is intact or refused with an error; never a panic.
/// `PROPTEST_CASES=20000 cargo test -p swarmlab-engine --release fuzz_` runs it long.
mod fuzz {
    use super::*;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    fn trace() -> &'static [u8] {
        static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
        BYTES.get_or_init(|| recorded_run().0)
    }

    proptest! {
        #[test]
        fn fuzz_damaged_traces_never_panic(
            cut in 0.0f64..=1.0,
            flips in prop::collection::vec((0.0f64..1.0, any::<u8>()), 0..16),
        ) {
            let full = trace();
            let mut bytes = full[..(full.len() as f64 * cut) as usize].to_vec();
            for (at, b) in flips {
                if !bytes.is_empty() {
                    let i = ((bytes.len() - 1) as f64 * at) as usize;
                    bytes[i] = b;
                }
            }
            if let Ok(t) = read_trace_bytes(&bytes, Path::new("fuzz.mcap")) {
                let _ = analyse(&t);
            }
        }
    }
}

//! The energy account against the run it accounts for: a recorded run of the in-process
//! engine, whose summary's energy is recomputed from the trace by the analysis (the same
//! numbers, bit for bit) and, independently, from the trace's raw content: the distance from
//! the robots' positions tick by tick, grasps and colour changes from the events, shots from
//! the shot counter.

use std::io::Cursor;
use std::path::Path;
use swarmlab_analysis::{analyse, read_trace_bytes};
use swarmlab_engine::capture::Capture;
use swarmlab_engine::Engine;
use swarmlab_protocol::Scenario;
use swarmlab_trace::messages::EventJson;
use swarmlab_trace::{RecorderOptions, RunEnd, TraceMeta, TraceWriter};

const STEPS: u64 = 500;

#[test]
fn the_energy_account_agrees_with_the_trace_of_its_run() {
    let config = Scenario {
        steps: Some(STEPS as i64),
        model: Some("ratio".into()),
        schedule: Some("0:0.3,250:0.8".into()),
        e_move: Some(2.0),
        e_shot: Some(0.5),
        e_grasp: Some(3.0),
        e_switch: Some(7.0),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    let mut engine = Engine::new(&config).unwrap();
    let meta = TraceMeta {
        config: config.clone(),
        scenario_source: "test".into(),
        engine: "in-process".into(),
        resumed: false,
        started_utc: "2026-01-01T00:00:00Z".into(),
    };
    let mut w =
        TraceWriter::new(Cursor::new(Vec::new()), &meta, RecorderOptions::default()).unwrap();
    let mut cap = Capture::new(engine.world());
    let s = engine
        .run_observed(
            None,
            |_| {},
            |world, events| cap.sample(world, events, &mut w),
        )
        .unwrap();
    let bytes = w.finish(&RunEnd::default()).unwrap().1.into_inner();
    let trace = read_trace_bytes(&bytes, Path::new("run.mcap")).unwrap();

    // The analysis folds the trace into the same account.
    let a = analyse(&trace).unwrap();
    assert_eq!(a.energy, s.energy);
    assert_eq!(a.robots, s.robots);
    assert!(
        s.total_changes() > 0,
        "the ratio model switches: the term is exercised"
    );

    // And from the raw trace: distance from positions, grasps and changes from events.
    let n = config.robots as usize;
    let mut distance = vec![0.0f64; n];
    let mut last: Vec<Option<(f64, f64)>> = vec![None; n];
    for m in &trace.robots {
        for r in &m.robots {
            let p = (r.x as f64, r.y as f64);
            if let Some(q) = last[r.id as usize] {
                distance[r.id as usize] += ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
            }
            last[r.id as usize] = Some(p);
        }
    }
    let (mut grasps, mut changes) = (vec![0u64; n], vec![0u64; n]);
    for m in &trace.events {
        for e in &m.events {
            match e {
                EventJson::Grasp { robot, .. } => grasps[*robot as usize] += 1,
                EventJson::ColorChange { robot, .. } => changes[*robot as usize] += 1,
                _ => {}
            }
        }
    }
    let final_robots = &trace.robots.last().unwrap().robots;
    let mut total = 0.0;
    for (i, r) in s.robots.iter().enumerate() {
        let shots = final_robots[i].shots as f64;
        assert_eq!(r.shots as f64, shots);
        // Positions are kept to the millimetre: each step's length is off by at most √2 mm.
        let slack = STEPS as f64 * 2f64.sqrt() / 1000.0;
        assert!(
            (distance[i] - r.distance).abs() <= slack,
            "robot {i}: {} m from positions, {} m accounted",
            distance[i],
            r.distance
        );
        let by_hand =
            2.0 * distance[i] + 0.5 * shots + 3.0 * grasps[i] as f64 + 7.0 * changes[i] as f64;
        assert!(
            (by_hand - r.energy).abs() <= 2.0 * slack,
            "robot {i}: {by_hand} by hand, {} accounted",
            r.energy
        );
        total += r.energy;
    }
    assert!((total - s.energy.total).abs() < 1e-6);
    let foraged = (s.foraged.red + s.foraged.green) as f64;
    assert_eq!(s.energy.pucks_per_energy, Some(foraged / s.energy.total));
    assert_eq!(
        s.energy.terms.switches,
        7.0 * s.total_changes() as f64,
        "the switching term is e_switch × the run's task changes"
    );
}

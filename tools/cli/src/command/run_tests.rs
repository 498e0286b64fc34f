//! Tests of `swarm run`'s report: which faults a run ends with unresolved.

use super::*;
use swarmlab_engine::Engine;
use swarmlab_protocol::summary::FaultLog;
use swarmlab_protocol::Config;

fn report() -> RunReport {
    let engine = Engine::new(&Config::default()).unwrap();
    RunReport {
        summary: swarmlab_world_server::summary::summarise(
            engine.world(),
            "multi-process",
            20,
            0.0,
        ),
        trace: None,
        recording_incomplete: None,
        continuations: Vec::new(),
        live: None,
    }
}

#[test]
fn a_clean_run_has_no_unresolved_fault() {
    let mut r = report();
    assert!(r.unresolved_faults().is_empty());
    // Lost and restored again: resolved.
    r.summary.faults.agents_lost = 2;
    r.summary.faults.restarts = 2;
    assert!(r.unresolved_faults().is_empty());
}

#[test]
fn lost_agents_exhausted_restarts_and_a_cut_recording_are_unresolved() {
    let mut r = report();
    r.summary.faults.agents_lost = 3;
    r.summary.faults.restarts = 1;
    r.summary.faults.log.push(FaultLog {
        tick: 77,
        action: EXHAUSTED.into(),
        agent: 4,
    });
    r.recording_incomplete = Some("the recorder exited with signal 9".into());
    let f = r.unresolved_faults();
    assert_eq!(f.len(), 3, "{f:?}");
    assert_eq!(f[0], "2 agent blocks lost and not restored");
    assert_eq!(f[1], "robot-agent 4 ran out of restarts at tick 77");
    assert!(f[2].contains("recording is incomplete"), "{f:?}");
}

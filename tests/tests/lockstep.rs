//! The runtime across real processes: the same seed gives the same trajectory whatever the
//! process layout, and the same as the in-process engine.

use std::time::Duration;
use swarmlab_tests::{json, setup};

const STEPS: &str = "400";

fn swarm_run(extra: &[&str], test: &str) -> serde_json::Value {
    let mut t = setup(test);
    // Recording is on, as by default: it must not change the trajectory.
    let trace = t.path("run.mcap");
    let mut cmd = t.swarm_run();
    cmd.args(["--json", "--steps", STEPS, "--schedule", "0:0.3,200:0.8"])
        .arg("--record")
        .arg(&trace)
        .args(extra);
    let out = t.output(cmd, Duration::from_secs(120));
    assert!(
        out.status.success(),
        "swarm run {extra:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = json(&out);
    assert!(trace.is_file(), "the run left its trace");
    summary
}

#[test]
fn digest_is_the_same_for_1_4_20_agents_and_in_process() {
    let reference = swarm_run(&["--in-process"], "inproc");
    let digest = reference["state_digest"].as_str().unwrap().to_string();
    assert_eq!(reference["ticks"], 400);
    assert_eq!(reference["engine"], "in-process");
    for agents in ["1", "4", "20"] {
        let s = swarm_run(&["--agents", agents], &format!("agents{agents}"));
        assert_eq!(s["engine"], "multi-process");
        assert_eq!(
            s["agents"]["processes"].as_u64().unwrap().to_string(),
            agents
        );
        assert_eq!(s["ticks"], 400);
        assert_eq!(
            s["commands_missed"], 0,
            "no deadline missed with {agents} agents"
        );
        assert_eq!(
            s["state_digest"].as_str().unwrap(),
            digest,
            "{agents} agent processes diverge from the in-process engine"
        );
        assert_eq!(s["foraged"], reference["foraged"]);
        assert_eq!(s["task_changes"], reference["task_changes"]);
        assert_eq!(s["robots"], reference["robots"]);
    }
}

#[test]
fn another_seed_gives_another_trajectory() {
    let a = swarm_run(&["--in-process", "--seed", "1"], "seed1");
    let b = swarm_run(&["--in-process", "--seed", "2"], "seed2");
    assert_ne!(a["state_digest"], b["state_digest"]);
    let again = swarm_run(&["--agents", "2", "--seed", "2"], "seed2b");
    assert_eq!(again["state_digest"], b["state_digest"]);
}

#[test]
fn the_summary_has_the_documented_shape() {
    let s = swarm_run(
        &["--agents", "2", "--robots", "6", "--pucks", "20"],
        "shape",
    );
    for key in [
        "config",
        "ticks",
        "foraged",
        "task_changes",
        "red_robot_share",
        "robots",
        "state_digest",
        "agents",
        "ticks_per_second",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}: {s}");
    }
    assert_eq!(s["robots"].as_array().unwrap().len(), 6);
    assert_eq!(
        s["red_robot_share"]["per_phase_mean"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    assert_eq!(s["config"]["robots"], 6);
    let foraged = s["foraged"]["red"].as_u64().unwrap() + s["foraged"]["green"].as_u64().unwrap();
    let per_robot: u64 = s["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["foraged_red"].as_u64().unwrap() + r["foraged_green"].as_u64().unwrap())
        .sum();
    assert_eq!(foraged, per_robot);
    assert!(foraged > 0, "robots forage something in 400 ticks");
}

#[test]
fn non_default_readings_keep_the_lockstep_and_reach_the_summary() {
    let ratio = [
        "--model",
        "ratio",
        "--ratio-own",
        "queue",
        "--ratio-rule",
        "probabilistic",
        "--shot-push",
        "closest",
    ];
    let history = [
        "--model",
        "history1",
        "--queue-fill",
        "held",
        "--thresholds",
        "equal",
    ];
    for (name, readings) in [("ratio", &ratio[..]), ("history", &history[..])] {
        let inproc = swarm_run(
            &[&["--in-process"], readings].concat(),
            &format!("read-{name}-in"),
        );
        let multi = swarm_run(
            &[&["--agents", "4"], readings].concat(),
            &format!("read-{name}-mp"),
        );
        assert_eq!(
            multi["state_digest"], inproc["state_digest"],
            "{name}: 4 agent processes diverge from the in-process engine"
        );
        let default = swarm_run(
            &["--in-process", readings[0], readings[1]],
            &format!("read-{name}-d"),
        );
        assert_ne!(
            default["state_digest"], inproc["state_digest"],
            "{name}: the readings change the run"
        );
        for pair in readings[2..].chunks(2) {
            let key = pair[0].trim_start_matches("--").replace('-', "_");
            assert_eq!(
                multi["config"][&key], pair[1],
                "{name}: {key} in the summary"
            );
        }
    }
}

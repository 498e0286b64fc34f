//! The adaptive model (thresholds that learn and forget) across real processes: the same
//! trajectory in 1, 4 and 20 agent processes as in-process, its parameters reaching every
//! agent, History1 again when it neither learns nor forgets, and a killed agent's robots
//! resuming with the thresholds they had learned.

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr};

/// `swarm run --json --steps 400 --model adaptive` with `extra`, unrecorded.
fn run(extra: &[&str], test: &str) -> serde_json::Value {
    let mut t = setup(test);
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json",
        "--no-record",
        "--steps",
        "400",
        "--schedule",
        "0:0.3,200:0.8",
    ])
    .args(extra);
    let out = t.output(cmd, Duration::from_secs(120));
    assert!(out.status.success(), "{extra:?}: {}", stderr(&out));
    json(&out)
}

/// Learning faster than the defaults, so that 400 ticks show it.
const FAST: [&str; 6] = ["--model", "adaptive", "--xi", "0.03", "--phi", "0.004"];

#[test]
fn adaptive_runs_the_same_in_1_4_20_agents_and_in_process() {
    let reference = run(&[&FAST[..], &["--in-process"]].concat(), "adaptive-in");
    assert_eq!(reference["config"]["model"], "adaptive");
    assert_eq!(reference["config"]["xi"], 0.03);
    for agents in ["1", "4", "20"] {
        let s = run(
            &[&FAST[..], &["--agents", agents]].concat(),
            &format!("adaptive-{agents}"),
        );
        assert_eq!(s["commands_missed"], 0);
        assert_eq!(
            s["state_digest"], reference["state_digest"],
            "{agents} agent processes diverge from the in-process engine"
        );
        // The learned thresholds, which the digest does not cover, agree too: every agent
        // took the world's ξ and φ, not its own defaults.
        assert_eq!(s["robots"], reference["robots"], "{agents} agents");
    }
}

#[test]
fn without_learning_adaptive_is_history1_and_with_it_another_run() {
    let still = [
        "--in-process",
        "--model",
        "adaptive",
        "--xi",
        "0",
        "--phi",
        "0",
        "--theta-min",
        "0",
        "--theta-max",
        "1",
    ];
    let a = run(&still, "adaptive-still");
    let h = run(&["--in-process", "--model", "history1"], "adaptive-h1");
    assert_eq!(a["state_digest"], h["state_digest"]);
    assert_eq!(a["robots"], h["robots"]);
    let learning = run(&[&FAST[..], &["--in-process"]].concat(), "adaptive-learn");
    assert_ne!(learning["state_digest"], h["state_digest"]);
    // Thresholds moved from their draw, and stay within [θ_min, θ_max].
    let moved = learning["robots"]
        .as_array()
        .unwrap()
        .iter()
        .zip(h["robots"].as_array().unwrap())
        .filter(|(l, h)| l["thresholds"] != h["thresholds"])
        .count();
    assert!(moved > 0, "no threshold learned anything");
    for r in learning["robots"].as_array().unwrap() {
        for t in r["thresholds"].as_array().unwrap() {
            let t = t.as_f64().unwrap();
            assert!((0.05 - 1e-6..=0.95 + 1e-6).contains(&t), "{t}");
        }
    }
}

#[test]
fn a_killed_adaptive_agent_resumes_with_the_thresholds_it_had_learned() {
    // A world started by hand with a recorder, so the run lasts as long as a restart takes
    // on a busy machine; few robots keep the trace small.
    let mut t = setup("adaptive-resume");
    let trace = t.path("adaptive.mcap");
    let mut world = t.world();
    world
        .args(["--json", "--connect-timeout", "30", "--expect-recorder"])
        .args([
            "--robots",
            "6",
            "--pucks",
            "20",
            "--agents",
            "2",
            "--steps",
            "100000000",
        ])
        .args(FAST);
    let w = t.spawn(world);
    let mut rec = t.swarm();
    rec.args(["record", "--run", &t.prefix, "--quiet", "--out"])
        .arg(&trace);
    let rec = t.spawn(rec);
    let mut agents = Vec::new();
    for k in 0..2 {
        let mut a = t.agent(k);
        a.args(["--connect-timeout", "30"]);
        agents.push(t.spawn(a));
    }
    assert!(
        t.wait_for_tick(300, Duration::from_secs(60)),
        "the run never got going"
    );
    t.signal(agents[1], libc::SIGKILL);
    let before = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(t.wait_for_tick(before + 20, Duration::from_secs(30)));
    let mut again = t.agent(1);
    again.args(["--connect-timeout", "30"]);
    let again = t.spawn(again);
    assert!(
        t.wait_for_agent(1, Duration::from_secs(30)),
        "the new agent claims block 1"
    );
    let back = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(t.wait_for_tick(back + 20, Duration::from_secs(30)));
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    assert_eq!(json(&out)["faults"]["restarts"], 1, "{}", stderr(&out));
    assert!(t.wait(rec, Duration::from_secs(60)).status.success());
    let out = t.wait(again, Duration::from_secs(10));
    assert!(
        stderr(&out).contains("resumed 3 controllers"),
        "{}",
        stderr(&out)
    );
    let tr = swarmlab_trace::read::read_trace(&trace).expect("the trace reads");
    let (xi, phi, lo, hi) = (0.03f64, 0.004f64, 0.05f64, 0.95f64);
    // Per robot: its last record online before each time its agent was gone, and its first
    // record online after. The new process's first command carries the thresholds it
    // resumed with, moved by at most the one shot that the command's frame may have taken.
    let mut before: Vec<Option<swarmlab_trace::messages::RobotJson>> = vec![None; 6];
    let mut offline = [false; 6];
    let mut resumed = 0;
    for m in &tr.robots {
        for r in &m.robots {
            let i = r.id as usize;
            if !r.online {
                offline[i] = true;
                continue;
            }
            if offline[i] {
                let b = before[i].expect("online before the kill");
                let learned = b.thresholds != [0.0; 2] && b.shots > 1;
                assert!(learned, "robot {i} had learned before the kill: {b:?}");
                let (tb, ta) = (b.thresholds.map(f64::from), r.thresholds.map(f64::from));
                let same = |x: [f64; 2], y: [f64; 2]| {
                    (x[0] - y[0]).abs() < 1e-6 && (x[1] - y[1]).abs() < 1e-6
                };
                if r.shots == b.shots {
                    assert!(same(ta, tb), "robot {i} resumed {ta:?}, had {tb:?}");
                } else {
                    assert_eq!(r.shots, b.shots + 1, "robot {i} resumed its shot count");
                    let (j, o) = match b.color {
                        swarmlab_protocol::Color::Red => (0, 1),
                        swarmlab_protocol::Color::Green => (1, 0),
                    };
                    let mut want = tb;
                    want[j] = (want[j] - xi).clamp(lo, hi);
                    want[o] = (want[o] + phi).clamp(lo, hi);
                    assert!(same(ta, want), "robot {i} resumed {ta:?}, had {tb:?}");
                }
                offline[i] = false;
                resumed += 1;
            }
            before[i] = Some(*r);
        }
    }
    assert_eq!(resumed, 3, "the killed block's three robots came back");
}

//! `swarm bench-probe`: the floors' leader runs its lockstep with real agent processes and
//! reaps them; agents die with a killed leader; the in-process probe reports the same digest
//! as `swarm run --in-process`.

use std::time::{Duration, Instant};
use swarmlab_tests::{alive, children_of, setup};

/// Longest a probe may take before it is killed (a hang, not a speed limit).
const LIMIT: Duration = Duration::from_secs(300);

fn json_line(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "exit {}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.lines().last().expect("one JSON line")).expect("JSON")
}

#[test]
fn floors_run_their_lockstep_and_reap_their_agents() {
    let mut t = setup("floors");
    for transport in ["iceoryx2", "iceoryx2-batched", "uds", "zenoh"] {
        let mut cmd = t.swarm();
        cmd.args(["bench-probe", "floor", "--transport", transport])
            .args(["--robots", "6", "--agents", "3", "--ticks", "300"]);
        let v = json_line(&t.output(cmd, LIMIT));
        let tps = v["ticks_per_second"].as_f64().unwrap();
        assert!(tps > 0.0, "{transport}: {v}");
        assert!(
            v["agent_rss_bytes"].as_u64().unwrap() > 0,
            "{transport}: {v}"
        );
    }
}

#[test]
fn floor_agents_die_with_a_killed_leader() {
    // iceoryx2 agents would wait 30 s for frames that never come; only the death signal
    // ends them sooner.
    let mut t = setup("floorkill");
    let mut cmd = t.swarm();
    cmd.args(["bench-probe", "floor", "--transport", "iceoryx2"])
        .args(["--robots", "4", "--agents", "2", "--ticks", "100000000"]);
    let leader = t.spawn(cmd);
    let leader_pid = t.procs.pids()[leader];
    let until = Instant::now() + Duration::from_secs(20);
    let agents = loop {
        let c: Vec<u32> = children_of(leader_pid)
            .into_iter()
            .filter(|&p| alive(p))
            .collect();
        if c.len() == 2 {
            break c;
        }
        assert!(Instant::now() < until, "the agents did not start");
        std::thread::sleep(Duration::from_millis(20));
    };
    // Past the connection phase (an agent that cannot connect exits by itself); the floor
    // bench publishes no status to wait on.
    std::thread::sleep(Duration::from_millis(800));
    t.procs.signal(leader, libc::SIGKILL);
    t.procs.wait(leader, LIMIT);
    // The bound only ends a hang: the death signal ends them at once.
    let until = Instant::now() + Duration::from_secs(30);
    while agents.iter().any(|&p| alive(p)) {
        assert!(
            Instant::now() < until,
            "floor agents {agents:?} outlived their leader"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn the_inprocess_probe_runs_the_engine() {
    let args = [
        "--robots", "12", "--pucks", "30", "--steps", "200", "--seed", "3",
    ];
    let mut t = setup("probe-inprocess");
    let mut cmd = t.swarm();
    cmd.args(["bench-probe", "inprocess"]).args(args);
    let probe = json_line(&t.output(cmd, LIMIT));
    let mut cmd = t.swarm();
    cmd.args(["run", "--in-process", "--no-record", "--json"])
        .args(args);
    let run = json_line(&t.output(cmd, LIMIT));
    assert_eq!(probe["state_digest"], run["state_digest"]);
    assert_eq!(probe["ticks"], 200);
    assert!(probe["peak_rss_bytes"].as_u64().unwrap() > 0);
}

//! Extension points across real processes: an agent binary of one's own (the `my_agent`
//! example, its controller on the robot-agent library) drives a block beside `robot-agent`,
//! keeps the lockstep, resumes after a kill and ends with the run.

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr, Setup};

/// Starts the test's world with `args`, printing its summary as JSON.
fn world(t: &mut Setup, args: &[&str]) -> usize {
    let mut cmd = t.world();
    cmd.args(["--json", "--connect-timeout", "30"]).args(args);
    t.spawn(cmd)
}

/// Starts the example agent for block `k`.
fn my_agent(t: &mut Setup, k: u32) -> usize {
    let mut cmd = t.my_agent(k);
    cmd.args(["--connect-timeout", "30"]);
    t.spawn(cmd)
}

#[test]
fn an_agent_binary_of_ones_own_drives_a_block_beside_robot_agent() {
    let mut t = setup("my-agent");
    let w = world(&mut t, &["--agents", "2", "--steps", "400"]);
    let mut a0 = t.agent(0);
    a0.args(["--connect-timeout", "30"]);
    let a0 = t.spawn(a0);
    let a1 = my_agent(&mut t, 1);
    let out = t.wait(w, Duration::from_secs(120));
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 400);
    assert_eq!(s["commands_missed"], 0, "the lockstep held");
    assert_eq!(
        s["faults"]["commands_rejected"], 0,
        "{}",
        s["commands_rejected"]
    );
    let robots = s["robots"].as_array().unwrap();
    let foraged = |r: &serde_json::Value| {
        r["foraged_red"].as_u64().unwrap() + r["foraged_green"].as_u64().unwrap()
    };
    let ours: u64 = robots[10..].iter().map(foraged).sum();
    let paper: u64 = robots[..10].iter().map(foraged).sum();
    assert!(ours > 0, "the greedy robots forage: {s}");
    assert!(paper > 0, "the paper's robots forage beside them: {s}");
    for a in [a0, a1] {
        let out = t.wait(a, Duration::from_secs(10));
        assert!(
            out.status.success(),
            "an agent ends with the run: {}",
            stderr(&out)
        );
    }
}

#[test]
fn an_agent_binary_of_ones_own_resumes_after_a_kill() {
    let mut t = setup("my-agent-resume");
    let w = world(&mut t, &["--agents", "1", "--steps", "100000000"]);
    let a = my_agent(&mut t, 0);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    t.signal(a, libc::SIGKILL);
    let again = my_agent(&mut t, 0);
    assert!(
        t.wait_for_agent(0, Duration::from_secs(30)),
        "the new agent claims block 0"
    );
    let resumed = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(resumed + 20, Duration::from_secs(30)),
        "the world goes on with the new agent"
    );
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert_eq!(json(&out)["faults"]["restarts"], 1);
    let out = t.wait(again, Duration::from_secs(10));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("my_agent: robots 0-19: resumed 20 controllers"),
        "the new agent resumes every robot: {}",
        stderr(&out)
    );
}

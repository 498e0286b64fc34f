//! Processes by hand and by `swarm run`: ownership of robots, bad input before anything
//! starts, and clean-up after Ctrl-C.

use std::time::{Duration, Instant};
use swarmlab_tests::{alive, children_of, json, setup, stderr};

#[test]
fn world_and_agents_started_by_hand_run_the_scenario() {
    let mut t = setup("byhand");
    let mut world = t.world();
    world.args(["--agents", "2", "--steps", "200", "--json"]);
    let w = t.spawn(world);
    let agents: Vec<usize> = ["0-9", "10-19"]
        .into_iter()
        .map(|robots| {
            let cmd = t.agent_for(robots);
            t.spawn(cmd)
        })
        .collect();
    let out = t.wait(w, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 200);
    for a in agents {
        let out = t.wait(a, Duration::from_secs(10));
        assert!(
            out.status.success(),
            "agent {a} exits 0 at the end: {}",
            stderr(&out)
        );
    }
}

#[test]
fn a_world_started_by_hand_without_json_says_how_its_run_ended() {
    let mut t = setup("byhand-text");
    let mut world = t.world();
    world.args([
        "--agents", "1", "--robots", "4", "--pucks", "10", "--steps", "100",
    ]);
    let w = t.spawn(world);
    let a = {
        let cmd = t.agent_for("0-3");
        t.spawn(cmd)
    };
    let out = t.wait(w, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("world-server: finished after 100 of 100 ticks, model history2, seed 1:"),
        "{text}"
    );
    let digest = text.trim_end().rsplit(' ').next().unwrap();
    assert_eq!(digest.len(), 64, "the state digest ends the line: {text}");
    assert!(t.wait(a, Duration::from_secs(10)).status.success());
}

#[test]
fn a_second_agent_for_the_same_robots_is_refused() {
    let mut t = setup("owner");
    let mut world = t.world();
    world.args([
        "--agents",
        "2",
        "--steps",
        "100000",
        "--connect-timeout",
        "30",
    ]);
    t.spawn(world);
    let first = t.agent_for("0-9");
    let first = t.spawn(first);
    assert!(
        t.wait_for_agent(0, Duration::from_secs(30)),
        "the first agent claims robots 0-9"
    );
    let second = t.agent_for("0-9");
    let out = t.output(second, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("robots 0-9 are already driven by another live agent"),
        "{}",
        stderr(&out)
    );
    assert!(alive(t.pid(first)), "the owner keeps running");

    // A range that is not a block of the layout is refused with the layout.
    let odd = t.agent_for("0-4");
    let out = t.output(odd, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("0-9, 10-19"), "{}", stderr(&out));
}

#[test]
fn bad_scenarios_exit_2_naming_the_field_before_anything_starts() {
    let mut t = setup("badcfg");
    let unknown = t.path("unknown.toml");
    std::fs::write(&unknown, "robots = 20\nrobotz = 3\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--robots".into(), "-3".into()], "robots"),
        (vec!["--agents".into(), "30".into()], "agents"),
        (vec!["--model".into(), "bees".into()], "model"),
        (
            vec!["--schedule".into(), "0:0.3,2000:0.8,1000:0.5".into()],
            "schedule",
        ),
        (vec!["--robots".into(), "5000".into()], "robots"),
        (
            vec!["--config".into(), unknown.display().to_string()],
            "robotz",
        ),
    ];
    for (args, field) in cases {
        let mut cmd = t.swarm();
        cmd.args(["run", "--no-record"]).args(&args);
        let out = t.output(cmd, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(field),
            "{args:?} names {field}: {}",
            stderr(&out)
        );
        assert!(out.stdout.is_empty());
    }
    let mut world = t.world();
    world.args(["--queue-len", "0"]);
    let out = t.output(world, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("queue_len"));
}

#[test]
fn ctrl_c_stops_every_process_and_the_next_run_starts_clean() {
    let mut t = setup("ctrlc");
    let trace = t.path("ctrlc.mcap");
    let mut cmd = t.swarm_run();
    cmd.args(["--json", "--steps", "100000000", "--agents", "3"])
        .arg("--record")
        .arg(&trace);
    let i = t.spawn(cmd);
    let pid = t.pid(i);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    // The world ticks, so the agents and the recorder are up: they are its siblings.
    let until = Instant::now() + Duration::from_secs(30);
    let mut kids = children_of(pid);
    while kids.len() < 5 && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(50));
        kids = children_of(pid);
    }
    assert_eq!(kids.len(), 5, "a world, a recorder and three agents");
    t.signal(i, libc::SIGINT);
    let out = t.wait(i, Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["aborted"], true);
    assert!(s["ticks"].as_u64().unwrap() > 0);
    for k in kids {
        assert!(!alive(k), "process {k} outlived swarm run");
    }
    let mut analyze = t.swarm();
    analyze
        .args(["analyze", "--out"])
        .arg(t.path("analysis"))
        .arg(&trace);
    let analysed = t.output(analyze, Duration::from_secs(60));
    assert!(
        analysed.status.success(),
        "the interrupted run's trace is finished and readable: {}",
        stderr(&analysed)
    );
    // Same prefix again: nothing left behind blocks it.
    let mut again = t.swarm_run();
    again.args(["--json", "--steps", "50", "--agents", "3", "--no-record"]);
    let out = t.output(again, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn usage_errors_exit_2_in_every_verb() {
    let mut t = setup("usage");
    let cases: &[&[&str]] = &[
        &["run", "--agents", "0"],
        &["run", "--connect-timeout", "0"],
        &["run", "--agent-cmd", ""],
        &["run", "--external-agent", "99"],
        &["record", "--run", "bad name!"],
        &["record", "--run", "x", "--connect-timeout=-1"],
        &["kill", "--run", "bad name!", "--agent", "1"],
        &["experiment", "--models", "foo"],
        &["export", "t.mcap", "--format", "xlsx", "--out", "x"],
        &["analyze"],
        &["info"],
        &["bench", "--no-such-flag"],
        &["no-such-verb"],
    ];
    for args in cases {
        let mut cmd = t.swarm();
        cmd.args(*args);
        let out = t.output(cmd, Duration::from_secs(60));
        assert_eq!(
            out.status.code(),
            Some(2),
            "swarm {}: {}",
            args.join(" "),
            stderr(&out)
        );
        let err = stderr(&out);
        assert!(
            err.starts_with("error:") || err.starts_with(&format!("swarm {}:", args[0])),
            "swarm {}: one prefix style: {err}",
            args.join(" ")
        );
    }
}

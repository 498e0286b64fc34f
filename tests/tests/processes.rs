//! Processes by hand and by `swarm run`: ownership of robots, bad input before anything
//! starts, and clean-up after Ctrl-C.

use std::process::Command;
use std::time::{Duration, Instant};
use swarmlab_tests::{alive, bins, children_of, json, prefix, stderr, Procs};

#[test]
fn world_and_agents_started_by_hand_run_the_scenario() {
    let run = prefix("byhand");
    let mut procs = Procs::default();
    let mut world = Command::new(&bins().world);
    world.args(["--run", &run, "--agents", "2", "--steps", "200", "--json"]);
    let w = procs.spawn(world);
    for robots in ["0-9", "10-19"] {
        let mut agent = Command::new(&bins().agent);
        agent.args(["--run", &run, "--robots", robots]);
        procs.spawn(agent);
    }
    let out = procs.wait(w, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 200);
    for a in [1, 2] {
        let out = procs.wait(a, Duration::from_secs(10));
        assert!(
            out.status.success(),
            "agent {a} exits 0 at the end: {}",
            stderr(&out)
        );
    }
}

#[test]
fn a_second_agent_for_the_same_robots_is_refused() {
    let run = prefix("owner");
    let mut procs = Procs::default();
    let mut world = Command::new(&bins().world);
    world.args([
        "--run",
        &run,
        "--agents",
        "2",
        "--steps",
        "100000",
        "--connect-timeout",
        "30",
    ]);
    procs.spawn(world);
    let mut first = Command::new(&bins().agent);
    first.args(["--run", &run, "--robots", "0-9"]);
    let first = procs.spawn(first);
    // Wait until the first agent owns its block (its process has started and joined).
    std::thread::sleep(Duration::from_millis(500));
    let mut second = Command::new(&bins().agent);
    second.args(["--run", &run, "--robots", "0-9"]);
    let second = procs.spawn(second);
    let out = procs.wait(second, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("robots 0-9 are already driven by another live agent"),
        "{}",
        stderr(&out)
    );
    assert!(alive(procs.pids()[first]), "the owner keeps running");

    // A range that is not a block of the layout is refused with the layout.
    let mut odd = Command::new(&bins().agent);
    odd.args(["--run", &run, "--robots", "0-4"]);
    let odd = procs.spawn(odd);
    let out = procs.wait(odd, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("0-9, 10-19"), "{}", stderr(&out));
}

#[test]
fn bad_scenarios_exit_2_naming_the_field_before_anything_starts() {
    let dir = std::env::temp_dir().join(prefix("badcfg"));
    std::fs::create_dir_all(&dir).unwrap();
    let unknown = dir.join("unknown.toml");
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
        let out = Command::new(&bins().swarm)
            .args(["run", "--no-record"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(field),
            "{args:?} names {field}: {}",
            stderr(&out)
        );
        assert!(out.stdout.is_empty());
    }
    let out = Command::new(&bins().world)
        .args(["--queue-len", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("queue_len"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ctrl_c_stops_every_process_and_the_next_run_starts_clean() {
    let run = prefix("ctrlc");
    let mut procs = Procs::default();
    let trace = std::env::temp_dir().join(format!("{run}.mcap"));
    let mut cmd = Command::new(&bins().swarm);
    cmd.args([
        "run",
        "--json",
        "--steps",
        "100000000",
        "--agents",
        "3",
        "--run-prefix",
        &run,
    ])
    .arg("--record")
    .arg(&trace);
    let i = procs.spawn(cmd);
    let pid = procs.pids()[i];
    // Wait until the world and the agents run.
    let until = Instant::now() + Duration::from_secs(30);
    let mut kids = Vec::new();
    while Instant::now() < until {
        kids = children_of(pid);
        if kids.len() == 5 {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(kids.len(), 5, "a world, a recorder and three agents");
    assert!(
        swarmlab_tests::wait_for_tick(&run, 1, Duration::from_secs(30)),
        "the run never started"
    );
    procs.signal(i, libc::SIGINT);
    let out = procs.wait(i, Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["aborted"], true);
    assert!(s["ticks"].as_u64().unwrap() > 0);
    for k in kids {
        assert!(!alive(k), "process {k} outlived swarm run");
    }
    let analysed = Command::new(&bins().swarm)
        .args(["analyze", "--out"])
        .arg(std::env::temp_dir().join(format!("{run}-analysis")))
        .arg(&trace)
        .output()
        .unwrap();
    assert!(
        analysed.status.success(),
        "the interrupted run's trace is finished and readable: {}",
        stderr(&analysed)
    );
    let _ = std::fs::remove_file(&trace);
    // Same prefix again: nothing left behind blocks it.
    let out = Command::new(&bins().swarm)
        .args([
            "run",
            "--json",
            "--steps",
            "50",
            "--agents",
            "3",
            "--no-record",
            "--run-prefix",
            &run,
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
}

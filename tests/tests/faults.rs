//! Faults across real processes: agents killed (and restarted), the world killed, and a
//! rogue agent sending malformed commands over iceoryx2. Nothing crashes, everything is
//! counted, no process or shared-memory resource is left behind.

use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Side};
use swarmlab_protocol::command::COMMAND_HELLO;
use swarmlab_protocol::frame::FRAME_FINAL;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{CommandHeader, RobotCommand};
use swarmlab_tests::{alive, json, setup, stderr, Setup};

/// Starts the test's world with `args`, printing its summary as JSON.
fn world(t: &mut Setup, args: &[&str]) -> usize {
    let mut cmd = t.world();
    cmd.args(["--json", "--connect-timeout", "30"]).args(args);
    t.spawn(cmd)
}

/// Starts the test's agent for block `k`.
fn agent(t: &mut Setup, k: u32) -> usize {
    let mut cmd = t.agent(k);
    cmd.args(["--connect-timeout", "30"]);
    t.spawn(cmd)
}

/// Dead nodes of run `run` left on the machine: every process that dies must be cleaned up
/// by a survivor (other tests' runs, going on in parallel, are not counted).
fn dead_nodes(run: &str) -> usize {
    use iceoryx2::node::NodeView;
    let ours = format!("swarmlab/{run}/");
    let mut dead = 0;
    let _ = Node::<ipc::Ipc>::list(ipc::config().unwrap(), |state| {
        if let NodeState::Dead(view) = &state {
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_string());
            if name.is_some_and(|n| n.starts_with(&ours)) {
                dead += 1;
            }
        }
        CallbackProgression::Continue
    });
    dead
}

#[test]
fn a_killed_agent_goes_offline_and_a_restarted_one_resumes() {
    let mut t = setup("restart");
    let w = world(&mut t, &["--agents", "2", "--steps", "100000000"]);
    let a0 = agent(&mut t, 0);
    agent(&mut t, 1);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    t.signal(a0, libc::SIGKILL);
    // The world finds block 0 gone at its next liveness check; ticks go on without it.
    let before = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(before + 20, Duration::from_secs(30)),
        "the world goes on without block 0"
    );
    let again = agent(&mut t, 0);
    assert!(
        t.wait_for_agent(0, Duration::from_secs(30)),
        "the new agent claims block 0"
    );
    let resumed = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(resumed + 20, Duration::from_secs(30)),
        "the world goes on with the new agent"
    );
    // An orderly stop: the world summarises what it did and ends the agents.
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["aborted"], true);
    assert!(s["ticks"].as_u64().unwrap() > 0, "the world kept ticking");
    assert_eq!(s["faults"]["agents_lost"], 1);
    assert_eq!(s["faults"]["restarts"], 1);
    let missed = s["commands_missed"].as_u64().unwrap();
    assert!(
        missed > 0 && missed.is_multiple_of(10),
        "whole block-ticks missed: {missed}"
    );
    assert!(
        stderr(&out).contains("agent 0 (robots 0-9) is gone"),
        "{}",
        stderr(&out)
    );
    let out = t.wait(again, Duration::from_secs(10));
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("resumed 10 controllers"),
        "the new agent resumes every robot: {}",
        stderr(&out)
    );
}

#[test]
fn a_killed_world_ends_every_agent_quickly_and_cleanly() {
    let mut t = setup("worldkill");
    let w = world(&mut t, &["--agents", "3", "--steps", "100000000"]);
    let agents: Vec<usize> = (0..3).map(|k| agent(&mut t, k)).collect();
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    t.signal(w, libc::SIGKILL);
    // Each agent notices the dead world by itself (its liveness check after 0.5 s of
    // silence) and exits with code 3; the wait only bounds a hang.
    for a in agents {
        let out = t.wait(a, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
        assert!(
            stderr(&out).contains("world-server of run"),
            "{}",
            stderr(&out)
        );
    }
    for pid in t.procs.pids() {
        assert!(
            !alive(pid),
            "process {pid} left behind: {:?}",
            std::fs::read_to_string(format!("/proc/{pid}/stat"))
        );
    }
    // The next run with the same prefix starts clean.
    let mut again = t.swarm_run();
    again.args(["--json", "--steps", "30", "--agents", "3", "--no-record"]);
    let out = t.output(again, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(dead_nodes(&t.prefix), 0, "dead nodes are cleaned up");
}

#[test]
fn a_rogue_agents_malformed_commands_are_counted_and_nothing_crashes() {
    let mut t = setup("rogue");
    let w = world(
        &mut t,
        &[
            "--agents", "1", "--robots", "4", "--steps", "20", "--pucks", "5",
        ],
    );
    let p = RunPrefix::new(&t.prefix).unwrap();
    let node = ipc::node(&p.node("rogue")).unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    // The world creates the block's resume service last: once it opens, all of them do.
    loop {
        if ipc::resume_service(&node, &p, 0, Side::Open).is_ok() {
            break;
        }
        assert!(Instant::now() < until, "the world never appeared");
        std::thread::sleep(Duration::from_millis(20));
    }
    let commands = ipc::command_service(&node, &p, 0, Side::Open).unwrap();
    let publisher = commands
        .publisher_builder()
        .initial_max_slice_len(8)
        .create()
        .unwrap();
    let frames = ipc::frame_service(&node, &p, 0, Side::Open)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let _resume = ipc::resume_service(&node, &p, 0, Side::Open)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let wake = ipc::world_wake_service(&node, &p, 1, Side::Open)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let send = |tick: u64, flags: u32, cmds: &[RobotCommand]| {
        let s = publisher.loan_slice_uninit(cmds.len()).unwrap();
        let mut s = s.write_from_slice(cmds);
        *s.user_header_mut() = CommandHeader {
            tick,
            agent: 0,
            flags,
        };
        s.send().unwrap();
        wake.notify().unwrap();
    };
    send(0, COMMAND_HELLO, &[]);
    let mut answered = 0;
    while answered < 20 {
        assert!(Instant::now() < until, "no frames from the world");
        let Ok(Some(sample)) = frames.receive() else {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        let tick = sample.user_header().tick;
        if sample.user_header().flags & FRAME_FINAL != 0 {
            break;
        }
        let mut cmds = [RobotCommand::null(tick, 0, 0); 4];
        for (i, c) in cmds.iter_mut().enumerate() {
            c.robot = i as u32;
        }
        cmds[0].turn = f32::NAN; // not finite
        cmds[1].color = 9; // unknown colour
        cmds[2].robot = 3; // another robot's slot
        cmds[3].speed = 5.0; // too fast
        if tick % 2 == 1 {
            cmds[3].tick = tick + 7; // another tick wins over the speed
        }
        send(tick, 0, &cmds);
        answered += 1;
    }
    let out = t.wait(w, Duration::from_secs(30));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    let r = &s["commands_rejected"];
    assert_eq!(r["not_finite"], 20);
    assert_eq!(r["unknown_color"], 20);
    assert_eq!(r["wrong_robot"], 20);
    assert_eq!(r["speed_out_of_range"], 10);
    assert_eq!(r["wrong_tick"], 10);
    assert_eq!(s["faults"]["commands_rejected"], 80);
    for robot in s["robots"].as_array().unwrap() {
        assert_eq!(robot["commands_rejected"], 20);
    }
}

#[test]
fn chaos_kills_and_restarts_agents_and_the_run_completes_with_a_whole_trace() {
    let mut t = setup("chaos");
    let trace = t.path("chaos.mcap");
    let mut cmd = t.swarm_run();
    cmd.args(["--json", "--steps", "1000", "--agents", "5"])
        .args(["--chaos-kill-every", "100", "--chaos-restart-after", "20"])
        .arg("--record")
        .arg(&trace);
    let out = t.output(cmd, Duration::from_secs(120));
    let s = json(&out);
    assert_eq!(s["ticks"], 1000, "every tick done despite the kills");
    let f = &s["faults"];
    // Exit 0 when every block lost was taken back, else 3 (completed with faults), and
    // then stderr says so.
    let unrestored = f["agents_lost"].as_u64().unwrap() > f["restarts"].as_u64().unwrap();
    assert_eq!(
        out.status.code(),
        Some(if unrestored { 3 } else { 0 }),
        "{}",
        stderr(&out)
    );
    if unrestored {
        assert!(
            stderr(&out).contains("lost and not restored"),
            "{}",
            stderr(&out)
        );
    }
    assert_eq!(f["kills"], 9, "a kill at ticks 100, 200, ..., 900");
    let log = f["log"].as_array().unwrap();
    let restarts = log.iter().filter(|r| r["action"] == "restart").count();
    // Every kill with time for its restart left before the end is followed by one: the
    // restart comes 20 ticks after the kill, seen through the world's progress reports
    // (every 16 ticks), so up to 20 + 2 × 16 ticks. A kill that lands late on a loaded
    // machine may leave no time for it.
    let in_time = log
        .iter()
        .filter(|r| r["action"] == "kill" && r["tick"].as_u64().unwrap() + 52 < 1000)
        .count();
    assert!(restarts >= in_time, "killed agents come back: {log:?}");
    // The world's side: it found killed agents gone and took restarted ones back (how many
    // of each depends on timing: a kill and restart can both fall between two of its checks).
    assert!(f["agents_lost"].as_u64().unwrap() >= 1, "{f}");
    assert!(f["restarts"].as_u64().unwrap() >= 1, "{f}");
    assert!(stderr(&out).contains("resumed"), "{}", stderr(&out));

    let dir = t.path("analysis");
    let mut analyze = t.swarm();
    analyze.args(["analyze", "--out"]).arg(&dir).arg(&trace);
    let an = t.output(analyze, Duration::from_secs(60));
    assert!(an.status.success(), "{}", stderr(&an));
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let a: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(a["ticks"], 1000);
    assert_eq!(a["foraged"], s["foraged"], "the trace agrees with the run");
    assert_eq!(a["task_changes"], s["task_changes"]);
    assert_eq!(a["recording"]["truncated"], false);
    assert_eq!(a["recording"]["gaps"].as_array().unwrap().len(), 0);
}

#[test]
fn swarm_kill_finds_and_kills_one_agent_of_a_running_run() {
    let mut t = setup("cli-kill");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json",
        "--steps",
        "100000000",
        "--agents",
        "2",
        "--no-record",
    ]);
    let i = t.spawn(cmd);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    let kill = |t: &mut Setup, what: &[&str]| {
        let mut cmd = t.swarm();
        cmd.args(["kill", "--run", &t.prefix]).args(what);
        t.output(cmd, Duration::from_secs(30))
    };
    let out = kill(&mut t, &["--robot", "15"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("robot-agent 1 (robots 10-19)"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let bad = kill(&mut t, &["--agent", "7"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(stderr(&bad).contains("not 7"), "{}", stderr(&bad));
    // The world finds the killed agent gone at its next liveness check, within ticks.
    let now = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(t.wait_for_tick(now + 20, Duration::from_secs(30)));
    t.signal(i, libc::SIGINT);
    let out = t.wait(i, Duration::from_secs(20));
    let s = json(&out);
    assert_eq!(s["faults"]["agents_lost"], 1, "{}", stderr(&out));
    let none = kill(&mut t, &["--world"]);
    assert_eq!(
        none.status.code(),
        Some(1),
        "the run is over: nothing to kill"
    );
}

#[test]
fn a_chaos_runs_text_summary_counts_its_kills_and_restarts() {
    let mut t = setup("chaos-text");
    let mut cmd = t.swarm_run();
    // Paced (200 ticks a second), so a killed block's restart joins before the run ends.
    cmd.args(["--steps", "400", "--agents", "2", "--no-record"])
        .args(["--realtime", "2"])
        .args(["--chaos-kill-every", "100", "--chaos-restart-after", "20"]);
    let out = t.output(cmd, Duration::from_secs(120));
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("Faults: "))
        .unwrap_or_else(|| panic!("no Faults line in the summary:\n{text}"));
    assert!(
        line.starts_with("Faults: 3 agent processes killed, "),
        "kills at ticks 100, 200 and 300: {line}"
    );
    // "…, N restart(s) (the log …)": the first kill's block comes back 20 ticks later.
    let restarts: u64 = line
        .split(" restart")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no restart count: {line}"));
    assert!(restarts >= 1, "{line}");

    // A run without faults keeps its summary as it was: no such line.
    let mut clean = t.swarm_run();
    clean.args(["--steps", "50", "--agents", "2", "--no-record"]);
    let out = t.output(clean, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("State digest: "), "{text}");
    assert!(!text.contains("Faults: "), "{text}");
}

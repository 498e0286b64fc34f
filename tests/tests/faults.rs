//! Faults across real processes: agents killed (and restarted), the world killed, and a
//! rogue agent sending malformed commands over iceoryx2. Nothing crashes, everything is
//! counted, no process or shared-memory resource is left behind.

use iceoryx2::prelude::*;
use services::command::COMMAND_HELLO;
use services::ipc::{self, Side};
use services::names::RunPrefix;
use services::{CommandHeader, RobotCommand};
use std::process::Command;
use std::time::{Duration, Instant};
use swarm_tests::{alive, bins, json, prefix, Procs};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn world(procs: &mut Procs, run: &str, args: &[&str]) -> usize {
    let mut cmd = Command::new(&bins().world);
    cmd.args(["--run", run, "--json", "--connect-timeout", "30"])
        .args(args);
    procs.spawn(cmd)
}

fn agent(procs: &mut Procs, run: &str, k: u32) -> usize {
    let mut cmd = Command::new(&bins().agent);
    cmd.args([
        "--run",
        run,
        "--agent",
        &k.to_string(),
        "--connect-timeout",
        "30",
    ]);
    procs.spawn(cmd)
}

/// Dead nodes left on the machine (all runs): every process that dies must be cleaned up by
/// a survivor.
fn dead_nodes() -> usize {
    let mut dead = 0;
    let _ = Node::<ipc::Ipc>::list(Config::global_config(), |state| {
        if matches!(state, NodeState::Dead(_)) {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    dead
}

#[test]
fn a_killed_agent_goes_offline_and_a_restarted_one_resumes() {
    let run = prefix("restart");
    let mut procs = Procs::default();
    let w = world(&mut procs, &run, &["--agents", "2", "--steps", "100000000"]);
    let a0 = agent(&mut procs, &run, 0);
    agent(&mut procs, &run, 1);
    std::thread::sleep(Duration::from_millis(700));
    procs.signal(a0, libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(300));
    let again = agent(&mut procs, &run, 0);
    std::thread::sleep(Duration::from_millis(1000));
    // An orderly stop: the world summarises what it did and ends the agents.
    procs.signal(w, libc::SIGINT);
    let out = procs.wait(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["aborted"], true);
    assert!(s["ticks"].as_u64().unwrap() > 0, "the world kept ticking");
    assert_eq!(s["faults"]["agents_lost"], 1);
    assert_eq!(s["faults"]["restarts"], 1);
    let missed = s["faults"]["ticks_missed"].as_u64().unwrap();
    assert!(
        missed > 0 && missed.is_multiple_of(10),
        "whole block-ticks missed: {missed}"
    );
    assert!(
        stderr(&out).contains("agent 0 (robots 0-9) is gone"),
        "{}",
        stderr(&out)
    );
    let out = procs.wait(again, Duration::from_secs(10));
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("resumed 10 controllers"),
        "the new agent resumes every robot: {}",
        stderr(&out)
    );
}

#[test]
fn a_killed_world_ends_every_agent_quickly_and_cleanly() {
    let run = prefix("worldkill");
    let mut procs = Procs::default();
    let w = world(&mut procs, &run, &["--agents", "3", "--steps", "100000000"]);
    let agents: Vec<usize> = (0..3).map(|k| agent(&mut procs, &run, k)).collect();
    std::thread::sleep(Duration::from_millis(700));
    procs.signal(w, libc::SIGKILL);
    let killed = Instant::now();
    for a in agents {
        let out = procs.wait(a, Duration::from_secs(5));
        assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
        assert!(
            stderr(&out).contains("world-server of run"),
            "{}",
            stderr(&out)
        );
    }
    assert!(
        killed.elapsed() < Duration::from_secs(3),
        "agents notice a dead world within about a second (took {:?})",
        killed.elapsed()
    );
    for pid in procs.pids() {
        assert!(
            !alive(pid),
            "process {pid} left behind: {:?}",
            std::fs::read_to_string(format!("/proc/{pid}/stat"))
        );
    }
    // The next run with the same prefix starts clean.
    let out = Command::new(&bins().swarm)
        .args([
            "run",
            "--json",
            "--steps",
            "30",
            "--agents",
            "3",
            "--no-record",
            "--run-prefix",
            &run,
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(dead_nodes(), 0, "dead nodes are cleaned up");
}

#[test]
fn a_rogue_agents_malformed_commands_are_counted_and_nothing_crashes() {
    let run = prefix("rogue");
    let mut procs = Procs::default();
    let w = world(
        &mut procs,
        &run,
        &[
            "--agents", "1", "--robots", "4", "--steps", "20", "--pucks", "5",
        ],
    );
    let p = RunPrefix::new(&run).unwrap();
    let node = ipc::node(&p.node("rogue")).unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    let commands = loop {
        if let Ok(s) = ipc::command_service(&node, &p, 0, Side::Open) {
            break s;
        }
        assert!(Instant::now() < until, "the world never appeared");
        std::thread::sleep(Duration::from_millis(20));
    };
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
        if sample.user_header().flags != 0 {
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
    let out = procs.wait(w, Duration::from_secs(30));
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

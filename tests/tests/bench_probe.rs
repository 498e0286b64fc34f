//! `swarm bench-probe`: the floors' leader runs its lockstep with real agent processes and
//! reaps them; agents die with a killed leader; the in-process probe reports the same digest
//! as `swarm run --in-process`.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn swarm() -> Command {
    Command::new(&swarmlab_tests::bins().swarm)
}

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

use swarmlab_tests::children_of as children;

#[test]
fn floors_run_their_lockstep_and_reap_their_agents() {
    for transport in ["iceoryx2", "iceoryx2-batched", "uds"] {
        let out = swarm()
            .args(["bench-probe", "floor", "--transport", transport])
            .args(["--robots", "6", "--agents", "3", "--ticks", "300"])
            .output()
            .unwrap();
        let v = json_line(&out);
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
    let mut leader = swarm()
        .args(["bench-probe", "floor", "--transport", "iceoryx2"])
        .args(["--robots", "4", "--agents", "2", "--ticks", "100000000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let until = Instant::now() + Duration::from_secs(20);
    let agents = loop {
        let c = children(leader.id());
        if c.len() == 2 {
            break c;
        }
        assert!(Instant::now() < until, "the agents did not start");
        std::thread::sleep(Duration::from_millis(20));
    };
    // Past the connection phase (an agent that cannot connect exits by itself).
    std::thread::sleep(Duration::from_millis(800));
    leader.kill().unwrap();
    leader.wait().unwrap();
    let until = Instant::now() + Duration::from_secs(5);
    while agents
        .iter()
        .any(|p| std::path::Path::new(&format!("/proc/{p}")).exists() && is_running(*p))
    {
        assert!(
            Instant::now() < until,
            "floor agents {agents:?} outlived their leader"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn is_running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            let close = s.rfind(')')?;
            s[close + 2..].split_whitespace().next().map(|st| st != "Z")
        })
        .unwrap_or(false)
}

#[test]
fn the_inprocess_probe_runs_the_engine() {
    let args = [
        "--robots", "12", "--pucks", "30", "--steps", "200", "--seed", "3",
    ];
    let probe = json_line(
        &swarm()
            .args(["bench-probe", "inprocess"])
            .args(args)
            .output()
            .unwrap(),
    );
    let run = json_line(
        &swarm()
            .args(["run", "--in-process", "--no-record", "--json"])
            .args(args)
            .output()
            .unwrap(),
    );
    assert_eq!(probe["state_digest"], run["state_digest"]);
    assert_eq!(probe["ticks"], 200);
    assert!(probe["peak_rss_bytes"].as_u64().unwrap() > 0);
}

//! Two machines on one: the world in one network namespace, its agents in another, joined by
//! a veth pair with private addresses of the test's own (traffic stays inside the two
//! namespaces; [`swarmlab_proc::netns`] makes and deletes them). Needs root and network
//! namespaces; without them each test says so and passes as skipped (the loopback variants
//! in `remote.rs` still run). Delay and loss come from `tc netem` where the kernel has it,
//! and otherwise from a small TCP relay in the agents' namespace (see the impaired-link
//! test).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::AsRawFd;
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_proc::netns::{self, Pair};
use swarmlab_tests::{bins, json, setup, stderr, Setup};

/// The test's commands in the pair's namespaces.
trait InPair {
    fn world(&self, t: &Setup) -> Command;
    fn agent(&self, t: &Setup, k: u32, endpoint: &str) -> Command {
        self.agent_within(t, k, endpoint, 60)
    }
    fn agent_within(&self, t: &Setup, k: u32, endpoint: &str, seconds: u32) -> Command;
}

impl InPair for Pair {
    fn world(&self, t: &Setup) -> Command {
        let mut c = self.in_world(&bins().world, &t.dir);
        c.args(["--run", &t.prefix]);
        c
    }

    fn agent_within(&self, t: &Setup, k: u32, endpoint: &str, seconds: u32) -> Command {
        let mut c = self.in_agents(&bins().agent, &t.dir);
        c.args(["--run", &t.prefix, "--agent", &k.to_string()])
            .args(["--zenoh-connect", endpoint])
            .args(["--connect-timeout", &seconds.to_string()]);
        c
    }
}

/// The pair, or `None` after saying why the test is skipped.
fn pair_or_skip(test: &str, tag: &str) -> Option<Pair> {
    match Pair::make(tag) {
        Ok(p) => Some(p),
        Err(why) => {
            eprintln!("{test}: skipped: network namespaces are not available here ({why})");
            None
        }
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

#[test]
fn across_namespaces_the_digest_is_the_local_runs_and_a_killed_agent_resumes() {
    let Some(pair) = pair_or_skip("netns digest", "d") else {
        return;
    };
    let mut t = setup("nsdigest");
    let scenario = [
        "--agents", "2", "--robots", "20", "--steps", "200", "--seed", "5",
    ];
    let mut local = t.swarm();
    local
        .args(["run", "--run-prefix", &format!("{}l", t.prefix)])
        .args(scenario)
        .args(["--json", "--no-record"]);
    let local = t.output(local, Duration::from_secs(120));
    assert!(local.status.success(), "{}", stderr(&local));

    let e = pair.world_endpoint(free_port());
    let mut world = pair.world(&t);
    world
        .args(scenario)
        .args(["--json", "--zenoh-listen", &e, "--zenoh-allow-remote"]);
    let w = t.spawn(world);
    let agents: Vec<usize> = (0..2)
        .map(|k| {
            let a = pair.agent(&t, k, &e);
            t.spawn(a)
        })
        .collect();
    let out = t.wait(w, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        json(&local)["state_digest"],
        json(&out)["state_digest"],
        "the world and its agents in two namespaces give the local run's state"
    );
    for a in agents {
        let out = t.wait(a, Duration::from_secs(30));
        assert!(out.status.success(), "{}", stderr(&out));
    }

    // A kill and a resume across the pair.
    let mut t = setup("nskill");
    let e = pair.world_endpoint(free_port());
    let mut world = pair.world(&t);
    world.args([
        "--agents",
        "2",
        "--steps",
        "100000000",
        "--deadline-ms",
        "600000",
        "--json",
        "--zenoh-listen",
        &e,
        "--zenoh-allow-remote",
    ]);
    let w = t.spawn(world);
    let a0 = pair.agent(&t, 0, &e);
    let a0 = t.spawn(a0);
    let a1 = pair.agent(&t, 1, &e);
    t.spawn(a1);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(60)),
        "the run starts"
    );
    t.signal(a0, libc::SIGKILL);
    let before = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(before + 20, Duration::from_secs(60)),
        "the world goes on without block 0 (its token went)"
    );
    let again = pair.agent(&t, 0, &e);
    let again = t.spawn(again);
    let back = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(t.wait_for_tick(back + 50, Duration::from_secs(60)));
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    let s = json(&out);
    assert_eq!(s["faults"]["agents_lost"], 1, "{}", stderr(&out));
    assert_eq!(s["faults"]["restarts"], 1, "{}", stderr(&out));
    let out = t.wait(again, Duration::from_secs(10));
    assert!(
        stderr(&out).contains("resumed 10 controllers"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn across_namespaces_an_unauthenticated_agent_is_refused() {
    let Some(pair) = pair_or_skip("netns refusal", "r") else {
        return;
    };
    use std::os::unix::fs::PermissionsExt;
    let mut t = setup("nsauth");
    let sec = t.path("net.toml");
    std::fs::write(
        &sec,
        "[usrpwd]\nuser = \"swarm\"\npassword = \"correct-horse-9\"\n",
    )
    .unwrap();
    std::fs::set_permissions(&sec, std::fs::Permissions::from_mode(0o600)).unwrap();
    let sec = sec.display().to_string();
    let e = pair.world_endpoint(free_port());
    let mut world = pair.world(&t);
    world.args([
        "--agents",
        "1",
        "--steps",
        "50",
        "--json",
        "--zenoh-listen",
        &e,
        "--zenoh-allow-remote",
        "--zenoh-security",
        &sec,
    ]);
    let w = t.spawn(world);
    let stranger = pair.agent_within(&t, 0, &e, 3);
    let out = t.output(stranger, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no world-server is serving run"),
        "{}",
        stderr(&out)
    );
    let mut ok = pair.agent(&t, 0, &e);
    ok.args(["--zenoh-security", &sec]);
    let ok = t.spawn(ok);
    let out = t.wait(w, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("refused a network connection"),
        "the world logs the refusal: {}",
        stderr(&out)
    );
    assert!(t.wait(ok, Duration::from_secs(30)).status.success());
}

/// What the relay does to the agent's side of the stream while `on` is set. Every chunk
/// waits `delay`. With probability `loss` per chunk (drawn from a stream seeded with
/// `seed`) the chunk is "lost": TCP never loses bytes, it sends them again after a
/// retransmission timeout, and holds back everything behind them meanwhile; so a loss is
/// emulated as TCP shows it, the stream held back `rto` more before the chunk goes on.
#[derive(Clone)]
struct Impairment {
    delay: Duration,
    loss: f64,
    rto: Duration,
    seed: u64,
    on: Arc<AtomicBool>,
    /// Losses emulated so far.
    stalls: Arc<AtomicU64>,
}

/// A small seeded random stream (splitmix64): the same losses for the same seed.
struct Draws(u64);

impl Draws {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A TCP relay inside namespace `ns`: listens on its loopback and forwards to `to`, the
/// agent's side of every connection through `impair`.
struct Relay {
    port: u16,
    stop: Arc<AtomicBool>,
}

impl Relay {
    fn start(ns: &str, to: String, impair: Impairment) -> Relay {
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        let ns = ns.to_string();
        let s = stop.clone();
        std::thread::spawn(move || {
            // This thread (and those it starts) moves into the agents' namespace.
            let f = std::fs::File::open(format!("/run/netns/{ns}")).expect("the namespace");
            // SAFETY: setns on a valid namespace descriptor affects this thread only.
            assert_eq!(unsafe { libc::setns(f.as_raw_fd(), libc::CLONE_NEWNET) }, 0);
            let l = TcpListener::bind("127.0.0.1:0").expect("a relay port");
            tx.send(l.local_addr().unwrap().port()).unwrap();
            l.set_nonblocking(true).unwrap();
            let mut connections = 0u64;
            while !s.load(Ordering::Relaxed) {
                match l.accept() {
                    Ok((agent, _)) => {
                        agent.set_nonblocking(false).unwrap();
                        // The world may not listen yet: the agent's Zenoh tries again.
                        let Ok(world) = TcpStream::connect(&to) else {
                            continue;
                        };
                        let _ = agent.set_nodelay(true);
                        let _ = world.set_nodelay(true);
                        let (a2, w2) = (agent.try_clone().unwrap(), world.try_clone().unwrap());
                        let mut impair = impair.clone();
                        // Each connection its own stream of draws, from the one seed.
                        impair.seed = impair.seed.wrapping_add(connections);
                        connections += 1;
                        std::thread::spawn(move || pump(agent, world, Some(impair)));
                        std::thread::spawn(move || pump(w2, a2, None));
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(5)),
                }
            }
        });
        let port = rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the relay starts");
        Relay { port, stop }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn pump(mut from: TcpStream, mut to: TcpStream, impair: Option<Impairment>) {
    let mut buf = vec![0u8; 64 * 1024];
    let mut draws = Draws(impair.as_ref().map_or(0, |i| i.seed));
    while let Ok(n) = from.read(&mut buf) {
        if n == 0 {
            break;
        }
        if let Some(i) = &impair {
            if i.on.load(Ordering::Relaxed) {
                let mut wait = i.delay;
                if draws.next_f64() < i.loss {
                    i.stalls.fetch_add(1, Ordering::Relaxed);
                    wait += i.rto;
                }
                std::thread::sleep(wait);
            }
        }
        if to.write_all(&buf[..n]).is_err() {
            break;
        }
    }
    let _ = to.shutdown(std::net::Shutdown::Both);
}

/// Which impairment the link got.
enum Impaired {
    /// `tc netem` on the agents' end of the veth pair: every agent's traffic to the world.
    Netem,
    /// The relay, for block 0's agent only (the kernel has no `sch_netem`).
    Relay(Relay, Arc<AtomicU64>),
}

/// The impaired-link test: 40 ms of delay and 5 % loss on the way from agent to world, by
/// `tc qdisc ... netem delay 40ms loss 5%` on the agents' end of the veth pair when the
/// kernel has `sch_netem`, and otherwise (this kind of machine, and CI's) by the relay in
/// the agents' namespace: each chunk from block 0's agent held 40 ms, and with a seeded 5 %
/// chance a further 200 ms, TCP's minimum retransmission timeout (a lost segment stalls the
/// stream until it is sent again). The test prints which ran. Either way the world finishes
/// every tick (the 10 ms deadline applies, it never waits longer), an impaired block's
/// misses are counted per robot in the summary, and the trace has them: every robot's
/// `missed` counter in its last `/robots` record and a `deadline_missed` event per missed
/// tick of the block.
#[test]
fn across_namespaces_a_slow_lossy_link_makes_commands_late_and_never_hangs_the_world() {
    let Some(pair) = pair_or_skip("netns delay", "l") else {
        return;
    };
    let mut t = setup("nsdelay");
    let port = free_port();
    let e = pair.world_endpoint(port);
    // Netem is tried first (with no delay yet: the run starts unimpaired, as with the relay).
    let tc_netem = |verb: &str, rules: &[&str]| {
        let mut args = vec!["netns", "exec", &pair.agents, "tc", "qdisc", verb, "dev"];
        args.extend([pair.agents_dev.as_str(), "root", "netem"]);
        args.extend(rules);
        netns::ip(&args)
    };
    let on = Arc::new(AtomicBool::new(false));
    let impaired = match tc_netem("add", &["delay", "0ms"]) {
        Ok(()) => Impaired::Netem,
        Err(why) => {
            eprintln!("netns delay: tc netem is not available ({why}); the relay emulates the delay and the loss");
            let stalls = Arc::new(AtomicU64::new(0));
            let relay = Relay::start(
                &pair.agents,
                format!("{}:{port}", pair.world_ip),
                Impairment {
                    delay: Duration::from_millis(40),
                    loss: 0.05,
                    rto: Duration::from_millis(200),
                    seed: 13,
                    on: on.clone(),
                    stalls: stalls.clone(),
                },
            );
            Impaired::Relay(relay, stalls)
        }
    };
    let (a0_endpoint, blocks) = match &impaired {
        Impaired::Netem => (e.clone(), vec![0, 1]),
        Impaired::Relay(r, _) => (format!("tcp/127.0.0.1:{}", r.port), vec![0]),
    };
    let steps = 400;
    let mut world = pair.world(&t);
    world.args([
        "--agents",
        "2",
        "--steps",
        &steps.to_string(),
        "--deadline-ms",
        "10",
        "--json",
        "--expect-recorder",
        "--zenoh-listen",
        &e,
        "--zenoh-allow-remote",
    ]);
    let w = t.spawn(world);
    // The recorder joins over shared memory, from any namespace.
    let trace = t.path("impaired.mcap");
    let mut rec = t.swarm();
    rec.args(["record", "--run", &t.prefix, "--out"])
        .arg(&trace);
    let rec = t.spawn(rec);
    let a0 = pair.agent(&t, 0, &a0_endpoint);
    t.spawn(a0);
    let a1 = pair.agent(&t, 1, &e);
    t.spawn(a1);
    assert!(
        t.wait_for_tick(20, Duration::from_secs(60)),
        "the run starts"
    );
    match &impaired {
        Impaired::Netem => tc_netem("change", &["delay", "40ms", "loss", "5%"])
            .expect("netem takes the delay and the loss"),
        Impaired::Relay(..) => on.store(true, Ordering::Relaxed),
    }
    let out = t.wait(w, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    let ran = match &impaired {
        Impaired::Netem => "tc netem delay 40ms loss 5% on the veth pair".to_string(),
        Impaired::Relay(_, stalls) => format!(
            "the relay: 40 ms per chunk, 5 % of chunks held 200 ms more ({} were)",
            stalls.load(Ordering::Relaxed)
        ),
    };
    eprintln!("netns delay: impairment that ran: {ran}");
    assert_eq!(s["ticks"], steps, "the world finishes its ticks");
    let missed = s["commands_missed"].as_u64().unwrap();
    assert!(
        missed.is_multiple_of(10),
        "misses count whole blocks of 10 robots: {missed}"
    );
    assert_eq!(
        s["faults"]["agents_lost"], 0,
        "a slow agent is not a dead one"
    );
    let per_robot = |id: usize| s["robots"][id]["commands_missed"].as_u64().unwrap();
    for &k in &blocks {
        let first = per_robot(k * 10);
        assert!(
            first > 0,
            "block {k}'s commands behind the slow link are late: {s}"
        );
        for id in k * 10..k * 10 + 10 {
            assert_eq!(per_robot(id), first, "robot {id} misses with its block");
        }
        assert!(
            stderr(&out).contains(&format!(
                "agent {k} (robots {}-{}) missed its deadline",
                k * 10,
                k * 10 + 9
            )),
            "{}",
            stderr(&out)
        );
    }

    // The trace records them: per robot, and as one event per missed tick of a block.
    let r = t.wait(rec, Duration::from_secs(60));
    assert!(r.status.success(), "{}", stderr(&r));
    let tr = swarmlab_trace::read::read_trace(&trace).expect("the trace reads");
    assert!(!tr.truncated, "the recorder finished the trace");
    let last = tr.robots.last().expect("robot records");
    assert_eq!(last.tick.0, steps);
    for rob in &last.robots {
        assert_eq!(
            rob.missed as u64,
            per_robot(rob.id as usize),
            "robot {}'s misses in the trace and the summary",
            rob.id
        );
    }
    for &k in &blocks {
        let events = tr
            .events
            .iter()
            .flat_map(|m| &m.events)
            .filter(|ev| {
                matches!(ev, swarmlab_trace::messages::EventJson::DeadlineMissed { agent, .. } if *agent == k as u32)
            })
            .count() as u64;
        assert_eq!(
            events,
            per_robot(k * 10),
            "one deadline_missed event per missed tick of block {k}"
        );
    }
    drop(impaired);
}

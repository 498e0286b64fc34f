//! Two machines on one: the world in one network namespace, its agents in another, joined by
//! a veth pair with private addresses of the test's own (traffic stays inside the two
//! namespaces). Needs root and network namespaces; without them each test says so and
//! passes as skipped (the loopback variants in `remote.rs` still run). Delay is injected by
//! a small TCP relay in the agents' namespace (the kernel here has no `netem`).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::AsRawFd;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use swarmlab_tests::{bins, json, setup, stderr, Setup};

/// The two namespaces and their veth pair; deleted on drop, on every exit path.
struct Pair {
    world: String,
    agents: String,
    world_ip: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Pair {
    /// Makes the pair, or says why it cannot be made here.
    fn make(tag: &str) -> Result<Pair, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("not root".into());
        }
        let id = std::process::id() % 100_000;
        let sub = (id % 200) as u8 + 20;
        // Constructed first, so that a failure half-way is cleaned up by its drop.
        let pair = Pair {
            world: format!("swlw{tag}{id}"),
            agents: format!("swla{tag}{id}"),
            world_ip: format!("10.213.{sub}.1"),
        };
        let (vw, va) = (format!("vw{tag}{id}"), format!("va{tag}{id}"));
        ip(&["netns", "add", &pair.world])?;
        ip(&["netns", "add", &pair.agents])?;
        ip(&["link", "add", &vw, "type", "veth", "peer", "name", &va])?;
        ip(&["link", "set", &vw, "netns", &pair.world])?;
        ip(&["link", "set", &va, "netns", &pair.agents])?;
        let agent_ip = format!("10.213.{sub}.2/30");
        let world_cidr = format!("{}/30", pair.world_ip);
        ip(&["-n", &pair.world, "addr", "add", &world_cidr, "dev", &vw])?;
        ip(&["-n", &pair.agents, "addr", "add", &agent_ip, "dev", &va])?;
        for (ns, dev) in [(&pair.world, &vw), (&pair.agents, &va)] {
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(pair)
    }

    /// `program` in namespace `ns` (`ip netns exec` runs it in place: the process is it).
    fn exec(ns: &str, program: &std::path::Path, dir: &std::path::Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns]).arg(program).current_dir(dir);
        c
    }

    fn world(&self, t: &Setup) -> Command {
        let mut c = Pair::exec(&self.world, &bins().world, &t.dir);
        c.args(["--run", &t.prefix]);
        c
    }

    fn agent(&self, t: &Setup, k: u32, endpoint: &str) -> Command {
        self.agent_within(t, k, endpoint, 60)
    }

    fn agent_within(&self, t: &Setup, k: u32, endpoint: &str, seconds: u32) -> Command {
        let mut c = Pair::exec(&self.agents, &bins().agent, &t.dir);
        c.args(["--run", &t.prefix, "--agent", &k.to_string()])
            .args(["--zenoh-connect", endpoint])
            .args(["--connect-timeout", &seconds.to_string()]);
        c
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end inside it, and so the pair.
        let _ = ip(&["netns", "delete", &self.world]);
        let _ = ip(&["netns", "delete", &self.agents]);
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

    let e = format!("tcp/{}:{}", pair.world_ip, free_port());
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
    let e = format!("tcp/{}:{}", pair.world_ip, free_port());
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
    let e = format!("tcp/{}:{}", pair.world_ip, free_port());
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

/// A TCP relay inside namespace `ns`: listens on its loopback and forwards to `to`, holding
/// every chunk from the agent side for `delay` (late commands) while `slow` is set.
struct Relay {
    port: u16,
    stop: Arc<AtomicBool>,
}

impl Relay {
    fn start(ns: &str, to: String, delay: Duration, slow: Arc<AtomicBool>) -> Relay {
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
                        let slow = slow.clone();
                        std::thread::spawn(move || pump(agent, world, Some((delay, slow))));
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

fn pump(mut from: TcpStream, mut to: TcpStream, delay: Option<(Duration, Arc<AtomicBool>)>) {
    let mut buf = vec![0u8; 64 * 1024];
    while let Ok(n) = from.read(&mut buf) {
        if n == 0 {
            break;
        }
        if let Some((d, slow)) = &delay {
            if slow.load(Ordering::Relaxed) {
                std::thread::sleep(*d);
            }
        }
        if to.write_all(&buf[..n]).is_err() {
            break;
        }
    }
    let _ = to.shutdown(std::net::Shutdown::Both);
}

#[test]
fn across_namespaces_a_delaying_link_makes_commands_late_and_never_hangs_the_world() {
    let Some(pair) = pair_or_skip("netns delay", "l") else {
        return;
    };
    let mut t = setup("nsdelay");
    let port = free_port();
    let e = format!("tcp/{}:{port}", pair.world_ip);
    let slow = Arc::new(AtomicBool::new(false));
    let relay = Relay::start(
        &pair.agents,
        format!("{}:{port}", pair.world_ip),
        Duration::from_millis(40),
        slow.clone(),
    );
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
        "--zenoh-listen",
        &e,
        "--zenoh-allow-remote",
    ]);
    let w = t.spawn(world);
    let a0 = pair.agent(&t, 0, &format!("tcp/127.0.0.1:{}", relay.port));
    t.spawn(a0);
    let a1 = pair.agent(&t, 1, &e);
    t.spawn(a1);
    assert!(
        t.wait_for_tick(20, Duration::from_secs(60)),
        "the run starts"
    );
    slow.store(true, Ordering::Relaxed);
    let out = t.wait(w, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], steps, "the world finishes its ticks");
    let missed = s["commands_missed"].as_u64().unwrap();
    assert!(missed > 0, "commands behind the slow link are late: {s}");
    assert!(
        missed.is_multiple_of(10),
        "misses count whole blocks of 10 robots: {missed}"
    );
    assert!(
        stderr(&out).contains("agent 0 (robots 0-9) missed its deadline"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        s["faults"]["agents_lost"], 0,
        "a slow agent is not a dead one"
    );
    drop(relay);
}

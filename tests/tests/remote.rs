//! Remote agents over Zenoh on the loopback, peer to peer and through a Zenoh router (`swarm
//! zenoh-router` started as a process): the same digest as over shared memory, a mixed run,
//! a killed remote agent seen gone through its liveliness token and resumed, a killed router
//! ending its agents with a message that names it and a new router taking the run on, a
//! killed world ending remote agents with the local code, and the refusals (no or wrong credentials,
//! another run, a second agent for a driven block, the router's bad endpoints).

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr, Setup};

/// A loopback TCP port free now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

fn endpoint() -> String {
    format!("tcp/127.0.0.1:{}", free_port())
}

fn remote_agent(t: &Setup, k: u32, endpoint: &str) -> std::process::Command {
    let mut a = t.agent(k);
    a.args(["--zenoh-connect", endpoint, "--connect-timeout", "30"]);
    a
}

fn digest(v: &serde_json::Value) -> String {
    v["state_digest"].as_str().expect("a digest").to_string()
}

/// The state digest of `scenario` run by `swarm run` over shared memory (run prefix: the
/// test's with an `s`), the reference of a run over Zenoh.
fn shared_memory_digest(t: &mut Setup, scenario: &[&str]) -> String {
    let mut shm = t.swarm();
    shm.args(["run", "--run-prefix", &format!("{}s", t.prefix)])
        .args(scenario)
        .args(["--json", "--no-record"]);
    let shm = t.output(shm, Duration::from_secs(120));
    assert!(shm.status.success(), "{}", stderr(&shm));
    digest(&json(&shm))
}

#[test]
fn zenoh_agents_give_the_digest_of_shared_memory() {
    let mut t = setup("zdigest");
    let scenario = [
        "--agents", "4", "--robots", "20", "--steps", "300", "--seed", "7",
    ];
    let shm = shared_memory_digest(&mut t, &scenario);

    let mut z = t.swarm();
    z.args(["run", "--run-prefix", &format!("{}z", t.prefix)])
        .args(scenario)
        .args(["--json", "--no-record", "--transport", "zenoh"]);
    let z = t.output(z, Duration::from_secs(120));
    assert!(z.status.success(), "{}", stderr(&z));
    let b = json(&z);
    assert_eq!(b["commands_missed"], 0, "no deadline missed over Zenoh");
    assert_eq!(shm, digest(&b), "the same state over both transports");
}

#[test]
fn one_run_mixes_local_and_remote_agents_with_the_same_digest() {
    let mut t = setup("zmix");
    let scenario = [
        "--agents", "2", "--robots", "20", "--steps", "200", "--seed", "3",
    ];
    let shm = shared_memory_digest(&mut t, &scenario);

    // `swarm run` leaves block 1 to a remote agent and says how to start it.
    let e = endpoint();
    let mut mixed = t.swarm_run();
    mixed.args(scenario).args([
        "--json",
        "--no-record",
        "--remote-agents",
        "1",
        "--zenoh-listen",
        &e,
    ]);
    let m = t.spawn(mixed);
    let a = remote_agent(&t, 1, &e);
    let a = t.spawn(a);
    let out = t.wait(m, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("robot-agent --zenoh-connect"),
        "the launcher prints the command of the remote agent: {}",
        stderr(&out)
    );
    assert_eq!(shm, digest(&json(&out)));
    let out = t.wait(a, Duration::from_secs(30));
    assert!(out.status.success(), "{}", stderr(&out));
}

/// Kills block 0's remote agent of a world started with `world_flags` (listening, or
/// connected to a router) and restarts it: the world sees the token go, goes on, and the
/// new agent resumes every robot.
fn kill_and_resume(t: &mut Setup, world_flags: &[&str], agent_endpoint: &str) {
    // A deadline no test waits for: only the liveliness token tells the world the agent
    // is gone, so ticks going on prove it was seen.
    let flags = [&["--deadline-ms", "600000", "--json"], world_flags].concat();
    let (w, agents) = endless_remote_run(t, &flags, agent_endpoint);
    t.signal(agents[0], libc::SIGKILL);
    let before = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(before + 20, Duration::from_secs(60)),
        "the world goes on without block 0"
    );
    let again = remote_agent(t, 0, agent_endpoint);
    let again = t.spawn(again);
    let out = resumed_then_stopped(t, w, &[again]);
    for said in ["agent 0 (robots 0-9) is gone", "is back over the network"] {
        assert!(stderr(&out).contains(said), "{}", stderr(&out));
    }
}

/// Once `again` (agents started again, one per lost block) are all online and the world has
/// gone on, stops the world; checks that it counted each as lost and restarted, and that
/// each resumed every robot of its block. The world's output.
fn resumed_then_stopped(t: &mut Setup, w: usize, again: &[usize]) -> std::process::Output {
    assert!(
        swarmlab_tests::wait_for_agents_online(&t.prefix, 2, Duration::from_secs(60)),
        "every block is driven again"
    );
    let back = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(back + 50, Duration::from_secs(60)),
        "the world goes on"
    );
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["faults"]["agents_lost"], again.len(), "{}", stderr(&out));
    assert_eq!(s["faults"]["restarts"], again.len(), "{}", stderr(&out));
    for &a in again {
        let agent = t.wait(a, Duration::from_secs(10));
        assert!(agent.status.success(), "{}", stderr(&agent));
        assert!(
            stderr(&agent).contains("resumed 10 controllers"),
            "the new agent resumes every robot: {}",
            stderr(&agent)
        );
    }
    out
}

#[test]
fn a_killed_remote_agent_goes_offline_through_liveliness_and_a_restarted_one_resumes() {
    let mut t = setup("zrestart");
    let e = endpoint();
    kill_and_resume(&mut t, &["--zenoh-listen", &e], &e);
}

/// Remote agents for blocks 0 and 1, connecting to `endpoint`, started as the test's
/// processes.
fn remote_agents(t: &mut Setup, endpoint: &str) -> Vec<usize> {
    (0..2)
        .map(|k| {
            let a = remote_agent(t, k, endpoint);
            t.spawn(a)
        })
        .collect()
}

/// A world of two blocks that runs until stopped (`world_flags` say how it meets its remote
/// agents) and its two remote agents, once the run has started.
fn endless_remote_run(t: &mut Setup, world_flags: &[&str], endpoint: &str) -> (usize, Vec<usize>) {
    let mut world = t.world();
    world
        .args(["--agents", "2", "--steps", "100000000"])
        .args(world_flags);
    let w = t.spawn(world);
    let agents = remote_agents(t, endpoint);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(60)),
        "the run never started"
    );
    (w, agents)
}

/// `swarm zenoh-router --listen ENDPOINT [flags]`, started as one of the test's processes,
/// and its endpoint.
fn router(t: &mut Setup, flags: &[&str]) -> (usize, String) {
    let e = endpoint();
    (router_at(t, &e, flags), e)
}

/// [`router`] on a given endpoint.
fn router_at(t: &mut Setup, e: &str, flags: &[&str]) -> usize {
    let mut r = t.swarm();
    r.args(["zenoh-router", "--listen", e]).args(flags);
    t.spawn(r)
}

#[test]
fn through_a_router_the_digest_is_the_shared_memory_runs_and_the_router_stops_cleanly() {
    let mut t = setup("zrouter");
    let scenario = [
        "--agents", "4", "--robots", "20", "--steps", "300", "--seed", "7",
    ];
    let shm = shared_memory_digest(&mut t, &scenario);

    let (r, e) = router(&mut t, &[]);
    // The world connects to the router, and so does every agent `swarm run` starts.
    let mut z = t.swarm_run();
    z.args(scenario).args([
        "--json",
        "--no-record",
        "--transport",
        "zenoh",
        "--zenoh-router",
        &e,
    ]);
    let z = t.output(z, Duration::from_secs(120));
    assert!(z.status.success(), "{}", stderr(&z));
    let b = json(&z);
    assert_eq!(
        b["commands_missed"], 0,
        "no deadline missed through the router"
    );
    assert_eq!(
        shm,
        digest(&b),
        "the same state through a router as over shared memory"
    );
    t.signal(r, libc::SIGTERM);
    let out = t.wait(r, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("swarm zenoh-router: stopped"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn through_a_router_a_killed_remote_agent_goes_offline_and_a_restarted_one_resumes() {
    let mut t = setup("zrrestart");
    let (_, e) = router(&mut t, &[]);
    kill_and_resume(&mut t, &["--zenoh-connect", &e], &e);
}

#[test]
fn a_dead_router_ends_its_agents_saying_so_and_through_a_new_router_they_resume() {
    let mut t = setup("zrouterdies");
    let (r, e) = router(&mut t, &[]);
    let flags = ["--deadline-ms", "600000", "--json", "--zenoh-connect", &e];
    let (w, agents) = endless_remote_run(&mut t, &flags, &e);
    t.signal(r, libc::SIGKILL);
    for a in agents {
        let out = t.wait(a, Duration::from_secs(30));
        assert_eq!(
            out.status.code(),
            Some(3),
            "an agent that lost its world exits 3: {}",
            stderr(&out)
        );
        assert!(
            stderr(&out).contains(&format!("the Zenoh router at {e} is gone or unreachable")),
            "the agent names the router, not the world, as what went: {}",
            stderr(&out)
        );
    }
    let before = swarmlab_tests::world_tick(&t.prefix).expect("the world is up");
    assert!(
        t.wait_for_tick(before + 20, Duration::from_secs(60)),
        "the world goes on without its router"
    );
    // A new router on the same endpoint: the world's session connects to it again, and
    // agents started again resume their robots.
    router_at(&mut t, &e, &[]);
    let again = remote_agents(&mut t, &e);
    resumed_then_stopped(&mut t, w, &again);
}

#[test]
fn a_killed_world_ends_remote_agents_with_the_local_code() {
    let mut t = setup("zworldkill");
    let e = endpoint();
    let (w, agents) = endless_remote_run(&mut t, &["--zenoh-listen", &e], &e);
    t.signal(w, libc::SIGKILL);
    for a in agents {
        let out = t.wait(a, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
        assert!(
            stderr(&out).contains("world-server of run"),
            "{}",
            stderr(&out)
        );
    }
}

fn security_file(t: &Setup, name: &str, user: &str, password: &str) -> String {
    use std::os::unix::fs::PermissionsExt;
    let p = t.path(name);
    std::fs::write(
        &p,
        format!("[usrpwd]\nuser = \"{user}\"\npassword = \"{password}\"\n"),
    )
    .unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
    p.display().to_string()
}

#[test]
fn unauthenticated_wrong_run_and_second_agents_are_refused() {
    let mut t = setup("zrefuse");
    let e = endpoint();
    let good = security_file(&t, "good.toml", "swarm", "correct-horse-1");
    let bad = security_file(&t, "bad.toml", "swarm", "wrong-password");
    let mut world = t.world();
    world.args([
        "--agents",
        "2",
        "--steps",
        "100000000",
        "--zenoh-listen",
        &e,
        "--zenoh-security",
        &good,
    ]);
    let w = t.spawn(world);
    let mut first = remote_agent(&t, 0, &e);
    first.args(["--zenoh-security", &good]);
    let first = t.spawn(first);

    // No credentials, or wrong ones: Zenoh refuses the link, the agent never learns the run.
    for creds in [None, Some(&bad)] {
        let mut a = t.agent(1);
        a.args(["--zenoh-connect", &e, "--connect-timeout", "3"]);
        if let Some(c) = creds {
            a.args(["--zenoh-security", c]);
        }
        let out = t.output(a, Duration::from_secs(60));
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        assert!(
            stderr(&out).contains("no world-server is serving run"),
            "{}",
            stderr(&out)
        );
    }
    // Another run at this endpoint: refused by the world, which logs it.
    let mut other = std::process::Command::new(&swarmlab_tests::bins().agent);
    other.current_dir(&t.dir).args([
        "--agent",
        "1",
        "--run",
        "another-run",
        "--zenoh-connect",
        &e,
        "--zenoh-security",
        &good,
        "--connect-timeout",
        "20",
    ]);
    let out = t.output(other, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("refused run 'another-run'"),
        "{}",
        stderr(&out)
    );

    // A second agent for block 0, driven by `first`: refused as locally.
    let mut second = remote_agent(&t, 0, &e);
    second.args(["--zenoh-security", &good]);
    let out = t.output(second, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("robots 0-9 are already driven by another live agent"),
        "{}",
        stderr(&out)
    );
    // A local agent for the remotely driven block: the world refuses its hello.
    let out = t.output(t.agent(0), Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        swarmlab_tests::alive(t.pid(first)),
        "the owner keeps running"
    );

    // With the right credentials block 1 joins and the run starts.
    let mut ok = remote_agent(&t, 1, &e);
    ok.args(["--zenoh-security", &good]);
    t.spawn(ok);
    assert!(
        t.wait_for_tick(5, Duration::from_secs(60)),
        "the run starts"
    );
    t.signal(w, libc::SIGINT);
    let out = t.wait(w, Duration::from_secs(30));
    let log = stderr(&out);
    assert!(
        log.contains("refused a remote agent of run 'another-run'"),
        "{log}"
    );
    assert!(log.contains("refused a second agent for block 0"), "{log}");
}

#[test]
fn a_listen_address_off_the_loopback_needs_an_explicit_flag() {
    let mut t = setup("zlisten");
    let mut world = t.world();
    world.args(["--agents", "1", "--zenoh-listen", "tcp/0.0.0.0:7447"]);
    let out = t.output(world, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("--zenoh-allow-remote"),
        "{}",
        stderr(&out)
    );
    let mut run = t.swarm_run();
    run.args(["--remote-agents", "0", "--agents", "2", "--no-record"]);
    let out = t.output(run, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--zenoh-listen"), "{}", stderr(&out));
}

#[test]
fn a_remote_block_nobody_takes_is_named_with_the_network_command() {
    let mut t = setup("znone");
    let e = endpoint();
    let mut run = t.swarm_run();
    run.args(["--no-record", "--steps", "50", "--agents", "2"])
        .args(["--remote-agents", "1", "--zenoh-listen", &e])
        .args(["--connect-timeout", "8"]);
    let out = t.output(run, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    let how = format!(
        "robot-agent --zenoh-connect {e} --run {} --agent 1",
        t.prefix
    );
    assert!(err.contains("block 1 (robots 10-19)"), "{err}");
    assert!(
        err.contains(&how),
        "both the world and swarm run name it: {err}"
    );
    assert!(
        err.matches(&format!("--zenoh-connect {e}")).count() >= 2,
        "the world's own message names the network command too: {err}"
    );
}

#[test]
fn through_a_router_an_unauthenticated_agent_is_refused_by_the_router() {
    let mut t = setup("zrauth");
    let good = security_file(&t, "good.toml", "swarm", "correct-horse-2");
    let (r, e) = router(&mut t, &["--zenoh-security", &good]);
    // A world without the credentials is refused by the router too, and says where.
    let mut stranger = t.world();
    stranger.args([
        "--agents",
        "1",
        "--zenoh-connect",
        &e,
        "--connect-timeout",
        "2",
    ]);
    let out = t.output(stranger, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("no Zenoh router took the connection at {e}")),
        "{}",
        stderr(&out)
    );
    let mut world = t.world();
    world
        .args(["--agents", "1", "--steps", "50", "--json"])
        .args(["--zenoh-connect", &e, "--zenoh-security", &good]);
    let w = t.spawn(world);
    let mut a = t.agent(0);
    a.args(["--zenoh-connect", &e, "--connect-timeout", "3"]);
    let out = t.output(a, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no world-server is serving run"),
        "{}",
        stderr(&out)
    );
    let mut ok = remote_agent(&t, 0, &e);
    ok.args(["--zenoh-security", &good]);
    let ok = t.spawn(ok);
    let out = t.wait(w, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(t.wait(ok, Duration::from_secs(30)).status.success());
    t.signal(r, libc::SIGINT);
    let out = t.wait(r, Duration::from_secs(30));
    assert!(
        stderr(&out).contains("swarm zenoh-router: refused a network connection"),
        "the router logs the refusal: {}",
        stderr(&out)
    );
}

#[test]
fn the_router_refuses_bad_endpoints_and_a_port_in_use() {
    let mut t = setup("zrbad");
    for (listen, want) in [
        ("tcp/0.0.0.0:7447", "--zenoh-allow-remote"),
        ("udp/127.0.0.1:7447", "is not tcp/HOST:PORT"),
    ] {
        let mut r = t.swarm();
        r.args(["zenoh-router", "--listen", listen]);
        let out = t.output(r, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains(want), "{}", stderr(&out));
    }
    let held = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let e = format!("tcp/{}", held.local_addr().unwrap());
    let mut r = t.swarm();
    r.args(["zenoh-router", "--listen", &e]);
    let out = t.output(r, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("cannot listen on {e}: the port is in use")),
        "{}",
        stderr(&out)
    );
    // The world listens or connects, not both.
    let mut w = t.world();
    w.args(["--agents", "1", "--zenoh-listen", &endpoint()])
        .args(["--zenoh-connect", &endpoint()]);
    let out = t.output(w, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

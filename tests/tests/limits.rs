//! Many agents and the machine's limits (issue 14): the launcher raises its soft limit of
//! open file descriptors to the hard one for a run that needs more, and refuses, with exit
//! code 2 and a message naming the limit, a run that cannot fit even then.

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr};

#[test]
fn sixty_agents_run_with_a_soft_descriptor_limit_of_256() {
    // 60 agent processes need far more than 256 descriptors in the world-server: the run
    // works only if the soft limit is raised to the hard one.
    let mut t = setup("many-agents");
    let hard = swarmlab_ipc::fd_limits().1.max(4096);
    let mut cmd = t.swarm_with_fd_limit(256, hard);
    cmd.args([
        "run",
        "--robots",
        "60",
        "--agents",
        "60",
        "--steps",
        "30",
        "--no-record",
        "--json",
        "--run-prefix",
    ])
    .arg(&t.prefix);
    let out = t.output(cmd, Duration::from_secs(300));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"].as_u64(), Some(30), "{s}");
    assert_eq!(s["agents"]["processes"].as_u64(), Some(60), "{s}");
    assert_eq!(s["commands_missed"].as_u64(), Some(0), "{s}");
}

#[test]
fn a_hard_descriptor_limit_too_low_is_refused_with_exit_2_naming_it() {
    let mut t = setup("fd-refused");
    let mut cmd = t.swarm_with_fd_limit(128, 128);
    cmd.args([
        "run",
        "--robots",
        "60",
        "--agents",
        "60",
        "--steps",
        "30",
        "--no-record",
        "--run-prefix",
    ])
    .arg(&t.prefix);
    let out = t.output(cmd, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("RLIMIT_NOFILE"), "{err}");
    assert!(err.contains("hard limit"), "{err}");
    assert!(err.contains("is 128"), "{err}");
    assert!(err.contains("--agents"), "{err}");
    // Refused before anything started: no world of the prefix ever came up.
    assert!(swarmlab_tests::world_tick(&t.prefix).is_none());
}

//! Agents the launcher does not pick itself: `--agent-cmd` (a program started for every block,
//! told its run and block by arguments and by environment) and `--external-agent` (a block
//! left to a process the user starts, and the message when nobody does).

use std::time::Duration;
use swarmlab_tests::{bins, json, setup, stderr};

const RUN: [&str; 8] = [
    "--json",
    "--no-record",
    "--steps",
    "300",
    "--agents",
    "3",
    "--connect-timeout",
    "60",
];

fn digest(v: &serde_json::Value) -> String {
    v["state_digest"].as_str().expect("a digest").to_string()
}

fn quote(p: &std::path::Path) -> String {
    format!("'{}'", p.display())
}

#[test]
fn agent_cmd_gets_its_block_by_arguments_and_by_environment() {
    let mut t = setup("agentcmd");
    let out = t.output(
        {
            let mut c = t.swarm_run();
            c.args(RUN);
            c
        },
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let reference = digest(&json(&out));

    // robot-agent as the command: it reads the appended --run/--agent/--connect-timeout.
    let by_args = {
        let mut t = setup("agentcmd-args");
        let mut c = t.swarm_run();
        c.args(RUN).args(["--agent-cmd", &quote(&bins().agent)]);
        let out = t.output(c, Duration::from_secs(120));
        assert!(out.status.success(), "{}", stderr(&out));
        json(&out)
    };
    assert_eq!(
        digest(&by_args),
        reference,
        "the same run through --agent-cmd"
    );
    assert_eq!(by_args["commands_rejected"], serde_json::json!({}));

    // A shell that ignores its arguments and starts robot-agent from the environment alone;
    // it also checks SWARMLAB_ROBOTS against the block's robots.
    let script =
        "case \"$SWARMLAB_AGENT:$SWARMLAB_ROBOTS\" in 0:0-5|1:6-12|2:13-19) ;; *) exit 9;; esac; \
                  exec \"$0\" --run \"$SWARMLAB_RUN\" --agent \"$SWARMLAB_AGENT\" \
                  --connect-timeout \"$SWARMLAB_CONNECT_TIMEOUT\"";
    let by_env = {
        let mut t = setup("agentcmd-env");
        let mut c = t.swarm_run();
        let cmd = format!(
            "sh -c '{}' {}",
            script.replace('\'', "'\\''"),
            quote(&bins().agent)
        );
        c.args(RUN).args(["--agent-cmd", &cmd]);
        let out = t.output(c, Duration::from_secs(120));
        assert!(out.status.success(), "{}", stderr(&out));
        json(&out)
    };
    assert_eq!(
        digest(&by_env),
        reference,
        "the same run from the environment"
    );
}

#[test]
fn a_bad_agent_cmd_or_external_block_is_refused_before_anything_starts() {
    let mut t = setup("agentcmd-bad");
    for (flags, says) in [
        (
            vec!["--agent-cmd", "python3 'unbalanced"],
            "unbalanced quotes",
        ),
        (vec!["--agent-cmd", "  "], "--agent-cmd is empty"),
        (vec!["--external-agent", "3"], "--external-agent 3"),
        (
            vec!["--external-agent", "1", "--external-agent", "1"],
            "given twice",
        ),
        (
            vec!["--external-agent", "0", "--in-process"],
            "--in-process",
        ),
    ] {
        let mut c = t.swarm_run();
        c.args(RUN).args(&flags);
        let out = t.output(c, Duration::from_secs(60));
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{flags:?}: {}", stderr(&out));
    }
}

#[test]
fn an_external_block_nobody_takes_is_named_with_how_to_start_it() {
    let mut t = setup("external-none");
    let mut c = t.swarm_run();
    c.args(["--no-record", "--steps", "50", "--agents", "2"])
        .args(["--external-agent", "1", "--connect-timeout", "8"]);
    let out = t.output(c, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    let how = format!("robot-agent --run {} --agent 1", t.prefix);
    assert!(err.contains("block 1 (robots 10-19)"), "{err}");
    assert!(err.contains(&how), "{err}");
}

#[test]
fn an_external_block_taken_by_hand_runs_with_the_others() {
    let mut t = setup("external-hand");
    let mut c = t.swarm_run();
    c.args(RUN).args(["--external-agent", "2"]);
    let run = t.spawn(c);
    assert!(
        t.wait_for_agent(0, Duration::from_secs(60)),
        "the launcher's agents start"
    );
    let mut agent = t.agent(2);
    agent.args(["--connect-timeout", "60"]);
    let hand = t.spawn(agent);
    let out = t.wait(run, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["commands_missed"], 0, "{s}");
    let a = t.wait(hand, Duration::from_secs(30));
    assert!(
        a.status.success(),
        "the hand-started agent ends with the run: {}",
        stderr(&a)
    );
}

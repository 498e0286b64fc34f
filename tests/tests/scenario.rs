//! Every scenario key survives the trip: the table's example (every key off its default,
//! `Scenario::example`, so a new key is covered by its table line) goes through `swarm run`
//! to a real world-server (as one document), its robot-agent processes and its recorder, and
//! comes back whole in the `--json` summary's `config` and the trace's `scenario_toml`; the
//! agents ran it as the in-process engine does.

use std::time::Duration;
use swarmlab_protocol::{Config, Scenario};
use swarmlab_tests::{json, setup, stderr};

/// Longest a run of these tests may take before it is killed (a hang, not a speed limit).
const LIMIT: Duration = Duration::from_secs(300);

#[test]
fn every_key_survives_the_trip_to_the_world_the_agents_and_the_trace() {
    let mut t = setup("scenario-keys");
    let config = Scenario::example()
        .validate()
        .expect("the example validates");
    let file = t.path("example.toml");
    std::fs::write(&file, config.to_toml()).unwrap();
    let trace = t.path("example.mcap");
    let mut cmd = t.swarm_run();
    cmd.arg("--json")
        .arg("--config")
        .arg(&file)
        .arg("--record")
        .arg(&trace);
    let out = t.output(cmd, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    let run = json(&out);
    assert_eq!(run["agents"]["processes"], config.agents, "{run}");

    // The summary's config is the world's: every key as sent, and none at its default.
    assert_eq!(run["config"], serde_json::to_value(&config).unwrap());
    let back: Config = serde_json::from_value(run["config"].clone()).unwrap();
    assert_eq!(back, config);
    let default = serde_json::to_value(Config::default()).unwrap();
    for key in Scenario::KEYS {
        let got = &run["config"][*key];
        assert!(!got.is_null(), "the summary's config lacks `{key}`: {run}");
        assert_ne!(got, &default[*key], "`{key}` came back at its default");
    }

    // The trace's scenario record: the same document, byte for byte, and the same config.
    let tr = swarmlab_trace::read::read_trace(&trace).expect("the trace reads");
    assert_eq!(
        tr.scenario.get("scenario_toml").map(String::as_str),
        Some(config.to_toml().as_str())
    );
    assert_eq!(tr.config().unwrap(), config);

    // The agents ran the scenario they were given: the same trajectory and controllers
    // (learned thresholds included) as the in-process engine on the same file.
    let mut cmd = t.swarm();
    cmd.args(["run", "--in-process", "--json", "--no-record", "--config"])
        .arg(&file);
    let out = t.output(cmd, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    let reference = json(&out);
    assert_eq!(reference["config"], run["config"]);
    assert_eq!(run["commands_missed"], 0);
    assert_eq!(run["state_digest"], reference["state_digest"]);
    assert_eq!(run["robots"], reference["robots"]);
}

#[test]
fn the_world_server_by_hand_takes_its_flags_and_its_file_as_before() {
    let mut t = setup("scenario-by-hand");
    // A field-named message and exit 2, from the flags and from the file.
    let mut cmd = t.world();
    cmd.args(["--robots", "0"]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out).trim(),
        "world-server: scenario field `robots`: 0 is out of range 1..=65535"
    );
    let file = t.path("bad.toml");
    std::fs::write(&file, "queue_len = 0\n").unwrap();
    let mut cmd = t.world();
    cmd.arg("--config").arg(&file);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out).trim(),
        "world-server: scenario field `queue_len`: 0 is out of range 1..=4096"
    );
    // The document the launcher hands over is refused beside a flag, and checked as a file.
    let mut cmd = t.world();
    cmd.args(["--scenario-toml", "robots = 4\n", "--robots", "4"]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("cannot be used with"),
        "{}",
        stderr(&out)
    );
    let mut cmd = t.world();
    cmd.args(["--scenario-toml", "seed = -1\n"]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).starts_with("world-server: scenario field `seed`: "),
        "{}",
        stderr(&out)
    );
}

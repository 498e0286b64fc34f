//! Reliability at the edges (issue 14): seeds over the whole u64 range, exit codes that
//! tell, damaged inputs to `swarm analyze`, start-up under load, private scratch space and
//! one run per prefix.

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr};

const MAX_SEED: &str = "18446744073709551615";

#[test]
fn the_largest_seed_runs_in_process_and_across_processes() {
    let mut t = setup("maxseed");
    let mut engine = t.swarm();
    engine.args([
        "run",
        "--in-process",
        "--seed",
        MAX_SEED,
        "--steps",
        "20",
        "--no-record",
        "--json",
    ]);
    let out = t.output(engine, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let reference = json(&out);
    assert_eq!(reference["config"]["seed"].as_u64(), Some(u64::MAX));

    // Through processes and a recorder the scenario travels as TOML (a string seed there).
    let mut procs = t.swarm();
    procs
        .args([
            "run",
            "--seed",
            MAX_SEED,
            "--steps",
            "20",
            "--robots",
            "4",
            "--agents",
            "2",
            "--json",
            "--run-prefix",
        ])
        .arg(&t.prefix)
        .arg("--record")
        .arg(t.dir.join("max.mcap"));
    let out = t.output(procs, Duration::from_secs(60));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["config"]["seed"].as_u64(), Some(u64::MAX));

    let mut small = t.swarm();
    small.args([
        "run",
        "--in-process",
        "--seed",
        MAX_SEED,
        "--steps",
        "20",
        "--robots",
        "4",
        "--no-record",
        "--json",
    ]);
    let out = t.output(small, Duration::from_secs(60));
    assert_eq!(json(&out)["state_digest"], s["state_digest"]);
}

#[test]
fn bad_seeds_exit_2_naming_the_seed() {
    let mut t = setup("badseed");
    let file = t.dir.join("neg.toml");
    std::fs::write(&file, "seed = -1\n").unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec!["--seed".into(), "18446744073709551616".into()],
        vec!["--seed".into(), "-1".into()],
        vec!["--config".into(), file.display().to_string()],
    ];
    for args in cases {
        let mut cmd = t.swarm();
        cmd.args(["run", "--in-process", "--no-record"]).args(&args);
        let out = t.output(cmd, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("seed"), "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn analyze_refuses_devices_and_fifos_with_exit_1() {
    let mut t = setup("analyzedev");
    let fifo = t.dir.join("trace.mcap");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo(3) with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    for (path, kind) in [
        (std::path::PathBuf::from("/dev/zero"), "character device"),
        (fifo, "FIFO"),
    ] {
        let mut cmd = t.swarm();
        cmd.args(["analyze", "--no-plots", "--out"])
            .arg(t.dir.join("analysis"))
            .arg(&path);
        let out = t.output(cmd, Duration::from_secs(30));
        assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
        let err = stderr(&out);
        assert!(
            err.contains(&*path.to_string_lossy()) && err.contains(kind),
            "{err}"
        );
    }
}

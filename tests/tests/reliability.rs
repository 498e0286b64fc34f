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
    let mut procs = t.swarm_run();
    procs
        .args([
            "--seed", MAX_SEED, "--steps", "20", "--robots", "4", "--agents", "2", "--json",
        ])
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

/// The pid of the launcher's robot-agent for block `k` (a child of `launcher` whose command
/// line ends in `--agent k`), if one runs.
fn agent_pid(launcher: u32, k: u32) -> Option<u32> {
    swarmlab_proc::procfs::children_of(launcher)
        .into_iter()
        .find(|&pid| {
            let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let args: Vec<&[u8]> = cmdline.split(|&b| b == 0).collect();
            args.iter().any(|a| a.ends_with(b"robot-agent"))
                && args
                    .windows(2)
                    .any(|w| w[0] == b"--agent" && w[1] == k.to_string().as_bytes())
        })
}

#[test]
fn an_agent_lost_and_not_restarted_exits_3_after_the_whole_run() {
    let mut t = setup("lostagent");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json",
        "--robots",
        "2",
        "--agents",
        "2",
        "--steps",
        "50000",
        "--no-record",
    ]);
    let i = t.spawn(cmd);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    let mut kill = t.swarm();
    kill.args(["kill", "--run", &t.prefix, "--agent", "1"]);
    let killed = t.output(kill, Duration::from_secs(30));
    assert!(killed.status.success(), "{}", stderr(&killed));
    let out = t.procs.wait(i, Duration::from_secs(300));
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 50000, "the run went on to its end");
    assert_eq!(s["faults"]["agents_lost"], 1);
    let err = stderr(&out);
    assert!(
        err.contains("completed with faults")
            && err.contains("1 agent block lost and not restored"),
        "{err}"
    );
}

#[test]
fn an_agent_out_of_restarts_is_named_with_its_tick() {
    let mut t = setup("norestart");
    let log = t.dir.join("stderr.txt");
    let mut cmd = swarm_run_logged(&t, &log);
    cmd.args([
        "--json",
        "--robots",
        "2",
        "--agents",
        "2",
        "--steps",
        "100000000",
        "--no-record",
        "--restart",
        "on-failure",
    ]);
    let i = t.spawn(cmd);
    let launcher = t.procs.pids()[i];
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );
    // The first agent 1 and its five restarts, each killed as soon as it runs.
    let mut last = None;
    for round in 0..6 {
        let until = std::time::Instant::now() + Duration::from_secs(60);
        let pid = loop {
            match agent_pid(launcher, 1) {
                Some(p) if Some(p) != last => break p,
                _ if std::time::Instant::now() > until => panic!("no agent 1 for round {round}"),
                _ => std::thread::sleep(Duration::from_millis(10)),
            }
        };
        // SAFETY: kill(2) of a child of the launcher this test started.
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        last = Some(pid);
    }
    let said = wait_for_log(&log, "no restart left");
    assert!(said.contains("robot-agent 1 crashed at tick"), "{said}");
    t.procs.signal(i, libc::SIGINT);
    let out = t.procs.wait(i, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130));
    let s = json(&out);
    let log = s["faults"]["log"].as_array().unwrap();
    let restarts = log.iter().filter(|r| r["action"] == "restart").count();
    let exhausted: Vec<_> = log
        .iter()
        .filter(|r| r["action"] == "restarts-exhausted")
        .collect();
    assert_eq!(restarts, 5, "{log:?}");
    assert_eq!(exhausted.len(), 1, "{log:?}");
    assert_eq!(exhausted[0]["agent"], 1);
    let tick = exhausted[0]["tick"].as_u64().unwrap();
    assert!(said.contains(&format!("crashed at tick {tick} ")), "{said}");
}

/// `swarm run` for the test's prefix, its standard error going to `log` (to be read while it
/// runs).
fn swarm_run_logged(t: &swarmlab_tests::Setup, log: &std::path::Path) -> std::process::Command {
    let mut cmd = std::process::Command::new("sh");
    cmd.current_dir(&t.dir)
        .arg("-c")
        .arg(r#"exec "$0" "$@" 2>"$LOG""#)
        .arg(&swarmlab_tests::bins().swarm)
        .args(["run", "--run-prefix", &t.prefix])
        .env("LOG", log);
    cmd
}

/// Waits until `log` holds `line`, up to a minute; the log then (it must hold the line).
fn wait_for_log(log: &std::path::Path, line: &str) -> String {
    let until = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.contains(line) {
            return text;
        }
        assert!(
            std::time::Instant::now() < until,
            "no {line:?} in the log: {text}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Kills the recorder of run `prefix` with `swarm kill`, trying again while none runs (a
/// restarted one is on its way), up to a bound; the pid killed.
fn kill_recorder(t: &mut swarmlab_tests::Setup, not: Option<String>) -> String {
    let until = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        let mut kill = t.swarm();
        kill.args(["kill", "--run", &t.prefix, "--recorder"]);
        let out = t.output(kill, Duration::from_secs(30));
        let said = String::from_utf8_lossy(&out.stdout).into_owned();
        if out.status.success() && not.as_deref() != Some(said.as_str()) {
            return said;
        }
        assert!(
            std::time::Instant::now() < until,
            "no recorder to kill: {}",
            stderr(&out)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The analysis of one trace, as `swarm analyze` writes it to summary.json.
fn analysed(t: &mut swarmlab_tests::Setup, trace: &std::path::Path) -> serde_json::Value {
    let dir = t.dir.join(format!(
        "analysis-{}",
        trace.file_stem().unwrap().to_string_lossy()
    ));
    let mut analyze = t.swarm();
    analyze
        .args(["analyze", "--no-plots", "--out"])
        .arg(&dir)
        .arg(trace);
    let an = t.output(analyze, Duration::from_secs(60));
    assert!(an.status.success(), "{}", stderr(&an));
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_recorder_killed_mid_run_is_restarted_with_a_continuation_and_the_run_exits_3() {
    let mut t = setup("recorderdies");
    let trace = t.dir.join("cut.mcap");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json", "--robots", "2", "--agents", "1", "--steps", "50000",
    ])
    .arg("--record")
    .arg(&trace);
    let i = t.spawn(cmd);
    // The cut file must hold ticks: a tick is on disk once its chunk closes (every 300
    // ticks), and the world runs at most a trace window ahead of what the recorder wrote.
    let on_disk = 2 * 300 + swarmlab_protocol::trace::trace_window(2);
    assert!(
        t.wait_for_tick(on_disk, Duration::from_secs(60)),
        "the run never got to tick {on_disk}"
    );
    kill_recorder(&mut t, None);
    let out = t.procs.wait(i, Duration::from_secs(300));
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 50000, "the run went on to its end");
    let err = stderr(&out);
    assert!(
        err.contains("the recording is incomplete") && err.contains("continued in"),
        "{err}"
    );
    let more = s["trace_continuations"].as_array().expect("a continuation");
    assert_eq!(more.len(), 1, "{s}");
    let cut = analysed(&mut t, &trace);
    assert_eq!(cut["recording"]["truncated"], true);
    let rest = analysed(&mut t, std::path::Path::new(more[0].as_str().unwrap()));
    assert_eq!(rest["recording"]["truncated"], false);
    assert_eq!(rest["recording"]["last_tick"], 50000);
    assert!(rest["recording"]["first_tick"].as_u64().unwrap() > 0);
    assert_eq!(rest["state_digest"], s["state_digest"]);
}

#[test]
fn recorders_that_keep_dying_are_restarted_three_times_then_the_run_goes_on_unrecorded() {
    let mut t = setup("recorderbudget");
    let trace = t.dir.join("t.mcap");
    let log = t.dir.join("stderr.txt");
    let mut cmd = swarm_run_logged(&t, &log);
    cmd.args([
        "--json",
        "--robots",
        "2",
        "--agents",
        "1",
        "--steps",
        "100000000",
    ])
    .arg("--record")
    .arg(&trace);
    let i = t.spawn(cmd);
    assert!(
        t.wait_for_tick(32, Duration::from_secs(30)),
        "the run never started"
    );
    let mut last = None;
    for _ in 0..4 {
        last = Some(kill_recorder(&mut t, last));
    }
    // The fourth death is the last: the run goes on; stop it.
    let tick = swarmlab_tests::world_tick(&t.prefix).unwrap_or(0);
    assert!(
        t.wait_for_tick(tick + 64, Duration::from_secs(30)),
        "the world goes on"
    );
    // The world sees its recorder go at once; `swarm run` notices the death when it next
    // looks at its children. A stop before that is a stop with a recorder that died, not a
    // recorder out of restarts: wait until it says so.
    wait_for_log(&log, "no recorder restart left");
    t.procs.signal(i, libc::SIGINT);
    let out = t.procs.wait(i, Duration::from_secs(60));
    let err = std::fs::read_to_string(&log).unwrap_or_default();
    assert_eq!(out.status.code(), Some(130), "{err}");
    let s = json(&out);
    assert_eq!(s["trace_continuations"].as_array().unwrap().len(), 3, "{s}");
}

#[test]
fn recorded_runs_started_together_all_succeed() {
    let mut t = setup("stress");
    for round in 0..3 {
        let runs: Vec<(usize, std::path::PathBuf)> = (0..4)
            .map(|j| {
                let trace = t.dir.join(format!("r{round}-{j}.mcap"));
                let mut cmd = t.swarm();
                cmd.args([
                    "run",
                    "--json",
                    "--robots",
                    "4",
                    "--agents",
                    "2",
                    "--steps",
                    "200",
                    "--run-prefix",
                ])
                .arg(format!("{}-{round}-{j}", t.prefix))
                .arg("--record")
                .arg(&trace);
                (t.spawn(cmd), trace)
            })
            .collect();
        for (i, trace) in runs {
            let out = t.procs.wait(i, Duration::from_secs(120));
            assert!(
                out.status.success(),
                "round {round}, {}: {}",
                trace.display(),
                stderr(&out)
            );
            assert_eq!(json(&out)["ticks"], 200);
            assert!(trace.metadata().is_ok_and(|m| m.len() > 0));
        }
    }
}

/// Removes a folder on drop, so a failed assert leaves it behind no more than a process.
struct RemoveOnDrop(std::path::PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn a_premade_scratch_folder_with_symlinks_is_neither_written_nor_read() {
    let mut t = setup("scratch");
    // What another local user could have made first, under the name earlier versions used.
    let premade = RemoveOnDrop(std::env::temp_dir().join(format!("swarmlab-{}", t.prefix)));
    std::fs::create_dir_all(&premade.0).unwrap();
    let outside = t.dir.join("precious.txt");
    std::fs::write(&outside, "not to be overwritten\n").unwrap();
    std::os::unix::fs::symlink(&outside, premade.0.join("scenario.toml")).unwrap();
    std::os::unix::fs::symlink(&outside, premade.0.join("summary.json")).unwrap();
    let trace = t.dir.join("own.mcap");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json", "--robots", "4", "--agents", "2", "--steps", "50", "--seed", "5", "--model",
        "ratio",
    ])
    .arg("--record")
    .arg(&trace);
    let out = t.output(cmd, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 50);
    assert_eq!(s["config"]["robots"], 4);
    assert_eq!(s["config"]["seed"], 5);
    assert_eq!(s["config"]["model"], "ratio");
    assert_eq!(
        std::fs::read_to_string(&outside).unwrap(),
        "not to be overwritten\n"
    );
    let mut names: Vec<String> = std::fs::read_dir(&premade.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["scenario.toml", "summary.json"], "nothing added");
    for n in &names {
        assert!(premade.0.join(n).is_symlink(), "{n} untouched");
    }
    // The trace claims the run's own scenario.
    let mut analyze = t.swarm();
    analyze
        .args(["analyze", "--no-plots", "--out"])
        .arg(t.dir.join("analysis"))
        .arg(&trace);
    let an = t.output(analyze, Duration::from_secs(60));
    assert!(an.status.success(), "{}", stderr(&an));
    let text = std::fs::read_to_string(t.dir.join("analysis/summary.json")).unwrap();
    let a: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(a["config"], s["config"]);
    assert_eq!(a["state_digest"], s["state_digest"]);
}

#[test]
fn a_second_run_for_a_live_prefix_is_refused_and_the_first_finishes_unharmed() {
    let mut t = setup("sameprefix");
    let first_trace = t.dir.join("a.mcap");
    let mut first = t.swarm_run();
    first
        .args([
            "--json", "--robots", "4", "--agents", "2", "--steps", "20000",
        ])
        .arg("--record")
        .arg(&first_trace);
    let first = t.spawn(first);
    assert!(
        t.wait_for_tick(1, Duration::from_secs(30)),
        "the run never started"
    );

    let second_trace = t.dir.join("b.mcap");
    let mut second = t.swarm_run();
    second
        .args([
            "--steps", "500", "--robots", "2", "--agents", "1", "--seed", "9", "--model", "ratio",
        ])
        .arg("--record")
        .arg(&second_trace);
    let out = t.output(second, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains(&format!("run prefix '{}' is in use", t.prefix)),
        "{err}"
    );
    assert!(!second_trace.exists(), "the refused run wrote no trace");

    let mut world = t.world();
    world.args(["--robots", "2", "--agents", "1", "--steps", "500"]);
    let out = t.output(world, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("run prefix '{}' is in use", t.prefix)),
        "{}",
        stderr(&out)
    );

    let out = t.procs.wait(first, Duration::from_secs(300));
    assert!(out.status.success(), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 20000);
    let mut analyze = t.swarm();
    analyze
        .args(["analyze", "--no-plots", "--out"])
        .arg(t.dir.join("analysis"))
        .arg(&first_trace);
    let an = t.output(analyze, Duration::from_secs(120));
    assert!(an.status.success(), "{}", stderr(&an));
    let text = std::fs::read_to_string(t.dir.join("analysis/summary.json")).unwrap();
    let a: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        a["config"], s["config"],
        "the trace holds the first run alone"
    );
    assert_eq!(a["state_digest"], s["state_digest"]);
    assert_eq!(a["recording"]["truncated"], false);
}

#[test]
fn a_recorder_for_another_run_or_scenario_is_refused_before_it_writes() {
    // A world that waits for its agents (none is started) holds the prefix for as long as
    // the test needs: it has published its run information and created its services.
    let mut t = setup("othernonce");
    let mut world = t.world();
    world.args(["--robots", "4", "--agents", "2", "--steps", "100"]);
    world.args(["--connect-timeout", "120"]);
    let w = t.spawn(world);
    let other_nonce = t.dir.join("c.mcap");
    let mut rec = t.swarm();
    rec.args(["record", "--connect-timeout", "20", "--run", &t.prefix])
        .args(["--run-nonce", "0", "--out"])
        .arg(&other_nonce);
    let out = t.output(rec, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("is not the run to record: its nonce is"),
        "{}",
        stderr(&out)
    );
    assert!(!other_nonce.exists(), "the refused recorder wrote no trace");
    let scenario = t.dir.join("seed9.toml");
    std::fs::write(&scenario, "robots = 4\nagents = 2\nsteps = 100\nseed = 9\n").unwrap();
    let other_seed = t.dir.join("d.mcap");
    let mut rec = t.swarm();
    rec.args(["record", "--connect-timeout", "20", "--run", &t.prefix])
        .arg("--scenario")
        .arg(&scenario)
        .arg("--out")
        .arg(&other_seed);
    let out = t.output(rec, Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the scenario given has seed 9, the world 1"),
        "{}",
        stderr(&out)
    );
    assert!(!other_seed.exists(), "the refused recorder wrote no trace");

    t.signal(w, libc::SIGTERM);
    let out = t.wait(w, Duration::from_secs(30));
    assert!(
        !out.status.success(),
        "the world never ran: it was stopped while it waited"
    );
}

/// A tmpfs of `kib` KiB mounted on `dir` for the test's life (root only), unmounted on drop.
struct TinyDisk(std::path::PathBuf);

impl TinyDisk {
    fn mount(dir: std::path::PathBuf, kib: u32) -> Option<TinyDisk> {
        std::fs::create_dir_all(&dir).ok()?;
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(&dir)
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(TinyDisk(dir))
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_stops_the_recording_with_a_message_and_the_run_goes_on() {
    let mut t = setup("diskfull");
    let Some(disk) = TinyDisk::mount(t.dir.join("tiny"), 200) else {
        eprintln!("skipped: mounting a 200 KiB tmpfs needs root (CI runs as root)");
        return;
    };
    let trace = disk.0.join("t.mcap");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--json", "--robots", "20", "--agents", "2", "--steps", "3000",
    ])
    .arg("--record")
    .arg(&trace);
    let out = t.output(cmd, Duration::from_secs(300));
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let s = json(&out);
    assert_eq!(s["ticks"], 3000, "the simulation went on to its end");
    let err = stderr(&out);
    assert!(
        err.contains("t.mcap is full (No space left on device")
            && err.contains("the recording stopped, the run goes on unrecorded"),
        "{err}"
    );
    assert!(
        s["trace_continuations"].is_null(),
        "no restart on a full disk: {s}"
    );
    let rec = &s["recording"];
    assert_eq!(rec["complete"], false, "{s}");
    let files = rec["files"].as_array().unwrap();
    assert_eq!(files.len(), 1, "{s}");
    assert_eq!(files[0]["truncated"], true, "{s}");
    assert_eq!(files[0]["first_tick"], 0, "{s}");
    assert!(files[0]["last_tick"].as_u64().unwrap() < 3000, "{s}");
    // What was written before the disk filled still analyses.
    let a = analysed(&mut t, &trace);
    assert_eq!(a["recording"]["truncated"], true);
    assert_eq!(a["recording"]["last_tick"], files[0]["last_tick"]);
}

#[test]
fn sigterm_during_set_up_exits_130_and_leaves_no_process() {
    // Block 1 is left to an external agent nobody starts: the run stays in its set-up (the
    // world waits for that block's hello) for as long as the test needs.
    let mut t = setup("termsetup");
    let mut cmd = t.swarm_run();
    cmd.args(["--json", "--no-record", "--robots", "4", "--agents", "2"])
        .args(["--external-agent", "1", "--connect-timeout", "120"]);
    let i = t.spawn(cmd);
    assert!(
        t.wait_for_tick(0, Duration::from_secs(60)),
        "the world never came up"
    );
    let launcher = t.pid(i);
    let kids = swarmlab_proc::procfs::children_of(launcher);
    assert!(
        !kids.is_empty(),
        "the launcher has started its world and agent"
    );
    t.signal(i, libc::SIGTERM);
    let out = t.wait(i, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("stopped before the run started"),
        "{}",
        stderr(&out)
    );
    for k in kids {
        assert!(
            !swarmlab_proc::procfs::alive(k),
            "process {k} outlived the stopped set-up"
        );
    }
}

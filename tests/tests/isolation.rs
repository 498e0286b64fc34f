//! iceoryx2's configuration is swarmlab's (issue 14): a `config/iceoryx2.toml` in the
//! current folder, which iceoryx2 would load by itself, changes nothing of where a run puts
//! its files and segments.

use std::time::Duration;
use swarmlab_tests::{json, setup, stderr};

#[test]
fn a_local_iceoryx2_config_does_not_move_the_runs_files() {
    let mut t = setup("local-iox-config");
    let elsewhere = t.path("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::create_dir_all(t.path("config")).unwrap();
    let evil_prefix = format!("evil{}_", std::process::id());
    std::fs::write(
        t.path("config/iceoryx2.toml"),
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"{evil_prefix}\"\n",
            elsewhere.display()
        ),
    )
    .unwrap();
    let mut cmd = t.swarm_run();
    cmd.args(["--steps", "20", "--agents", "2", "--no-record", "--json"]);
    let out = t.output(cmd, Duration::from_secs(120));
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(json(&out)["ticks"].as_u64(), Some(20));
    // The config's root path stayed empty, and no segment carries its prefix.
    let left: Vec<_> = std::fs::read_dir(&elsewhere).unwrap().flatten().collect();
    assert!(
        left.is_empty(),
        "files under the local config's root: {left:?}"
    );
    let shm: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&evil_prefix))
        .collect();
    assert!(
        shm.is_empty(),
        "segments with the local config's prefix: {shm:?}"
    );
}

#[test]
fn the_run_uses_the_users_private_folder_and_prefix() {
    use std::os::unix::fs::MetadataExt;
    let cfg = swarmlab_ipc::config().unwrap();
    let uid = swarmlab_ipc::uid();
    assert_eq!(
        cfg.global.prefix.to_string(),
        format!("swarmlab_{uid}_"),
        "the file prefix carries the uid"
    );
    let root = swarmlab_ipc::private_root();
    assert!(cfg
        .global
        .root_path()
        .to_string()
        .starts_with(&root.display().to_string()));
    let meta = std::fs::symlink_metadata(&root).unwrap();
    assert!(meta.is_dir());
    assert_eq!(meta.uid(), uid);
    assert_eq!(meta.mode() & 0o777, 0o700);
    // iceoryx2's global configuration is ours too.
    assert_eq!(iceoryx2::prelude::Config::global_config(), cfg);
}

/// This user's shared-memory segments of iceoryx2 domain `domain`.
fn segments_of(domain: &str) -> Vec<std::path::PathBuf> {
    let prefix = format!("swarmlab_{}_{domain}_", swarmlab_ipc::uid());
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect()
}

#[test]
fn a_truncated_management_segment_is_refused_with_its_name_not_spun_on() {
    use std::os::unix::fs::PermissionsExt;
    // A domain of its own, so no other run of this user meets the damaged segment.
    let domain = format!("t{}", std::process::id());
    let mut t = setup("damaged-mgmt");
    let run = |t: &mut swarmlab_tests::Setup| {
        let mut cmd = t.swarm();
        cmd.env(swarmlab_ipc::DOMAIN_ENV, &domain)
            .args([
                "run",
                "--steps",
                "5",
                "--robots",
                "2",
                "--agents",
                "1",
                "--no-record",
                "--run-prefix",
            ])
            .arg(&t.prefix);
        t.output(cmd, Duration::from_secs(120))
    };
    let out = run(&mut t);
    assert!(out.status.success(), "{}", stderr(&out));
    let mgmt: Vec<_> = segments_of(&domain)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".global_mgmt"))
        .collect();
    assert_eq!(mgmt.len(), 1, "{mgmt:?}");
    let mode = std::fs::metadata(&mgmt[0]).unwrap().permissions().mode();
    assert_eq!(
        mode & 0o777,
        0o600,
        "the management segment is the user's alone"
    );

    // Truncated (as another user could do to iceoryx2's 0666 default): refused, named.
    std::fs::OpenOptions::new()
        .write(true)
        .open(&mgmt[0])
        .unwrap()
        .set_len(0)
        .unwrap();
    let out = run(&mut t);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("management segment"), "{err}");
    assert!(err.contains(&mgmt[0].display().to_string()), "{err}");

    for p in segments_of(&domain) {
        let _ = std::fs::remove_file(p);
    }
    let root = swarmlab_ipc::private_root();
    let _ = std::fs::remove_dir_all(root.join(format!("iceoryx2-{domain}")));
    let _ = std::fs::remove_file(root.join(format!("iceoryx2-{domain}.toml")));
}

//! `swarm experiment --ablation`: a small ablation through real `swarm run` processes
//! writes its tables and its JSON with every variant, model and key, and runs each distinct
//! run once.

use std::time::Duration;
use swarmlab_tests::{setup, stderr};

#[test]
fn an_ablation_writes_its_files_and_shares_runs_a_key_does_not_touch() {
    let mut t = setup("ablation");
    let out = t.path("out");
    let traces = t.path("traces");
    let mut cmd = t.swarm();
    cmd.args(["experiment", "--ablation", "ratio-own=queue,none"])
        .args(["--runs", "2", "--steps", "300", "--jobs", "2", "--out"])
        .arg(&out)
        .arg("--traces")
        .arg(&traces);
    let run = t.output(cmd, Duration::from_secs(300));
    assert!(run.status.success(), "{}", stderr(&run));

    // Two ratio variants × 2 seeds, and the three models that ignore ratio_own once each.
    let mcaps = std::fs::read_dir(&traces)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        })
        .count();
    assert_eq!(mcaps, 2 * 2 + 3 * 2, "distinct runs only");

    let md = std::fs::read_to_string(out.join("ablation.md")).unwrap();
    for want in [
        "ratio_own=queue",
        "ratio_own=none",
        "history1 / ratio",
        "every variant",
        "Which reading the statements pick",
    ] {
        assert!(md.contains(want), "ablation.md lacks {want:?}:\n{md}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ablation.json")).unwrap()).unwrap();
    assert_eq!(json["keys"], serde_json::json!(["ratio_own"]));
    let variants = json["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 2);
    for v in variants {
        let models: Vec<&str> = v["models"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["model"].as_str().unwrap())
            .collect();
        assert_eq!(models, ["ratio", "history1", "history2", "noqueue"]);
        for m in v["models"].as_array().unwrap() {
            assert_eq!(m["runs"], 2);
            for key in [
                "changes_to_red",
                "changes_to_green",
                "foraged_red",
                "red_share_error_per_phase",
                "first_phase_red_foraged_share",
                "specialisation",
                "tracking_error",
                "responses",
            ] {
                assert!(m.get(key).is_some(), "{key} missing in {m}");
            }
        }
        let rel = v["relative"].as_array().unwrap();
        assert_eq!(rel.len(), 3);
        for r in rel {
            let ci = &r["to_red"];
            let (lo, x, hi) = (
                ci["lo"].as_f64().unwrap(),
                ci["ratio"].as_f64().unwrap(),
                ci["hi"].as_f64().unwrap(),
            );
            assert!(lo <= x && x <= hi, "{r}");
        }
        assert!(v["readings"]["ratio_own"].is_string());
    }
    assert_eq!(json["verdicts"].as_array().unwrap().len(), 2);
    // The two ratio variants differ; the models that ignore the key are the same runs.
    let changes = |i: usize, m: usize| variants[i]["models"][m]["changes_to_red"]["mean"].clone();
    assert_ne!(changes(0, 0), changes(1, 0));
    assert_eq!(changes(0, 1), changes(1, 1));

    // A bad key or value is refused before anything runs.
    let mut bad = t.swarm();
    bad.args(["experiment", "--ablation", "ratio-own=twice", "--out"])
        .arg(t.path("bad"));
    let out = t.output(bad, Duration::from_secs(30));
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("queue, once, none"),
        "{}",
        stderr(&out)
    );
}

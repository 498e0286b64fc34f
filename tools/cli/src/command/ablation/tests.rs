use super::*;
use std::collections::BTreeMap;
use swarmlab_analysis::MeanCi;

#[test]
fn axes_parse_with_dashes_and_name_what_is_wrong() {
    let a = parse_axis("ratio-own=queue,once,none").unwrap();
    assert_eq!(a.key, "ratio_own");
    assert_eq!(a.values, ["queue", "once", "none"]);
    assert!(parse_axis("ratio-own").unwrap_err().contains("KEY=V1,V2"));
    assert!(parse_axis("colour=red")
        .unwrap_err()
        .contains("not a reading"));
    let e = parse_axis("ratio_rule=step,fuzzy").unwrap_err();
    assert!(e.contains("ratio_rule") && e.contains("fuzzy"), "{e}");
    assert!(parse_axis("shot_push=").unwrap_err().contains("no value"));
}

#[test]
fn variants_are_the_cross_product() {
    let axes = [
        parse_axis("ratio_own=queue,once,none").unwrap(),
        parse_axis("ratio_rule=probabilistic,step").unwrap(),
    ];
    let v = variants(&axes);
    assert_eq!(v.len(), 6);
    assert_eq!(
        label(&v[0], &axes),
        "ratio_own=queue, ratio_rule=probabilistic"
    );
    assert_eq!(label(&v[5], &axes), "ratio_own=none, ratio_rule=step");
    assert_eq!(
        v[5].shot_push,
        Readings::default().shot_push,
        "other keys stay"
    );
    assert_eq!(slug(&Readings::default()), "default");
    assert_eq!(slug(&v[0]), "ratioown-queue_ratiorule-probabilistic");
    assert_eq!(slug(&v[5]), "default", "none and step are the defaults");
}

#[test]
fn the_bootstrap_ratio_is_the_ratio_of_means_and_brackets_it() {
    let num: BTreeMap<u64, f64> = [(1, 10.0), (2, 12.0), (3, 8.0), (4, 10.0)].into();
    let den: BTreeMap<u64, f64> = [(1, 20.0), (2, 20.0), (3, 20.0), (4, 20.0), (9, 5.0)].into();
    let r = ratio_ci(&num, &den).unwrap();
    assert_eq!(r.seeds, 4, "only the common seeds");
    assert!((r.ratio - 0.5).abs() < 1e-12);
    assert!(
        r.lo <= 0.5 && r.hi >= 0.5 && r.lo >= 0.4 && r.hi <= 0.6,
        "{r:?}"
    );
    assert_eq!(ratio_ci(&num, &den), Some(r), "the resampling is fixed");
    // Identical pairs: no spread.
    let same: BTreeMap<u64, f64> = [(1, 3.0), (2, 3.0)].into();
    let r = ratio_ci(&same, &same).unwrap();
    assert_eq!((r.ratio, r.lo, r.hi), (1.0, 1.0, 1.0));
    assert_eq!(ratio_ci(&same, &BTreeMap::new()), None);
}

/// A model's statistics with the measures the verdict reads.
fn stat(model: &str, ticks: u64, overshoot: f64, error: f64, special: f64) -> ModelStats {
    let one = |x: f64| MeanCi {
        mean: x,
        ci95: 0.0,
        n: 1,
    };
    ModelStats {
        model: model.into(),
        runs: 1,
        changes_to_red: one(10.0),
        changes_to_green: one(10.0),
        foraged_red: one(1.0),
        foraged_green: one(1.0),
        red_share_error_per_phase: vec![],
        red_share_error: one(error),
        tracking_error: one(error),
        first_phase_red_foraged_share: one(0.2),
        minor_colour_robot_share: Some(one(0.25)),
        minor_colour_puck_share: Some(0.2),
        specialisation: one(special),
        responses: vec![Response {
            at: 1000,
            from: 0.3,
            to: 0.8,
            ticks_to_90: Some(ticks),
            overshoot,
        }],
    }
}

fn variant(label: &str, ratio: ModelStats, noqueue_times: f64) -> VariantResult {
    let ci = |r: f64| {
        Some(RatioCi {
            ratio: r,
            lo: r,
            hi: r,
            seeds: 1,
        })
    };
    VariantResult {
        label: label.into(),
        readings: Readings::default(),
        models: vec![
            ratio,
            stat("history1", 130, 0.03, 0.10, 0.55),
            stat("history2", 340, 0.01, 0.13, 0.61),
        ],
        relative: vec![Relative {
            model: "noqueue".into(),
            to_red: ci(noqueue_times),
            to_green: ci(noqueue_times),
        }],
    }
}

#[test]
fn the_statements_pick_the_variant_that_meets_most_then_ranks_best() {
    let results = [
        // Slow: not the fastest response; otherwise like the others.
        variant("slow", stat("ratio", 200, 0.10, 0.09, 0.2), 5.0),
        // Meets the statements the others meet, and no-queue switches 8 times as often.
        variant("good", stat("ratio", 60, 0.12, 0.09, 0.2), 8.0),
        // Meets as many, ranks lower (less overshoot, no-queue only 4 times).
        variant("fine", stat("ratio", 70, 0.11, 0.09, 0.2), 4.0),
        // Specialised: fails "forage equally", and no-queue only twice.
        variant("special", stat("ratio", 50, 0.20, 0.09, 0.5), 2.0),
    ];
    let v = verdicts(&results, 20);
    assert_eq!(v.len(), 4);
    assert!(!v[0].fastest_response && v[1].fastest_response);
    assert!(v[1].worst_overshoot && v[1].minor_colour && v[1].forage_equally);
    assert!(!v[1].worst_error, "0.09 is below the queue models' errors");
    assert!(!v[3].forage_equally && !v[3].noqueue_many_times);
    assert_eq!(v[1].met, 5);
    assert_eq!(v[2].met, 5);
    assert!(v[1].rank_sum < v[2].rank_sum);
    assert_eq!(chosen(&v).map(|c| c.label.as_str()), Some("good"));
}

#[test]
fn responses_by_hand() {
    // 0.3 until tick 10, then 0.8: the curve reaches 0.75 (90 % of the step) at tick 13
    // and peaks at 0.9; then 0.5 from tick 20, reached at once, dipping to 0.45.
    let mut curve = vec![0.3; 10];
    curve.extend([0.4, 0.5, 0.6, 0.76, 0.9, 0.85, 0.8, 0.8, 0.8, 0.8]);
    curve.extend([0.5, 0.45, 0.5, 0.5]);
    let r = responses(&curve, &[(0, 0.3), (10, 0.8), (20, 0.5)]);
    assert_eq!(r.len(), 2);
    assert_eq!(r[0].ticks_to_90, Some(3));
    assert!((r[0].overshoot - 0.1).abs() < 1e-12);
    assert_eq!(r[1].ticks_to_90, Some(0));
    assert!((r[1].overshoot - 0.05).abs() < 1e-12);
    // A step never covered.
    let flat = vec![0.3; 30];
    let r = responses(&flat, &[(0, 0.3), (10, 0.8)]);
    assert_eq!(r[0].ticks_to_90, None);
    assert_eq!(r[0].overshoot, 0.0);
}

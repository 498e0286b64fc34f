//! Tests of the figures: axes, dashes, schedule lines and the models' looks.

use super::*;

#[test]
fn count_axes_tick_at_integers() {
    for (lo, hi) in [
        (0.0, 3.0),
        (0.0, 1.0),
        (0.0, 7.3),
        (0.0, 1234.0),
        (0.0, 30.0),
    ] {
        let t = nice_ticks(lo, hi, true);
        assert!(!t.is_empty());
        assert!(t.iter().all(|x| x.fract() == 0.0), "{lo}..{hi}: {t:?}");
        assert!(t.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(decimals(&t), 0);
    }
    assert_eq!(nice_ticks(0.0, 3.0, true), vec![0.0, 1.0, 2.0, 3.0]);
    let t = nice_ticks(0.0, 0.3, false);
    assert_eq!(decimals(&t), 2, "{t:?}");
}

#[test]
fn dashes_cover_the_pattern() {
    // 30 px, 10 on 5 off: on 0–10, 15–25, 30.
    let d = dash(&[(0.0, 0.0), (30.0, 0.0)], &[10.0, 5.0]);
    assert_eq!(d[0], vec![(0, 0), (10, 0)]);
    assert_eq!(d[1], vec![(15, 0), (25, 0)]);
    assert_eq!(dash(&[(0.0, 0.0), (30.0, 0.0)], &[]).len(), 1);
    // The pattern carries over a corner.
    let d = dash(&[(0.0, 0.0), (6.0, 0.0), (6.0, 6.0)], &[10.0, 5.0]);
    assert_eq!(d[0], vec![(0, 0), (6, 0), (6, 4)]);
}

#[test]
fn an_unreached_phase_is_not_drawn() {
    let c = swarmlab_protocol::Scenario {
        steps: Some(3000),
        schedule: Some("0:0.3,1000:0.8,2000:0.5".into()),
        ..swarmlab_protocol::Scenario::default()
    }
    .validate()
    .unwrap();
    assert_eq!(
        schedule_line(&c, 1500),
        vec![(0.0, 0.3), (1000.0, 0.3), (1000.0, 0.8), (1500.0, 0.8)]
    );
    assert_eq!(
        schedule_text(&c, 1500),
        "30 % red to tick 1000, 80 % to 1500"
    );
    assert_eq!(
        schedule_text(&c, 3000),
        "30 % red to tick 1000, 80 % to 2000, 50 % to 3000"
    );
}

#[test]
fn every_model_has_its_own_look() {
    use swarmlab_protocol::Model;
    for (i, &a) in Model::ALL.iter().enumerate() {
        for &b in &Model::ALL[i + 1..] {
            let (la, lb) = (Look::of(a), Look::of(b));
            assert_ne!(la.color, lb.color, "{a} and {b} share a colour");
            assert_ne!(la.marker, lb.marker, "{a} and {b} share a marker");
            assert_ne!(a.name(), b.name(), "{a} and {b} share a label");
        }
    }
    // The paper's models keep the paper's line styles.
    assert_eq!(model_style(Model::Ratio), LineStyle::DashDot);
    assert_eq!(model_style(Model::History1), LineStyle::Dotted);
    assert_eq!(model_style(Model::History2), LineStyle::Solid);
    assert_eq!(model_style(Model::NoQueue), LineStyle::Dashed);
}

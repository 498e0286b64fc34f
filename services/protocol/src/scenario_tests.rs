//! The scenario's parsing and validation: defaults, overrides, TOML round trips, readings,
//! seeds, and a field named for every bad value.

use super::*;
use crate::readings::{QueueFill, RatioOwn, RatioRule, ShotPush, Thresholds};

#[test]
fn default_is_the_paper_scenario() {
    let c = Config::default();
    assert_eq!((c.robots, c.pucks, c.steps, c.agents), (20, 50, 3000, 20));
    assert_eq!(c.model, Model::History2);
    assert_eq!(c.queue_len, 20);
    assert_eq!(c.schedule.phases().len(), 3);
    assert_eq!(c.schedule.phase_of(999), 0);
    assert_eq!(c.schedule.phase_of(1000), 1);
    assert_eq!(c.schedule.phase_of(2999), 2);
}

#[test]
fn flags_override_the_file() {
    let file = Scenario::from_toml("robots = 10\nseed = 5\n").unwrap();
    let flags = Scenario {
        seed: Some(RawSeed::Int(7)),
        ..Scenario::default()
    };
    let c = file.overridden_by(&flags).validate().unwrap();
    assert_eq!((c.robots, c.seed, c.agents), (10, 7, 10));
}

#[test]
fn round_trips_through_toml() {
    let c = Config::default();
    let back = Scenario::from_toml(&c.to_toml())
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(c, back);
}

fn field_of(s: Scenario) -> &'static str {
    match s.validate() {
        Err(ScenarioError::Field { field, .. }) => field,
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn bad_values_name_their_field() {
    let s = |f: fn(&mut Scenario)| {
        let mut s = Scenario::default();
        f(&mut s);
        s
    };
    assert_eq!(field_of(s(|s| s.robots = Some(-1))), "robots");
    assert_eq!(field_of(s(|s| s.robots = Some(60_000))), "robots");
    assert_eq!(field_of(s(|s| s.pucks = Some(-5))), "pucks");
    assert_eq!(field_of(s(|s| s.agents = Some(21))), "agents");
    assert_eq!(field_of(s(|s| s.agents = Some(0))), "agents");
    assert_eq!(field_of(s(|s| s.model = Some("bees".into()))), "model");
    assert_eq!(field_of(s(|s| s.queue_len = Some(0))), "queue_len");
    assert_eq!(field_of(s(|s| s.steps = Some(0))), "steps");
    assert_eq!(field_of(s(|s| s.arena_radius = Some(1.0))), "arena_radius");
    assert_eq!(
        field_of(s(|s| s.arena_radius = Some(f64::NAN))),
        "arena_radius"
    );
    for bad in [
        "",
        "5:0.3",
        "0:0.3,0:0.5",
        "0:0.3,2000:0.8,1000:0.5",
        "0:1.5",
        "0:x",
    ] {
        let sc = Scenario {
            schedule: Some(bad.into()),
            ..Scenario::default()
        };
        assert_eq!(field_of(sc), "schedule", "{bad}");
    }
}

#[test]
fn adaptive_and_energy_keys_are_checked_by_name_and_round_trip() {
    let s = |f: fn(&mut Scenario)| {
        let mut s = Scenario::default();
        f(&mut s);
        s
    };
    assert_eq!(field_of(s(|s| s.xi = Some(-0.1))), "xi");
    assert_eq!(field_of(s(|s| s.phi = Some(f64::INFINITY))), "phi");
    assert_eq!(field_of(s(|s| s.theta_max = Some(1.5))), "theta_max");
    assert_eq!(
        field_of(s(|s| {
            s.theta_min = Some(0.6);
            s.theta_max = Some(0.4)
        })),
        "theta_min"
    );
    assert_eq!(field_of(s(|s| s.e_switch = Some(-1.0))), "e_switch");
    assert_eq!(field_of(s(|s| s.e_move = Some(f64::NAN))), "e_move");
    let c = Scenario::from_toml("model = \"adaptive\"\nxi = 0.02\ne_switch = 25.0\n")
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!((c.adaptive.xi, c.adaptive.phi), (0.02, 0.001));
    assert_eq!((c.energy.e_switch, c.energy.e_move), (25.0, 1.0));
    let back = Scenario::from_toml(&c.to_toml())
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(back, c);
}

#[test]
fn a_short_run_keeps_only_the_phases_it_reaches() {
    let c = Scenario {
        steps: Some(1500),
        ..Scenario::default()
    }
    .validate()
    .unwrap();
    assert_eq!(c.schedule.phases().len(), 2);
}

#[test]
fn readings_parse_from_toml_and_name_their_key() {
    let c = Scenario::from_toml("ratio_own = \"none\"\nratio_rule = \"step\"\nshot_push = \"closest\"\nqueue_fill = \"held\"\nthresholds = \"equal\"\n")
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(c.readings.ratio_own, RatioOwn::None);
    assert_eq!(c.readings.ratio_rule, RatioRule::Step);
    assert_eq!(c.readings.shot_push, ShotPush::Closest);
    assert_eq!(c.readings.queue_fill, QueueFill::Held);
    assert_eq!(c.readings.thresholds, Thresholds::Equal);
    let back = Scenario::from_toml(&c.to_toml())
        .unwrap()
        .validate()
        .unwrap();
    assert_eq!(back, c);
    assert_eq!(Config::default().readings, Readings::default());
    for key in crate::readings::KEYS {
        let sc = Scenario::from_toml(&format!("{key} = \"bogus\"\n")).unwrap();
        assert_eq!(field_of(sc), key);
    }
}

#[test]
fn every_u64_seed_round_trips_through_toml() {
    for seed in [0, 1, i64::MAX as u64, i64::MAX as u64 + 1, u64::MAX] {
        let c = Scenario {
            seed: Some(seed.into()),
            ..Scenario::default()
        }
        .validate()
        .unwrap();
        assert_eq!(c.seed, seed);
        let back = Scenario::from_toml(&c.to_toml())
            .unwrap()
            .validate()
            .unwrap();
        assert_eq!(back.seed, seed);
    }
}

#[test]
fn a_toml_seed_is_an_integer_or_a_string_of_digits() {
    let seed = |text: &str| Scenario::from_toml(text).map(|s| s.validate().map(|c| c.seed));
    assert_eq!(seed("seed = 7\n").unwrap().unwrap(), 7);
    assert_eq!(
        seed("seed = 9223372036854775807\n").unwrap().unwrap(),
        i64::MAX as u64
    );
    assert_eq!(
        seed("seed = \"18446744073709551615\"\n").unwrap().unwrap(),
        u64::MAX
    );
    assert_eq!(seed("seed = \"42\"\n").unwrap().unwrap(), 42);
    for bad in [
        "seed = -1\n",
        "seed = \"-1\"\n",
        "seed = \"18446744073709551616\"\n",
        "seed = \"0x10\"\n",
        "seed = \"\"\n",
    ] {
        match seed(bad).unwrap() {
            Err(ScenarioError::Field { field, .. }) => assert_eq!(field, "seed", "{bad}"),
            other => panic!("{bad}: expected a seed error, got {other:?}"),
        }
    }
    // Beyond i64 as a bare integer, or not a number at all: refused by the parser, with
    // the key in the message.
    for bad in [
        "seed = 18446744073709551615\n",
        "seed = 1.5\n",
        "seed = true\n",
    ] {
        let err = seed(bad).unwrap_err();
        assert!(err.contains("seed"), "{bad}: {err}");
    }
}

#[test]
fn unknown_keys_are_refused() {
    let err = Scenario::from_toml("robotz = 3\n").unwrap_err();
    assert!(err.contains("robotz"), "{err}");
}

#[test]
fn the_example_sets_every_key_off_its_default_and_survives_the_document() {
    let example = Scenario::example();
    let config = example.validate().unwrap();
    // Validated and given back, the example is itself: no key is lost, clamped or defaulted.
    assert_eq!(config.to_scenario(), example);
    assert_eq!(Config::from_toml(&config.to_toml()).unwrap(), config);
    let table = |s: &Scenario| match toml::Value::try_from(s).unwrap() {
        toml::Value::Table(t) => t,
        other => panic!("a scenario serialises to a table, not {other:?}"),
    };
    let default = table(&Config::default().to_scenario());
    let example = table(&example);
    let keys: Vec<&str> = example.keys().map(String::as_str).collect();
    let mut sorted = Scenario::KEYS.to_vec();
    sorted.sort_unstable();
    assert_eq!(keys, sorted, "the document holds every key of the table");
    for key in Scenario::KEYS {
        assert_ne!(
            example[*key], default[*key],
            "the example leaves `{key}` at its default"
        );
    }
}

#[test]
fn the_document_is_the_toml_of_every_key_in_the_table_order() {
    let doc = Config::default().to_toml();
    let keys: Vec<&str> = doc
        .lines()
        .filter_map(|l| l.split_once(" = ").map(|(k, _)| k))
        .collect();
    assert_eq!(keys, Scenario::KEYS);
}

#[test]
fn a_bad_document_is_refused_with_its_key() {
    match Config::from_toml("robots = \"six\"\n") {
        Err(e @ ScenarioError::Document { .. }) => {
            let text = e.to_string();
            assert!(text.starts_with("scenario document: "), "{text}");
            assert!(text.contains("robots"), "{text}");
        }
        other => panic!("expected a document error, got {other:?}"),
    }
    match Config::from_toml("robots = 0\n") {
        Err(ScenarioError::Field { field, .. }) => assert_eq!(field, "robots"),
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn the_default_document_keeps_its_bytes() {
    // The trace's scenario record (`scenario_toml`) is this text: pinned, so that the key
    // table never changes what earlier versions wrote.
    let doc = "robots = 20\npucks = 50\nsteps = 3000\nagents = 20\nmodel = \"history2\"\n\
               queue_len = 20\nseed = 1\nschedule = \"0:0.3,1000:0.8,2000:0.5\"\n\
               deadline_ms = 1000\narena_radius = 10.01\nratio_own = \"none\"\n\
               ratio_rule = \"step\"\nshot_push = \"all\"\nqueue_fill = \"zeros\"\n\
               thresholds = \"uniform\"\nxi = 0.01\nphi = 0.001\ntheta_min = 0.05\n\
               theta_max = 0.95\ne_move = 1.0\ne_shot = 0.1\ne_grasp = 1.0\ne_switch = 10.0\n";
    assert_eq!(Config::default().to_toml(), doc);
    let big = Scenario {
        seed: Some(u64::MAX.into()),
        ..Scenario::default()
    };
    let text = big.validate().unwrap().to_toml();
    assert!(
        text.contains("\nseed = \"18446744073709551615\"\n"),
        "{text}"
    );
}

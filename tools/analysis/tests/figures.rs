//! The figures and reports from small hand-made traces: every figure file is written and
//! non-empty for one run and for two, and a schedule phase the runs never reached shows as
//! empty ("–"), not as 0 %.

use std::collections::BTreeMap;
use std::path::PathBuf;
use swarmlab_analysis::{analyse, by_model, plot, report, RunAnalysis, Trace};
use swarmlab_protocol::{Behaviour, Color, Model, Scenario, Tick};
use swarmlab_trace::messages::{PuckJson, PucksIn, RobotJson, RobotsIn};

/// A run of `model` that stops at tick 45 of 60: phases start at 0 (30 % red), 30 (80 %)
/// and 50 (50 %, never reached). Four robots circle the centre, taking a shot every 8
/// ticks; robot 0 forages red, the others green; one puck is replaced at tick 20.
fn trace(model: Model, seed: u64) -> Trace {
    let config = Scenario {
        robots: Some(4),
        pucks: Some(6),
        steps: Some(60),
        agents: Some(1),
        model: Some(model.name().into()),
        seed: Some(seed.into()),
        schedule: Some("0:0.3,30:0.8,50:0.5".into()),
        ..Scenario::default()
    }
    .validate()
    .expect("a valid scenario");
    let mut scenario = BTreeMap::new();
    scenario.insert("scenario_toml".to_string(), config.to_toml());
    scenario.insert("engine".to_string(), "in-process".to_string());
    let robots = (0..=45u64)
        .map(|tick| RobotsIn {
            tick: Tick(tick),
            robots: (0..4u32)
                .map(|id| {
                    let a = id as f32 * 1.5 + tick as f32 * 0.05 * (1.0 + seed as f32 / 10.0);
                    let foraged = (tick as u32 * (id + 1)) / 15;
                    RobotJson {
                        id,
                        x: 4.0 * a.cos(),
                        y: 4.0 * a.sin(),
                        heading: a + std::f32::consts::FRAC_PI_2,
                        odometry: tick as f32 * 0.25,
                        color: if id == 0 { Color::Red } else { Color::Green },
                        behaviour: Behaviour::Wander,
                        online: true,
                        blocked: false,
                        foraged: if id == 0 { [foraged, 0] } else { [0, foraged] },
                        changes_to: [(tick as u32 + id) / 20, (tick as u32 + id) / 25],
                        rejected: 0,
                        missed: 0,
                        shares: [0.3, 0.7],
                        scores: [0.6, 1.4],
                        thresholds: [0.5, 0.5],
                        shots: if tick == 0 {
                            0
                        } else {
                            1 + (tick as u32 - 1) / 8
                        },
                    }
                })
                .collect(),
        })
        .collect();
    let pucks = |moved: bool| -> Vec<PuckJson> {
        (0..6u32)
            .map(|id| {
                let a = id as f32;
                let r = if moved && id == 0 { 2.0 } else { 4.5 };
                PuckJson {
                    id: if moved && id == 0 { 6 } else { id },
                    color: if id < 2 { Color::Red } else { Color::Green },
                    x: r * a.cos(),
                    y: r * a.sin(),
                }
            })
            .collect()
    };
    Trace {
        path: PathBuf::from(format!("{}-{seed}.mcap", model.name())),
        bytes: 1000,
        scenario,
        robots,
        pucks: vec![
            PucksIn {
                tick: Tick(0),
                pucks: pucks(false),
            },
            PucksIn {
                tick: Tick(20),
                pucks: pucks(true),
            },
        ],
        truncated: true,
        ..Trace::default()
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swarmlab-analysis-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

fn figures_of(runs: &[RunAnalysis], name: &str) {
    let dir = scratch(name);
    let written = plot::paper_figures(runs, &dir).expect("figures");
    for stem in [
        "fig1-arena",
        "fig2-foraged",
        "fig3-task-changes",
        "fig4-per-robot",
        "fig5-red-robot-share",
        "fig7-red-foraged-share",
        "fig7-theory",
    ] {
        for ext in ["png", "svg"] {
            let f = dir.join(format!("{stem}.{ext}"));
            assert!(written.contains(&f), "{} listed", f.display());
            let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} written ({len} bytes)", f.display());
        }
    }
    let sweep = plot::sweep_figure_runs(runs, &dir).expect("the sweep figure");
    assert!(sweep.iter().all(|f| f.exists()));
    let models = by_model(runs);
    report::write(&dir, runs, &models, &written).expect("the reports");
    assert!(dir.join("summary.json").exists() && dir.join("summary.md").exists());
    std::fs::remove_dir_all(&dir).expect("scratch removed");
}

#[test]
fn figures_render_for_one_run() {
    let run = analyse(&trace(Model::History2, 1)).expect("analysed");
    figures_of(&[run], "one");
}

#[test]
fn figures_render_for_two_runs_of_two_models() {
    let runs: Vec<RunAnalysis> = [(Model::Ratio, 1), (Model::Ratio, 2), (Model::History1, 1)]
        .into_iter()
        .map(|(m, s)| analyse(&trace(m, s)).expect("analysed"))
        .collect();
    figures_of(&runs, "two");
}

#[test]
fn an_unreached_phase_is_empty_not_zero() {
    let runs: Vec<RunAnalysis> = [1, 2]
        .into_iter()
        .map(|s| analyse(&trace(Model::Ratio, s)).expect("analysed"))
        .collect();
    let r = &runs[0];
    assert_eq!(r.ticks, 45);
    assert!(swarmlab_analysis::phase_reached(&r.summary, 1));
    assert!(!swarmlab_analysis::phase_reached(&r.summary, 2));
    // The run's phase table: phase 3 has a dash, phases 1 and 2 a share.
    let mut text = String::new();
    report::render_summary(&r.summary, report::Format::Markdown, &mut text);
    let row = |i: usize| {
        text.lines()
            .find(|l| l.starts_with(&format!("| {i} | ")))
            .unwrap_or_else(|| panic!("phase {i} row in\n{text}"))
            .to_string()
    };
    assert!(row(3).ends_with("| – |"), "{}", row(3));
    assert!(row(1).ends_with(" % |"), "{}", row(1));
    // The per-model table: no mean for phase 3.
    let models = by_model(&runs);
    assert_eq!(models[0].red_share_per_phase.len(), 3);
    assert_eq!(models[0].red_share_per_phase[2].n, 0);
    assert_eq!(models[0].red_share_per_phase[1].n, 2);
    let mut md = String::new();
    report::models_markdown(&models, &mut md);
    let line = md
        .lines()
        .find(|l| l.starts_with("| ratio |"))
        .expect("ratio row");
    assert!(line.contains(", –"), "{line}");
    // Encounters exist for the two reached phases only, and reach summary.json.
    assert_eq!(
        r.encounters
            .phases
            .iter()
            .map(|p| p.phase)
            .collect::<Vec<_>>(),
        vec![1, 2]
    );
    assert_eq!(models[0].encounters.len(), 2);
    let json = report::summary_json(&runs[..1], &models);
    let phases = json["encounters"]["phases"].as_array().expect("encounters");
    assert_eq!(phases.len(), 2);
    assert!(phases[0]["encounter"].is_number());
    assert!(phases[0]["paper"]
        .as_f64()
        .is_some_and(|p| (p - 0.09 / 0.58).abs() < 1e-9));
}

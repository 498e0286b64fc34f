//! Attaching to the world before any file is written: its run information (one subscriber
//! for the whole set-up), the scenario (given, or as the world publishes it), the check that
//! the world is the run to record, and its current tick for `--resume`.

use crate::{RecorderError, Recording};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use swarmlab_ipc::{self as ipc, Ipc, Side};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::readings::Readings;
use swarmlab_protocol::{Config, Model, RunInfo, Scenario, WorldStatus};

/// The run's scenario and where it came from (the trace's `scenario_source`): the TOML the
/// launcher gave, else the scenario file, else the world's.
pub(crate) fn scenario(
    opts: &Recording,
    node: &Node<Ipc>,
    info: &mut InfoWatch,
    until: Instant,
    stop: &AtomicBool,
) -> Result<(Config, String), RecorderError> {
    Ok(match &opts.scenario {
        None if opts.scenario_toml.is_some() => {
            let text = opts.scenario_toml.as_deref().unwrap_or_default();
            let config = Scenario::from_toml(text)
                .and_then(|s| s.validate().map_err(|e| e.to_string()))
                .map_err(|e| RecorderError::Scenario(format!("the scenario given: {e}")))?;
            (config, "launcher".to_string())
        }
        Some(path) => (
            Scenario::from_file(path)
                .and_then(|s| s.validate())
                .map_err(|e| {
                    RecorderError::Scenario(format!("the scenario file {}: {e}", path.display()))
                })?,
            "file".to_string(),
        ),
        None => scenario_from_world(node, &opts.run, info, until, stop)?,
    })
}

/// The scenario as the world publishes it: the TOML of the `scenario` service if its history
/// reaches us, else the run information (its other fields then take their defaults).
fn scenario_from_world(
    node: &Node<Ipc>,
    run: &RunPrefix,
    info_watch: &mut InfoWatch,
    until: Instant,
    stop: &AtomicBool,
) -> Result<(Config, String), RecorderError> {
    let mut scenario_sub = None;
    let mut info_seen: Option<(RunInfo, Instant)> = None;
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(RecorderError::Stopped(
                "before the world's scenario arrived",
            ));
        }
        if scenario_sub.is_none() {
            scenario_sub = ipc::scenario_service(node, run, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        if let Some(sub) = &scenario_sub {
            if let Ok(Some(sample)) = sub.receive() {
                let text = sample.payload().as_str().to_string();
                let config = Scenario::from_toml(&text)
                    .and_then(|s| s.validate().map_err(|e| e.to_string()))
                    .map_err(|e| RecorderError::Scenario(format!("the world's scenario: {e}")))?;
                return Ok((config, "scenario service".into()));
            }
        }
        if let Some(info) = info_watch.poll() {
            info_seen.get_or_insert((info, Instant::now()));
        }
        // The scenario's history reaches a late subscriber only if the world updates its
        // connections; give it a moment after the run information came, then make do.
        if let Some((info, at)) = info_seen {
            if at.elapsed() > Duration::from_millis(250) {
                let model = Model::from_wire(info.model).unwrap_or(Model::History2);
                let readings = Readings::from_wire(info.readings).map_err(|key| {
                    RecorderError::Scenario(format!(
                        "the world's run information has an unknown `{key}` byte"
                    ))
                })?;
                let config = Scenario {
                    robots: Some(info.robots as i64),
                    agents: Some(info.agents as i64),
                    steps: Some(info.steps as i64),
                    queue_len: Some(info.queue_len as i64),
                    seed: Some(info.seed.into()),
                    model: Some(model.name().into()),
                    ..Scenario::default()
                }
                .with_unset_readings(&readings)
                .validate()
                .map_err(|e| {
                    RecorderError::Scenario(format!("the world's run information: {e}"))
                })?;
                return Ok((
                    config,
                    "run info (pucks, schedule, deadline and arena radius are defaults; pass --scenario)".into(),
                ));
            }
        }
        if Instant::now() >= until {
            return Err(RecorderError::NoWorld {
                run: run.to_string(),
                what: "published its scenario",
                detail: String::new(),
            });
        }
        let _ = node.wait(Duration::from_millis(10));
    }
}

/// The world's run information, through one subscriber kept for the whole set-up. (A
/// subscriber made anew just after another was dropped can take its slot before the world
/// has seen the change, and then never gets the history: seen in half of the tries.)
pub(crate) struct InfoWatch {
    sub: Subscriber<Ipc, RunInfo, ()>,
    seen: Option<RunInfo>,
}

impl InfoWatch {
    /// Subscribes to the run information, waiting for the world to create its service.
    pub(crate) fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        until: Instant,
        stop: &AtomicBool,
    ) -> Result<Self, RecorderError> {
        let service =
            ipc::open_waiting(until, stop, || ipc::info_service(node, run, 1, Side::Open))
                .map_err(|e| {
                    if stop.load(Ordering::Relaxed) {
                        RecorderError::Stopped("before the world came up")
                    } else {
                        RecorderError::NoWorld {
                            run: run.to_string(),
                            what: "came up",
                            detail: format!(": {e}"),
                        }
                    }
                })?;
        let sub = service
            .subscriber_builder()
            .history_request(1)
            .create()
            .map_err(|e| ipc::IpcError::new("cannot subscribe to", &run.info(), e))?;
        Ok(Self { sub, seen: None })
    }

    /// The latest run information received so far.
    fn poll(&mut self) -> Option<RunInfo> {
        while let Ok(Some(sample)) = self.sub.receive() {
            self.seen = Some(*sample.payload());
        }
        self.seen
    }
}

/// Checks that the world serving `run` runs `config` (the fields its run information
/// carries) and, when given, has the run's `nonce`, before any file is written: a trace never
/// claims another run's scenario.
pub(crate) fn check_run(
    node: &Node<Ipc>,
    run: &RunPrefix,
    config: &Config,
    nonce: Option<u64>,
    info_watch: &mut InfoWatch,
    until: Instant,
    stop: &AtomicBool,
) -> Result<(), RecorderError> {
    let info = loop {
        if let Some(info) = info_watch.poll() {
            break info;
        }
        if stop.load(Ordering::Relaxed) {
            return Err(RecorderError::Stopped(
                "before the world's run information came",
            ));
        }
        if Instant::now() >= until {
            return Err(RecorderError::NoWorld {
                run: run.to_string(),
                what: "published its run information",
                detail: String::new(),
            });
        }
        let _ = node.wait(Duration::from_millis(5));
    };
    let other = |why: String| {
        Err(RecorderError::OtherRun {
            run: run.to_string(),
            why,
        })
    };
    if let Some(n) = nonce {
        if info.nonce != n {
            return other(format!(
                "its nonce is {:016x}, the run's {n:016x} (another world took the prefix)",
                info.nonce
            ));
        }
    }
    let fields = [
        ("robots", u64::from(config.robots), u64::from(info.robots)),
        ("agents", config.agents.into(), info.agents.into()),
        ("steps", config.steps, info.steps),
        ("seed", config.seed, info.seed),
        ("queue_len", config.queue_len.into(), info.queue_len.into()),
        ("model", config.model.to_wire().into(), info.model.into()),
    ];
    for (key, ours, world) in fields {
        if ours != world {
            return other(format!(
                "the scenario given has {key} {}, the world {}",
                shown(key, ours),
                shown(key, world)
            ));
        }
    }
    if config.readings.to_wire() != info.readings {
        return other("the scenario given has other readings than the world's".into());
    }
    if config.adaptive.to_wire() != info.adaptive {
        return other(
            "the scenario given has other adaptive-model parameters than the world's".into(),
        );
    }
    Ok(())
}

/// A run-information field as a person reads it: models by name.
fn shown(key: &str, v: u64) -> String {
    match key {
        "model" => u8::try_from(v)
            .ok()
            .and_then(Model::from_wire)
            .map_or_else(|| v.to_string(), |m| m.name().to_string()),
        _ => v.to_string(),
    }
}

/// The world's current tick from its status (published every 16 ticks), for `--resume`.
pub(crate) fn current_tick(node: &Node<Ipc>, run: &RunPrefix, stop: &AtomicBool) -> Option<u64> {
    let sub = ipc::status_service(node, run, Side::Open)
        .ok()?
        .subscriber_builder()
        .history_request(1)
        .create()
        .ok()?;
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until && !stop.load(Ordering::Relaxed) {
        let mut last: Option<WorldStatus> = None;
        while let Ok(Some(s)) = sub.receive() {
            last = Some(*s.payload());
        }
        if let Some(s) = last {
            return Some(s.tick);
        }
        let _ = node.wait(Duration::from_millis(5));
    }
    None
}

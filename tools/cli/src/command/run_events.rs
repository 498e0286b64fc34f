//! What happens to a `swarm run` while its processes run, as the launcher reads it each turn
//! of its loop: the world's status (its tick, whether it left its set-up), agents of its own
//! that exited early, and the recorder's failure.

use crate::launch::Launch;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::Node;
use std::process::ExitStatus;
use swarmlab_ipc::{self as ipc, Ipc, Side};
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::{RunState, WorldStatus};

/// The run's events as read so far.
pub struct Events {
    /// The world's status, once it offers it.
    status: Option<Subscriber<Ipc, WorldStatus, ()>>,
    /// The world's last tick.
    pub tick: u64,
    /// Whether the world left its set-up (its status said so).
    pub started: bool,
    /// Agents whose early exit was reported (block, pid): each exit is said once.
    reported: Vec<(usize, u32)>,
    /// Chaos kills are on: agents' exits are the supervisor's, not news.
    chaos: bool,
}

impl Events {
    /// Nothing read yet; under chaos (`chaos`) agents' exits are not reported.
    pub fn new(chaos: bool) -> Events {
        Events {
            status: None,
            tick: 0,
            started: false,
            reported: Vec::new(),
            chaos,
        }
    }

    /// The world's statuses since the last call (the subscription is opened once the world
    /// offers it); the tick and whether the run started follow them.
    pub fn statuses(&mut self, node: &Node<Ipc>, run: &RunPrefix) -> Vec<WorldStatus> {
        if self.status.is_none() {
            self.status = ipc::status_service(node, run, Side::Open)
                .ok()
                .and_then(|s| s.subscriber_builder().history_request(1).create().ok());
        }
        let mut out = Vec::new();
        if let Some(sub) = &self.status {
            while let Ok(Some(sample)) = sub.receive() {
                let st = *sample.payload();
                self.tick = st.tick;
                self.started |= RunState::from_wire(st.state) != RunState::Waiting;
                out.push(st);
            }
        }
        out
    }

    /// Agents the launcher started that exited unsuccessfully, each exit once: (role,
    /// status). None under chaos.
    pub fn early_exits(&mut self, launch: &mut Launch) -> Vec<(String, ExitStatus)> {
        let mut out = Vec::new();
        if self.chaos {
            return out;
        }
        let own = launch.agents.iter_mut().enumerate();
        for (k, a) in own.filter_map(|(k, a)| Some((k, a.as_mut()?))) {
            if let Some(s) = a.poll() {
                if !s.success() && !self.reported.contains(&(k, a.pid())) {
                    out.push((a.role().to_string(), s));
                    self.reported.push((k, a.pid()));
                }
            }
        }
        out
    }
}

/// The recorder's exit, when it exited unsuccessfully.
pub fn recorder_failed(launch: &mut Launch) -> Option<ExitStatus> {
    launch
        .recorder
        .as_mut()
        .and_then(|r| r.poll())
        .filter(|s| !s.success())
}

//! The run's own ports ([`RunPorts`]): the info and scenario every participant reads before
//! tick 0, the world's status (progress) publisher, and the listener the world's wake-ups
//! arrive on.

use super::ServerError;
use crate::world::World;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::Node;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use swarmlab_ipc::{self as ipc, Ipc, IpcError, Side};
use swarmlab_protocol::info::PROTOCOL_VERSION;
use swarmlab_protocol::names::RunPrefix;
use swarmlab_protocol::trace::ScenarioText;
use swarmlab_protocol::{Config, RunInfo, RunState, WorldStatus};

/// The run's own ports: the info, scenario and status publishers every participant reads,
/// and the listener the world's wake-ups arrive on. The services are held for as long as
/// their ports; the fields are in the reverse of their opening order, so they are dropped
/// last opened first.
pub(super) struct RunPorts {
    scenario: Publisher<Ipc, ScenarioText, ()>,
    _scenario_service: publish_subscribe::PortFactory<Ipc, ScenarioText, ()>,
    pub(super) listener: Listener<Ipc>,
    _wake_service: event::PortFactory<Ipc>,
    status: Publisher<Ipc, WorldStatus, ()>,
    _status_service: publish_subscribe::PortFactory<Ipc, WorldStatus, ()>,
    info: Publisher<Ipc, RunInfo, ()>,
    _info_service: publish_subscribe::PortFactory<Ipc, RunInfo, ()>,
}

impl RunPorts {
    /// Opens the run's info, status, wake-up and scenario services, and publishes the
    /// scenario.
    pub(super) fn open(
        node: &Node<Ipc>,
        run: &RunPrefix,
        cfg: &Config,
    ) -> Result<RunPorts, ServerError> {
        let agents = cfg.agents as usize;
        let info_service = ipc::info_service(node, run, agents, Side::Create)?;
        let info = info_service
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.info(), e))?;
        let status_service = ipc::status_service(node, run, Side::Create)?;
        let status = status_service
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.status(), e))?;
        let wake_service = ipc::world_wake_service(node, run, agents, Side::Create)?;
        let listener = wake_service
            .listener_builder()
            .create()
            .map_err(|e| IpcError::new("cannot create listener on", &run.world_wake(), e))?;

        let scenario_service = ipc::scenario_service(node, run, Side::Create)?;
        let scenario = scenario_service
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::new("cannot create publisher on", &run.scenario(), e))?;
        scenario
            .send_copy(ScenarioText::new(&cfg.to_toml()).ok_or(ServerError::ScenarioTooLong)?)
            .map_err(|e| IpcError::new("cannot publish on", &run.scenario(), e))?;
        Ok(RunPorts {
            scenario,
            _scenario_service: scenario_service,
            listener,
            _wake_service: wake_service,
            status,
            _status_service: status_service,
            info,
            _info_service: info_service,
        })
    }

    /// Publishes the run's info, which agents wait for; returns it.
    pub(super) fn announce(
        &self,
        run: &RunPrefix,
        cfg: &Config,
        nonce: u64,
    ) -> Result<RunInfo, IpcError> {
        let info = RunInfo {
            protocol: PROTOCOL_VERSION,
            robots: cfg.robots,
            agents: cfg.agents,
            queue_len: cfg.queue_len,
            seed: cfg.seed,
            steps: cfg.steps,
            model: cfg.model.to_wire(),
            readings: cfg.readings.to_wire(),
            pad: [0; 2],
            adaptive: cfg.adaptive.to_wire(),
            nonce,
        };
        self.info
            .send_copy(info)
            .map_err(|e| IpcError::new("cannot publish on", &run.info(), e))?;
        Ok(info)
    }

    /// Lets subscribers that joined late get the info, the scenario and the last status
    /// from the history (a progress bar or a probe that joins during the set-up sees it
    /// waiting).
    pub(super) fn update_connections(&self) {
        let _ = self.info.update_connections();
        let _ = self.scenario.update_connections();
        let _ = self.status.update_connections();
    }

    /// Publishes the world's status.
    pub(super) fn publish_status(&self, world: &World, state: RunState, online: u32) {
        let foraged = world.robots().iter().fold([0u32; 2], |acc, r| {
            [acc[0] + r.foraged[0], acc[1] + r.foraged[1]]
        });
        let _ = self.status.send_copy(WorldStatus {
            tick: world.tick(),
            steps: world.config().steps,
            foraged,
            agents_online: online,
            state: state as u8,
            pad: [0; 3],
        });
    }
}

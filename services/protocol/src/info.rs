//! `info` and `status`: what the world announces about the run. `info` is published once
//! with history, so an agent that connects late still learns the scenario; `status` is
//! published as the run goes, for progress bars.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Version of this protocol; an agent refuses a world with another. 2: frames carry
/// `FRAME_SPIN`, the world wakes the recorder on `trace/wake`. 3: `RunInfo` carries the
/// run's readings. 4: `RunInfo` carries the adaptive model's parameters and the run's nonce.
pub const PROTOCOL_VERSION: u32 = 4;

/// What every agent needs to know about the run, from the world.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::RunInfo")]
pub struct RunInfo {
    /// [`PROTOCOL_VERSION`] of the world.
    pub protocol: u32,
    /// Number of robots.
    pub robots: u32,
    /// Number of agent blocks the robots are split into.
    pub agents: u32,
    /// Task queue length N.
    pub queue_len: u32,
    /// The run's seed.
    pub seed: u64,
    /// Number of ticks the run lasts.
    pub steps: u64,
    /// The task-allocation model (see [`crate::Model::to_wire`]).
    pub model: u8,
    /// The run's readings (see [`crate::Readings::to_wire`]).
    pub readings: [u8; 5],
    /// Padding, always zero.
    pub pad: [u8; 2],
    /// The adaptive model's parameters (see [`crate::models::AdaptiveParams::to_wire`]).
    pub adaptive: [f64; 4],
    /// Drawn by the world from the operating system's randomness when it starts, different
    /// for every run (and not part of the simulation): a recorder started for one run can
    /// tell that the world it attached to is that run, not another under the same prefix.
    pub nonce: u64,
}

/// Phase of a run, as the world reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum RunState {
    /// Waiting for agents to connect.
    Waiting = 0,
    /// Ticking.
    Running = 1,
    /// All ticks done.
    Finished = 2,
    /// Stopped early (signal or fault).
    Aborted = 3,
}

impl RunState {
    /// Decodes a state byte; unknown values read as `Aborted`.
    pub fn from_wire(b: u8) -> RunState {
        match b {
            0 => RunState::Waiting,
            1 => RunState::Running,
            2 => RunState::Finished,
            _ => RunState::Aborted,
        }
    }
}

/// Progress of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::WorldStatus")]
pub struct WorldStatus {
    /// Ticks completed.
    pub tick: u64,
    /// Ticks the run lasts.
    pub steps: u64,
    /// Pucks foraged so far `[red, green]`.
    pub foraged: [u32; 2],
    /// Agent blocks connected and alive.
    pub agents_online: u32,
    /// A [`RunState`] byte.
    pub state: u8,
    /// Padding, always zero.
    pub pad: [u8; 3],
}

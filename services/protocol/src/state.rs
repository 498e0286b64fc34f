//! `state`: a robot controller's whole state in a fixed-size form. Agents send it with every
//! command; the world keeps the latest copy, and hands it back to a restarted agent so the
//! robot resumes exactly where it left off (queue, thresholds, colour, random stream).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Longest task queue whose state fits a [`ControllerState`]; longer queues are not resumable.
pub const RESUME_QUEUE_MAX: usize = 64;

/// `ResumeHeader::flags` bit: the states are the world's copies (otherwise start fresh).
pub const RESUME_VALID: u32 = 1;
/// `ResumeHeader::flags` bit: the hello is refused, another live agent drives the block (an
/// agent over the network and one over shared memory cannot exclude each other otherwise).
pub const RESUME_REFUSED: u32 = 2;

/// A queue of colours, oldest first: entry `i` is green when bit `i` is set.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::QueueState")]
pub struct QueueState {
    /// Colour bits, oldest entry in bit 0.
    pub bits: u64,
    /// Entries held.
    pub len: u32,
    /// Padding, always zero.
    pub pad: u32,
}

/// One controller's state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::ControllerState")]
pub struct ControllerState {
    /// Position in the robot's random stream (a `u128`, low word first).
    pub rng_word_pos: [u64; 2],
    /// Thresholds `[θ_red, θ_green]`.
    pub thresholds: [f64; 2],
    /// Odometry at which the next camera shot is due.
    pub next_shot_at: f64,
    /// The model's last estimate: shares `[red, green]` then scores `[red, green]`.
    pub estimate: [f64; 4],
    /// Camera shots taken.
    pub shots: u32,
    /// Current colour byte.
    pub color: u8,
    /// 1 when this state is complete and resumable.
    pub valid: u8,
    /// Padding, always zero.
    pub pad: [u8; 2],
    /// The task queue (History1, History2) or the puck queue (ratio).
    pub queue: QueueState,
    /// The robot-colour queue (ratio only).
    pub robot_queue: QueueState,
    /// History2's per-shot colour counts, oldest first.
    pub past: [[u8; 2]; RESUME_QUEUE_MAX],
    /// Entries held in `past`.
    pub past_len: u32,
    /// Padding, always zero.
    pub pad2: u32,
}

impl Default for ControllerState {
    fn default() -> Self {
        ControllerState {
            rng_word_pos: [0; 2],
            thresholds: [0.0; 2],
            next_shot_at: 0.0,
            estimate: [0.0; 4],
            shots: 0,
            color: 0,
            valid: 0,
            pad: [0; 2],
            queue: QueueState::default(),
            robot_queue: QueueState::default(),
            past: [[0; 2]; RESUME_QUEUE_MAX],
            past_len: 0,
            pad2: 0,
        }
    }
}

/// Header of the world's answer to an agent's hello.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("swarmlab::ResumeHeader")]
pub struct ResumeHeader {
    /// The tick the agent resumes at (the next frame it will get).
    pub tick: u64,
    /// Bit set of `RESUME_*` flags.
    pub flags: u32,
    /// Number of states in the slice (the block's robots).
    pub robots: u32,
}

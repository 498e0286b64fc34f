//! What a trace is made of, tick by tick, and on what schedule: the [`TickSample`] the world
//! publishes, the trace's clock ([`TICK_NS`]) and the [`RecorderOptions`]. The encoder
//! ([`crate::encode`]) and the file writer ([`crate::writer`]) both take them from here, so
//! the writer depends on the encoder and not the other way round.

use swarmlab_protocol::Tick;

/// Simulated time of one tick: 10 ms, so 100 ticks are one simulated second and the
/// paper's 3000-step run plays in 30 s.
pub const TICK_NS: u64 = 10_000_000;
/// Ticks per simulated second.
pub const TICKS_PER_SECOND: u64 = 1_000_000_000 / TICK_NS;

/// How the recorder encodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// A chunk is closed (and so safe on disk) at least every this many ticks (default 300,
    /// three simulated seconds; the recorder also closes one every wall-clock second, so at
    /// a few thousand ticks per second a crash loses a tenth of a second of the run. A
    /// chunk starts zstd afresh: 300 ticks take 0.8 bytes per robot-tick less than 100).
    pub flush_ticks: u64,
    /// Write the Foxglove scene, `/scene` and `/transforms`, into the file (default off: the
    /// scene is a drawing of `/robots` and `/pucks`, and it costs 3.2 of the 18.7 bytes per
    /// robot-tick of the paper's run, and a quarter of the recorder's CPU per tick; the live
    /// view draws it always, and `swarm replay --live` draws it from a file without one).
    pub scene: bool,
    /// Write `/scene` and `/transforms` at every tick that is a multiple of this (default 10:
    /// 10 frames per simulated second; Foxglove interpolates a frame between two
    /// transforms, and at 5 the transforms would cost 3 instead of 1.8 bytes per
    /// robot-tick; 0: only at keyframes).
    pub scene_every: u64,
    /// A keyframe, which draws every entity of `/scene` again (so a viewer that seeks, or
    /// joins late, has the whole scene within a second), is every tick that is a multiple
    /// of this (default 100, one simulated second; 0: only the first tick).
    pub keyframe_every: u64,
    /// zstd level (0 = the library's default, 3). Default 1: on traces it is both faster
    /// and smaller than 3 (the fast strategy finds the same repeats across ticks).
    pub compression_level: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_ticks: 3 * TICKS_PER_SECOND,
            scene: false,
            scene_every: 10,
            keyframe_every: TICKS_PER_SECOND,
            compression_level: 1,
        }
    }
}

macro_rules! tick_sample {
    (lead: $lf:ident: $lr:ty; companions: $($f:ident: $r:ty),*) => {
        /// One trace sample: the state after `tick` steps and the events of the step that led
        /// to it, one field per per-tick stream of `for_each_tick_stream!` (`robots`, `pucks`,
        /// `events`).
        #[derive(Debug, Clone, Copy)]
        pub struct TickSample<'a> {
            /// Sequence number of the sample (the world's trace `seq`).
            pub seq: u64,
            /// Steps done.
            pub tick: Tick,
            /// The lead stream's records: every robot.
            pub $lf: &'a [$lr],
            $(
                #[doc = concat!("The `", stringify!($f), "` stream's records (`None`: its sample of this tick was lost).")]
                pub $f: Option<&'a [$r]>,
            )*
        }
    };
}
swarmlab_protocol::for_each_tick_stream!(tick_sample);

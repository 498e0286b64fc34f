//! A run's per-tick series (pucks foraged, colour changes, red share, wandering), in a file
//! of its own: the run's analysis fills it, the encounter model reads it.

/// Per-tick series of one run, index `k` = the state after `first_tick + k` steps.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Tick of index 0.
    pub first_tick: u64,
    /// Pucks foraged so far, `[red, green]`.
    pub foraged: Vec<[u32; 2]>,
    /// Colour changes so far, to `[red, green]`.
    pub changes: Vec<[u32; 2]>,
    /// Share of robots foraging red.
    pub red_share: Vec<f64>,
    /// Robots that wandered in the step that led here.
    pub wandering: Vec<u32>,
}

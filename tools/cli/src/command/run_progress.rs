//! What a person sees of `swarm run` while it runs: the progress bar (tick, foraged pucks,
//! agents online) and the launcher's messages, printed above the bar.

use indicatif::{ProgressBar, ProgressStyle};
use swarmlab_protocol::{RunState, WorldStatus};

/// The run's progress bar over `steps` ticks, hidden when `quiet`.
pub fn bar(steps: u64, quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(steps)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} tick {pos}/{len} [{bar:40}] {per_sec} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

/// Shows a status of the world: its tick, and its foraging or that it waits for agents.
pub fn show_status(bar: &ProgressBar, st: &WorldStatus) {
    bar.set_position(st.tick);
    if RunState::from_wire(st.state) == RunState::Waiting {
        bar.set_message("waiting for agents");
    } else {
        bar.set_message(format!(
            "foraged {}/{}, agents online {}",
            st.foraged[0], st.foraged[1], st.agents_online
        ));
    }
}

/// Prints one message on stderr, above the bar.
pub fn say(bar: &ProgressBar, message: impl std::fmt::Display) {
    bar.suspend(|| eprintln!("{message}"));
}

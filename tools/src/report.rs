//! The summary as a person reads it: the paper's headline figures in a few small tables.

use std::fmt::Write;
use world_server::RunSummary;

/// Renders a run summary as text tables.
pub fn render(s: &RunSummary) -> String {
    let c = &s.config;
    let mut out = String::new();
    let processes = if s.engine == "in-process" {
        "in-process engine".to_string()
    } else {
        format!("{} agent processes", s.agents.processes)
    };
    let _ = writeln!(
        out,
        "swarmlab run: model {}, {} robots, {} pucks, {} ticks (of {}), seed {}, N = {}, {}{}",
        c.model,
        c.robots,
        c.pucks,
        s.ticks,
        c.steps,
        c.seed,
        c.queue_len,
        processes,
        if s.aborted { " [STOPPED EARLY]" } else { "" }
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "                      red    green    total");
    let _ = writeln!(
        out,
        "pucks foraged    {:>8} {:>8} {:>8}",
        s.foraged.red,
        s.foraged.green,
        s.foraged.red + s.foraged.green
    );
    let _ = writeln!(
        out,
        "task changes to  {:>8} {:>8} {:>8}",
        s.task_changes.to_red,
        s.task_changes.to_green,
        s.total_changes()
    );
    let _ = writeln!(out);
    let _ = writeln!(out, "phase  from tick  red pucks  mean red robots");
    for (i, p) in c.schedule.phases().iter().enumerate() {
        let mean = s
            .red_robot_share
            .per_phase_mean
            .get(i)
            .copied()
            .unwrap_or(0.0);
        let _ = writeln!(
            out,
            "{:>5} {:>10} {:>9.0}% {:>15.1}%",
            i + 1,
            p.start,
            p.red_share * 100.0,
            mean * 100.0
        );
    }
    let _ = writeln!(
        out,
        "red robots at the end: {:.1}%",
        s.red_robot_share.final_share * 100.0
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "robot  θ_red  final  foraged red/green  changes to red/green"
    );
    for r in &s.robots {
        let _ = writeln!(
            out,
            "{:>5} {:>6.3} {:>6} {:>9} / {:<6} {:>10} / {:<6}",
            r.id,
            r.thresholds[0],
            r.final_color.name(),
            r.foraged_red,
            r.foraged_green,
            r.changes_to_red,
            r.changes_to_green
        );
    }
    let _ = writeln!(out);
    let rejected: u64 = s.commands_rejected.values().sum();
    let _ = writeln!(
        out,
        "commands rejected: {rejected}   missed deadlines (robot-ticks): {}",
        s.commands_missed
    );
    let _ = writeln!(out, "ticks per second: {:.0}", s.ticks_per_second);
    let _ = writeln!(out, "state digest: {}", s.state_digest);
    out
}

//! `names`: every iceoryx2 service and node name of a run, built in one place from the run
//! prefix, so two runs or parallel tests never share a service.

use std::fmt;

/// A validated run prefix: 1–48 characters of `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunPrefix(String);

/// Why a run prefix was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run prefix '{0}' is invalid: use 1 to 48 characters of letters, digits, '-' and '_'")]
pub struct BadRunPrefix(pub String);

impl RunPrefix {
    /// Checks and wraps a prefix given by a user or a launcher.
    pub fn new(s: &str) -> Result<RunPrefix, BadRunPrefix> {
        let ok = !s.is_empty()
            && s.len() <= 48
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if ok {
            Ok(RunPrefix(s.to_string()))
        } else {
            Err(BadRunPrefix(s.to_string()))
        }
    }

    /// A fresh prefix unique on this machine: process id and wall-clock nanoseconds.
    pub fn unique(tag: &str) -> RunPrefix {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        RunPrefix(format!(
            "{tag}-{}-{:x}",
            std::process::id(),
            nanos & 0xffff_ffff_ffff
        ))
    }

    /// The prefix as given.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    fn service(&self, rest: &str) -> String {
        format!("swarmlab/{}/{rest}", self.0)
    }

    /// Run information, published once by the world with history.
    pub fn info(&self) -> String {
        self.service("info")
    }

    /// Progress of the run.
    pub fn status(&self) -> String {
        self.service("status")
    }

    /// Event every agent notifies after publishing its commands; the world listens.
    pub fn world_wake(&self) -> String {
        self.service("world/wake")
    }

    /// Frames of agent block `k`.
    pub fn agent_frame(&self, k: u32) -> String {
        self.service(&format!("agent/{k}/frame"))
    }

    /// Commands of agent block `k`; a single publisher, so one process owns the block.
    pub fn agent_command(&self, k: u32) -> String {
        self.service(&format!("agent/{k}/command"))
    }

    /// The world's answer to block `k`'s hello: the controller states to start from.
    pub fn agent_resume(&self, k: u32) -> String {
        self.service(&format!("agent/{k}/resume"))
    }

    /// Event the world notifies after publishing block `k`'s frames.
    pub fn agent_wake(&self, k: u32) -> String {
        self.service(&format!("agent/{k}/wake"))
    }

    /// The recorder's service of the per-tick stream `stream` (`trace/robots`, `trace/pucks`,
    /// `trace/events`: see `for_each_tick_stream!`), lossless.
    pub fn trace_stream(&self, stream: &str) -> String {
        self.service(&format!("trace/{stream}"))
    }

    /// Event the world notifies when trace samples are waiting for the recorder.
    pub fn trace_wake(&self) -> String {
        self.service("trace/wake")
    }

    /// The recorder's acknowledgements (backpressure for the world).
    pub fn recorder_ack(&self) -> String {
        self.service("trace/ack")
    }

    /// The validated scenario as TOML, published once with history.
    pub fn scenario(&self) -> String {
        self.service("scenario")
    }

    /// A live viewer's service of the per-tick stream `stream` (`live/robots`, ...): lossy,
    /// a ring of samples.
    pub fn live_stream(&self, stream: &str) -> String {
        self.service(&format!("live/{stream}"))
    }

    /// Event the world notifies when live samples are waiting.
    pub fn live_wake(&self) -> String {
        self.service("live/wake")
    }

    /// Zenoh liveliness token of the world of this run (remote agents watch it).
    pub fn world_alive(&self) -> String {
        self.service("world/alive")
    }

    /// Zenoh liveliness token of the agent process `peer` (its random id, in hex) driving
    /// block `k` over the network.
    pub fn agent_alive(&self, k: u32, peer: u64) -> String {
        self.service(&format!("agent/{k}/alive/{peer:016x}"))
    }

    /// Every agent liveliness token of this run (key expression).
    pub fn agent_alive_all(&self) -> String {
        self.service("agent/*/alive/*")
    }

    /// Node name of a process of this run, e.g. `world` or `agent-3`.
    pub fn node(&self, role: &str) -> String {
        format!("swarmlab/{}/{role}", self.0)
    }
}

impl fmt::Display for RunPrefix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_prefix() {
        let p = RunPrefix::new("t1").unwrap();
        assert_eq!(p.agent_frame(3), "swarmlab/t1/agent/3/frame");
        assert_eq!(p.info(), "swarmlab/t1/info");
        assert_eq!(p.live_stream("robots"), "swarmlab/t1/live/robots");
        assert_ne!(
            RunPrefix::new("a").unwrap().world_wake(),
            RunPrefix::new("b").unwrap().world_wake()
        );
    }

    #[test]
    fn refuses_bad_prefixes() {
        assert!(RunPrefix::new("").is_err());
        assert!(RunPrefix::new("a/b").is_err());
        assert!(RunPrefix::new(&"x".repeat(49)).is_err());
        assert!(RunPrefix::new(RunPrefix::unique("run").as_str()).is_ok());
    }
}

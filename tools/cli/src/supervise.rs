//! The supervisor of `swarm run`: fault injection (`--chaos-kill-every`: kill a random agent
//! process every so many ticks, chosen from the chaos seed, and restart it after a delay)
//! and a restart policy for agents that die on their own (`never`, or `on-failure` with
//! exponential backoff). Every kill, crash and restart, and an agent that runs out of
//! restarts, is logged with its tick for the summary; the
//! trace has the world's side of it (`agent_left`, `agent_joined`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};
use swarmlab_protocol::summary::FaultLog;

/// The log's action for an agent that crashed once more with no restart left.
pub const EXHAUSTED: &str = "restarts-exhausted";

/// When and how to kill agents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChaosPlan {
    /// Ticks between two kills.
    pub every: u64,
    /// The signal sent (SIGKILL or SIGTERM).
    pub signal: i32,
    /// Ticks after a kill at which the agent is started again; `None`: never.
    pub restart_after: Option<u64>,
    /// Seed of the choice of victims.
    pub seed: u64,
    /// No kill at or after this tick (the run's last).
    pub end: u64,
}

/// What to do when an agent exits on its own with a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartPolicy {
    /// Leave its robots offline.
    Never,
    /// Start it again after a backoff that doubles each time (from 100 ms, at most 5 s), at
    /// most `max` times per agent.
    OnFailure {
        /// Restarts allowed per agent.
        max: u32,
    },
}

/// What the supervisor can do to agent processes (the launcher implements it).
pub trait Agents {
    /// Number of agent blocks.
    fn count(&self) -> usize;
    /// Whether agent `k`'s process is running.
    fn running(&mut self, k: usize) -> bool;
    /// Whether agent `k` exited with a failure (not killed by us).
    fn failed(&mut self, k: usize) -> bool;
    /// Sends `signal` to agent `k`.
    fn signal(&mut self, k: usize, signal: i32);
    /// Starts agent `k` again.
    fn respawn(&mut self, k: usize) -> anyhow::Result<()>;
}

/// The supervisor's state.
pub struct Supervisor {
    plan: Option<ChaosPlan>,
    policy: RestartPolicy,
    rng: ChaCha8Rng,
    next_kill: u64,
    /// (tick, agent): restarts due at a tick.
    due_at_tick: Vec<(u64, usize)>,
    /// (time, agent): restarts after a crash backoff.
    due_at_time: Vec<(Instant, usize)>,
    killed: Vec<bool>,
    crashes: Vec<u32>,
    /// Every action, in order.
    pub log: Vec<FaultLog>,
}

impl Supervisor {
    /// Logs one action on agent block `k` at `tick`.
    fn note(&mut self, tick: u64, action: &str, k: usize) {
        self.log.push(FaultLog {
            tick,
            action: action.into(),
            agent: k as u32,
        });
    }

    /// A supervisor for `agents` blocks.
    pub fn new(plan: Option<ChaosPlan>, policy: RestartPolicy, agents: usize) -> Supervisor {
        Supervisor {
            plan,
            policy,
            rng: ChaCha8Rng::seed_from_u64(plan.map_or(0, |p| p.seed)),
            next_kill: plan.map_or(u64::MAX, |p| p.every.max(1)),
            due_at_tick: Vec::new(),
            due_at_time: Vec::new(),
            killed: vec![false; agents],
            crashes: vec![0; agents],
            log: Vec::new(),
        }
    }

    /// Whether it injects faults (and so wants to follow the world closely).
    pub fn active(&self) -> bool {
        self.plan.is_some()
    }

    /// Kills injected so far.
    pub fn kills(&self) -> u64 {
        self.log.iter().filter(|r| r.action == "kill").count() as u64
    }

    /// Restarts done so far.
    pub fn restarts(&self) -> u64 {
        self.log.iter().filter(|r| r.action == "restart").count() as u64
    }

    /// Acts on the world having reached `tick`: kills that are due, restarts that are due,
    /// crashed agents under the restart policy.
    pub fn on_tick(&mut self, tick: u64, agents: &mut impl Agents) -> anyhow::Result<()> {
        if let Some(plan) = self.plan {
            while tick >= self.next_kill && self.next_kill < plan.end {
                let running: Vec<usize> =
                    (0..agents.count()).filter(|&k| agents.running(k)).collect();
                if let Some(&k) = running.get(self.rng.random_range(0..running.len().max(1))) {
                    agents.signal(k, plan.signal);
                    self.killed[k] = true;
                    self.note(tick, "kill", k);
                    if let Some(after) = plan.restart_after {
                        self.due_at_tick.push((tick + after, k));
                    }
                }
                self.next_kill += plan.every.max(1);
            }
        }
        let mut i = 0;
        while i < self.due_at_tick.len() {
            let (at, k) = self.due_at_tick[i];
            if tick >= at && !agents.running(k) {
                self.due_at_tick.swap_remove(i);
                self.killed[k] = false;
                agents.respawn(k)?;
                self.note(tick, "restart", k);
            } else {
                i += 1;
            }
        }
        let over = self.plan.is_some_and(|p| tick >= p.end);
        for k in (0..agents.count()).filter(|_| !over) {
            let pending = self.due_at_time.iter().any(|&(_, j)| j == k)
                || self.due_at_tick.iter().any(|&(_, j)| j == k);
            if self.killed[k] || pending || agents.running(k) || !agents.failed(k) {
                continue;
            }
            self.note(tick, "crash", k);
            if let RestartPolicy::OnFailure { max } = self.policy {
                if self.crashes[k] < max {
                    let backoff = Duration::from_millis(100 << self.crashes[k].min(6))
                        .min(Duration::from_secs(5));
                    self.crashes[k] += 1;
                    self.due_at_time.push((Instant::now() + backoff, k));
                    continue;
                }
                self.note(tick, EXHAUSTED, k);
            }
            self.killed[k] = true; // given up: not reported again
        }
        let now = Instant::now();
        let mut i = 0;
        while i < self.due_at_time.len() {
            let (at, k) = self.due_at_time[i];
            if now >= at {
                self.due_at_time.swap_remove(i);
                agents.respawn(k)?;
                self.note(tick, "restart", k);
            } else {
                i += 1;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fake agents: a running flag and a failure flag each, and a record of signals.
    struct Fake {
        running: Vec<bool>,
        failed: Vec<bool>,
        signals: Vec<(usize, i32)>,
        respawns: Vec<usize>,
    }

    impl Agents for Fake {
        fn count(&self) -> usize {
            self.running.len()
        }
        fn running(&mut self, k: usize) -> bool {
            self.running[k]
        }
        fn failed(&mut self, k: usize) -> bool {
            self.failed[k]
        }
        fn signal(&mut self, k: usize, signal: i32) {
            self.signals.push((k, signal));
            self.running[k] = false;
        }
        fn respawn(&mut self, k: usize) -> anyhow::Result<()> {
            self.respawns.push(k);
            self.running[k] = true;
            self.failed[k] = false;
            Ok(())
        }
    }

    fn fake(n: usize) -> Fake {
        Fake {
            running: vec![true; n],
            failed: vec![false; n],
            signals: Vec::new(),
            respawns: Vec::new(),
        }
    }

    fn chaos(seed: u64) -> (Vec<FaultLog>, Fake) {
        let plan = ChaosPlan {
            every: 100,
            signal: libc::SIGKILL,
            restart_after: Some(20),
            seed,
            end: 3000,
        };
        let mut s = Supervisor::new(Some(plan), RestartPolicy::Never, 20);
        let mut a = fake(20);
        for tick in (0..3000).step_by(16) {
            s.on_tick(tick, &mut a).unwrap();
        }
        (s.log, a)
    }

    #[test]
    fn kills_every_interval_and_restarts_after_the_delay() {
        let (log, a) = chaos(7);
        let kills: Vec<_> = log.iter().filter(|r| r.action == "kill").collect();
        let restarts: Vec<_> = log.iter().filter(|r| r.action == "restart").collect();
        assert_eq!(
            kills.len(),
            29,
            "one kill per 100 ticks in 0..3000 (the first at 100)"
        );
        assert_eq!(restarts.len(), 29);
        assert!(kills.iter().all(|r| r.tick >= 100 && r.tick % 100 < 16));
        for (k, r) in kills.iter().zip(&restarts) {
            assert_eq!(k.agent, r.agent);
            assert!(r.tick >= k.tick + 20 - 16, "restart {r:?} after kill {k:?}");
        }
        assert_eq!(a.signals.len(), 29);
        assert_eq!(a.respawns.len(), 29);
    }

    #[test]
    fn the_same_seed_picks_the_same_victims() {
        let victims = |seed| -> Vec<u32> { chaos(seed).0.iter().map(|r| r.agent).collect() };
        assert_eq!(victims(3), victims(3));
        assert_ne!(victims(3), victims(4));
    }

    #[test]
    fn crashed_agents_restart_on_failure_with_a_limit() {
        let mut s = Supervisor::new(None, RestartPolicy::OnFailure { max: 2 }, 2);
        let mut a = fake(2);
        for round in 0..4 {
            a.running[1] = false;
            a.failed[1] = true;
            s.on_tick(round, &mut a).unwrap();
            std::thread::sleep(Duration::from_millis(450));
            s.on_tick(round, &mut a).unwrap();
        }
        assert_eq!(a.respawns, vec![1, 1], "at most two restarts");
        assert_eq!(s.log.iter().filter(|r| r.action == "crash").count(), 3);
        let gave_up: Vec<_> = s.log.iter().filter(|r| r.action == EXHAUSTED).collect();
        assert_eq!(gave_up.len(), 1, "running out is logged once: {:?}", s.log);
        assert_eq!((gave_up[0].agent, gave_up[0].tick), (1, 2));
        let mut never = Supervisor::new(None, RestartPolicy::Never, 1);
        let mut b = fake(1);
        b.running[0] = false;
        b.failed[0] = true;
        never.on_tick(5, &mut b).unwrap();
        never.on_tick(6, &mut b).unwrap();
        assert!(b.respawns.is_empty());
        assert_eq!(
            never.log.len(),
            1,
            "a crash is logged once, and no restart ran out"
        );
    }
}

//! `spin`: the brief busy wait before a blocking one, for a lockstep that fits the cores.
//!
//! Waking a halted vCPU costs tens of microseconds, far more than a tick's work at the paper's
//! scale, so when every process of the lockstep has a core of its own, polling for the
//! answer for a few tens of microseconds before blocking skips most wake-ups. When processes
//! outnumber cores, a spinning process takes the core the one it waits for needs, and
//! spinning collapses the tick rate; then [`Spin`] never spins and the caller blocks at once.
//!
//! The decision has two parts: a static one (the lockstep's process count against the
//! cores this process may run on) and a live one (the machine's runnable tasks, from
//! `/proc/loadavg`, re-read every [`RECHECK`]), so other work on the machine turns spinning
//! off too. `SWARMLAB_SPIN=off` turns it off altogether, `SWARMLAB_SPIN=on` skips the live
//! check (the static one stays).

use std::time::{Duration, Instant};

/// Longest spin before the caller blocks.
pub const SPIN_BUDGET: Duration = Duration::from_micros(50);
/// How often the machine's runnable task count is read again.
pub const RECHECK: Duration = Duration::from_millis(100);
/// The environment variable that overrides the policy: `off`, `on` or `auto` (the default).
pub const SPIN_ENV: &str = "SWARMLAB_SPIN";

/// How spinning is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpinMode {
    /// Never spin.
    Off,
    /// Spin whenever the lockstep's processes fit the cores.
    On,
    /// As `On`, and only while the machine's runnable tasks fit the cores too.
    Auto,
}

impl SpinMode {
    /// The mode `SWARMLAB_SPIN` asks for (`auto` when unset or not understood).
    pub fn from_env() -> SpinMode {
        match std::env::var(SPIN_ENV).as_deref() {
            Ok("off") | Ok("0") => SpinMode::Off,
            Ok("on") | Ok("1") => SpinMode::On,
            _ => SpinMode::Auto,
        }
    }
}

/// Spin-then-block policy of one waiting process.
#[derive(Debug)]
pub struct Spin {
    mode: SpinMode,
    cores: usize,
    /// The lockstep's processes fit the cores.
    fits: bool,
    /// The live check's last answer.
    quiet: bool,
    next_check: Instant,
}

impl Spin {
    /// The policy of one of `processes` processes that run in lockstep (world and agents).
    pub fn new(processes: usize, mode: SpinMode) -> Spin {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Spin::with_cores(processes, mode, cores)
    }

    /// As [`Spin::new`] with the core count given.
    pub fn with_cores(processes: usize, mode: SpinMode, cores: usize) -> Spin {
        Spin {
            mode,
            cores,
            fits: processes <= cores && cores > 1,
            quiet: true,
            next_check: Instant::now(),
        }
    }

    /// Whether the next wait may spin.
    pub fn enabled(&mut self) -> bool {
        match self.mode {
            SpinMode::Off => false,
            SpinMode::On => self.fits,
            SpinMode::Auto if !self.fits => false,
            SpinMode::Auto => {
                let now = Instant::now();
                if now >= self.next_check {
                    self.next_check = now + RECHECK;
                    // The reading process counts itself among the runnable ones.
                    self.quiet = runnable_tasks().is_none_or(|n| n <= self.cores);
                }
                self.quiet
            }
        }
    }

    /// Polls `ready` for at most [`SPIN_BUDGET`] while spinning is enabled; whether it
    /// turned true. `false` means: block now.
    pub fn until(&mut self, mut ready: impl FnMut() -> bool) -> bool {
        if !self.enabled() {
            return false;
        }
        let until = Instant::now() + SPIN_BUDGET;
        loop {
            if ready() {
                return true;
            }
            if Instant::now() >= until {
                return false;
            }
            std::hint::spin_loop();
        }
    }
}

/// The machine's runnable tasks now (`/proc/loadavg`'s fourth field, before the slash);
/// `None` where there is no such file.
pub fn runnable_tasks() -> Option<usize> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    parse_runnable(&text)
}

fn parse_runnable(loadavg: &str) -> Option<usize> {
    loadavg
        .split_whitespace()
        .nth(3)?
        .split('/')
        .next()?
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_runnable_count() {
        assert_eq!(parse_runnable("2.62 2.04 1.91 3/137 13029\n"), Some(3));
        assert_eq!(parse_runnable("2.62 2.04"), None);
        assert_eq!(parse_runnable("a b c x/y z"), None);
    }

    #[test]
    fn spins_only_when_the_lockstep_fits_the_cores() {
        assert!(Spin::with_cores(2, SpinMode::On, 2).enabled());
        assert!(!Spin::with_cores(3, SpinMode::On, 2).enabled());
        assert!(!Spin::with_cores(21, SpinMode::Auto, 2).enabled());
        assert!(
            !Spin::with_cores(1, SpinMode::On, 1).enabled(),
            "one core: never"
        );
        assert!(!Spin::with_cores(2, SpinMode::Off, 8).enabled());
    }

    #[test]
    fn a_spin_ends_when_ready_or_after_the_budget() {
        let mut s = Spin::with_cores(2, SpinMode::On, 2);
        let mut polls = 0;
        assert!(s.until(|| {
            polls += 1;
            polls == 3
        }));
        assert_eq!(polls, 3);
        assert!(!s.until(|| false));
        let mut off = Spin::with_cores(2, SpinMode::Off, 2);
        let mut polled = false;
        assert!(!off.until(|| {
            polled = true;
            true
        }));
        assert!(!polled, "a disabled spin does not poll");
    }
}

//! Lining the world's per-tick trace streams (`for_each_tick_stream!`: `/robots`, then its
//! companions `/pucks` and `/events`) up into whole ticks, with no IPC: the recorder shows
//! this the headers of the samples it holds, one per stream, and does what the [`Plan`] says.
//! A companion sample older than the lead (robot) sample lost its lead sample and is dropped;
//! a tick is written once every companion is here or known lost (a newer one arrived, or the
//! world is gone); a recording that joins a running world starts at its first whole tick.
//! Sequence numbers are checked for gaps. Companions are indexed in the list's order.

pub use swarmlab_protocol::trace::COMPANIONS;

/// What the assembly needs of a sample's header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Head {
    /// The stream's sequence number.
    pub seq: u64,
    /// The tick the sample describes.
    pub tick: u64,
}

/// What to do with the samples held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// The lead sample is the world's final one: the run is over.
    Final,
    /// Wait for more samples.
    Wait,
    /// Drop the lead sample: the file starts at the first whole tick.
    SkipLead,
    /// Write the tick of the lead sample, with the companion samples whose entry is `true`
    /// (they are of that tick), and drop the samples written.
    Write {
        /// Per companion: its sample belongs to the tick.
        with: [bool; COMPANIONS],
    },
}

/// The assembly's decision for the samples held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Plan {
    /// Per companion: drop its sample first (it is older than the lead sample).
    pub drop: [bool; COMPANIONS],
    /// Then this.
    pub action: Action,
}

/// Sequence tracking of one stream.
#[derive(Debug, Default, Clone, Copy)]
struct SeqCheck {
    next: Option<u64>,
    gaps: u64,
}

impl SeqCheck {
    fn see(&mut self, seq: u64) {
        if let Some(n) = self.next {
            if seq > n {
                self.gaps += seq - n;
            }
        }
        self.next = Some(seq + 1);
    }
}

/// The assembly's state: what has been written and the sequence checks of the streams.
#[derive(Debug, Default, Clone)]
pub struct Assembler {
    lead_seq: SeqCheck,
    seqs: [SeqCheck; COMPANIONS],
    written_to: Option<u64>,
}

impl Assembler {
    /// Nothing seen yet.
    pub fn new() -> Assembler {
        Assembler::default()
    }

    /// Decides for a lead sample `lead` (`last`: it is the world's final sample) and the
    /// companion samples held beside it; `world_gone`: no more samples will come. Counts the
    /// sequence numbers of the samples the plan drops or writes.
    pub fn plan(
        &mut self,
        lead: Head,
        last: bool,
        companions: [Option<Head>; COMPANIONS],
        world_gone: bool,
    ) -> Plan {
        if last {
            return Plan {
                drop: [false; COMPANIONS],
                action: Action::Final,
            };
        }
        let mut drop = [false; COMPANIONS];
        let mut held = companions;
        for ((d, h), seq) in drop
            .iter_mut()
            .zip(held.iter_mut())
            .zip(self.seqs.iter_mut())
        {
            if let Some(stale) = h.filter(|h| h.tick < lead.tick) {
                *d = true;
                seq.see(stale.seq);
                *h = None;
            }
        }
        let ready = |h: &Option<Head>| h.is_some_and(|h| h.tick >= lead.tick) || world_gone;
        let action = if !held.iter().all(ready) {
            Action::Wait
        } else {
            let of_tick = held.map(|h| h.filter(|h| h.tick == lead.tick));
            if self.written_to.is_none() && of_tick.iter().any(Option::is_none) {
                // A subscriber that joined a running world can get its first samples of one
                // stream a few ticks before another's.
                Action::SkipLead
            } else {
                self.lead_seq.see(lead.seq);
                for (h, seq) in of_tick.iter().zip(self.seqs.iter_mut()) {
                    if let Some(h) = h {
                        seq.see(h.seq);
                    }
                }
                self.written_to = Some(lead.tick);
                Action::Write {
                    with: of_tick.map(|h| h.is_some()),
                }
            }
        };
        Plan { drop, action }
    }

    /// The last tick written, if any.
    pub fn written_to(&self) -> Option<u64> {
        self.written_to
    }

    /// Samples lost on every stream together.
    pub fn gaps(&self) -> u64 {
        self.lead_seq.gaps + self.seqs.iter().map(|s| s.gaps).sum::<u64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(seq: u64, tick: u64) -> Option<Head> {
        Some(Head { seq, tick })
    }

    fn write(pucks: bool, events: bool) -> Action {
        Action::Write {
            with: [pucks, events],
        }
    }

    #[test]
    fn a_whole_tick_is_written_with_its_companions() {
        let mut a = Assembler::new();
        let p = a.plan(h(0, 0).unwrap(), false, [h(0, 0), h(0, 0)], false);
        assert_eq!(p.action, write(true, true));
        assert_eq!(p.drop, [false, false]);
        assert_eq!(a.written_to(), Some(0));
        assert_eq!(a.gaps(), 0);
    }

    #[test]
    fn a_tick_waits_for_a_companion_not_yet_here() {
        let mut a = Assembler::new();
        assert_eq!(
            a.plan(h(0, 0).unwrap(), false, [h(0, 0), None], false)
                .action,
            Action::Wait
        );
        assert_eq!(a.written_to(), None);
    }

    #[test]
    fn the_first_tick_of_a_late_join_must_be_whole() {
        let mut a = Assembler::new();
        // Events already at tick 6: tick 5's event sample is lost to this subscriber.
        let p = a.plan(h(5, 5).unwrap(), false, [h(5, 5), h(6, 6)], false);
        assert_eq!(p.action, Action::SkipLead);
        assert_eq!(a.written_to(), None);
    }

    #[test]
    fn after_the_first_tick_a_lost_companion_is_written_without() {
        let mut a = Assembler::new();
        a.plan(h(0, 0).unwrap(), false, [h(0, 0), h(0, 0)], false);
        // The event sample of tick 1 was lost: the next one is of tick 2.
        let p = a.plan(h(1, 1).unwrap(), false, [h(1, 1), h(2, 2)], false);
        assert_eq!(p.action, write(true, false));
        let p = a.plan(h(2, 2).unwrap(), false, [h(2, 2), h(2, 2)], false);
        assert_eq!(p.action, write(true, true));
        assert_eq!(a.gaps(), 1, "event seq 1 never seen");
    }

    #[test]
    fn companions_older_than_the_robot_sample_are_dropped_and_counted() {
        let mut a = Assembler::new();
        a.plan(h(0, 0).unwrap(), false, [h(0, 0), h(0, 0)], false);
        // Robot samples of ticks 1 and 2 lost; pucks and events of tick 1 are stale.
        let p = a.plan(h(3, 3).unwrap(), false, [h(1, 1), h(1, 1)], false);
        assert_eq!(p.drop, [true, true]);
        assert_eq!(p.action, Action::Wait);
        let p = a.plan(h(3, 3).unwrap(), false, [h(3, 3), h(3, 3)], false);
        assert_eq!(p.action, write(true, true));
        // Robots 1 and 2 missing; pucks and events 2 missing.
        assert_eq!(a.gaps(), 4);
    }

    #[test]
    fn a_gone_world_flushes_what_is_left() {
        let mut a = Assembler::new();
        a.plan(h(0, 0).unwrap(), false, [h(0, 0), h(0, 0)], false);
        let p = a.plan(h(1, 1).unwrap(), false, [None, None], true);
        assert_eq!(p.action, write(false, false));
    }

    #[test]
    fn the_final_sample_ends_the_run() {
        let mut a = Assembler::new();
        let p = a.plan(h(9, 9).unwrap(), true, [None, None], false);
        assert_eq!(p.action, Action::Final);
    }
}

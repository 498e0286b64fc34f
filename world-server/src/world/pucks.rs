//! The puck population: the id index, new pucks, and the recolouring at a phase change.

use super::{Puck, World};
use crate::events::{EventSink, WorldEvent};
use crate::geometry::point_in_disc;
use rand::Rng;
use swarmlab_protocol::consts::PUCK_WALL_MARGIN;
use swarmlab_protocol::{Color, PuckId};

impl World {
    /// The slot of the puck with id `id`.
    pub(super) fn puck_slot(&self, id: u32) -> Option<usize> {
        if self.uses_grid() {
            self.puck_slots.get(id)
        } else {
            self.pucks.iter().position(|p| p.id == id)
        }
    }

    pub(super) fn new_puck(&mut self, color: Color) -> Puck {
        let pos = point_in_disc(
            self.config.arena_radius - PUCK_WALL_MARGIN,
            self.rng.random(),
            self.rng.random(),
        );
        let id = self.next_puck_id;
        self.next_puck_id = self.next_puck_id.wrapping_add(1);
        Puck { id, pos, color }
    }

    /// Brings the puck population to the red share of a new phase at once: the fewest pucks
    /// change colour, chosen at random; each recoloured puck keeps its place and gets a new
    /// id (it is a new puck).
    pub(super) fn rebalance(&mut self, red_share: f64, events: &mut impl EventSink) -> u32 {
        let target = red_count(self.config.pucks, red_share);
        let red = self.pucks.iter().filter(|p| p.color == Color::Red).count() as u32;
        let (from, to, n) = if red > target {
            (Color::Red, Color::Green, red - target)
        } else {
            (Color::Green, Color::Red, target - red)
        };
        let mut candidates: Vec<usize> = (0..self.pucks.len())
            .filter(|&k| self.pucks[k].color == from)
            .collect();
        for chosen in 0..n as usize {
            let pick = self.rng.random_range(chosen..candidates.len());
            candidates.swap(chosen, pick);
            let slot = candidates[chosen];
            let puck = &mut self.pucks[slot];
            let old = puck.id;
            puck.color = to;
            puck.id = self.next_puck_id;
            self.next_puck_id = self.next_puck_id.wrapping_add(1);
            self.puck_slots.remove(old);
            self.puck_slots.insert(puck.id, slot);
            self.pucks_changed = true;
            events.event(WorldEvent::PuckRecolored {
                tick: self.tick,
                old: PuckId(old),
                new: PuckId(puck.id),
                color: to,
                pos: puck.pos,
            });
        }
        n
    }
}

/// Number of red pucks for a red share: `round(share × pucks)`.
pub fn red_count(pucks: u32, red_share: f64) -> u32 {
    ((red_share * pucks as f64).round() as u32).min(pucks)
}

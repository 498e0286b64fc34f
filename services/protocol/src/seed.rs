//! `seed`: one seed drives everything. Each consumer gets its own ChaCha stream derived from
//! the seed, so the world's draws never depend on how many robots or agents there are, and a
//! robot's draws never depend on which process drives it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator used everywhere in the simulation.
pub type SimRng = ChaCha8Rng;

const WORLD_STREAM: u64 = 0;
const ROBOT_STREAM_BASE: u64 = 1 << 32;

/// The world's stream: placement of robots and pucks, replacements, schedule changes.
pub fn world_stream(seed: u64) -> SimRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(WORLD_STREAM);
    rng
}

/// Robot `id`'s stream: its thresholds, its avoidance noise, its wandering, its model's draws.
pub fn robot_stream(seed: u64, id: u32) -> SimRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(ROBOT_STREAM_BASE + id as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = robot_stream(1, 3).random();
        let b: u64 = robot_stream(1, 3).random();
        let c: u64 = robot_stream(1, 4).random();
        let w: u64 = world_stream(1).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, w);
        assert_ne!(w, world_stream(2).random::<u64>());
    }
}

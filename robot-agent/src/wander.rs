//! Wandering: the random walk a robot does when it neither avoids nor sees a puck of its
//! colour — full speed ahead after a small Gaussian turn.

use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;
use swarmlab_protocol::consts::MAX_SPEED;
use swarmlab_protocol::seed::SimRng;

/// Standard deviation of a wandering turn: 15°, in radians.
pub const WANDER_TURN_SD: f64 = PI / 12.0;
/// Wandering speed: the robot's top speed, metres per tick.
pub const WANDER_SPEED: f64 = MAX_SPEED;

/// This tick's wandering turn: one Normal(0, 15°) draw from `rng`. Not normalised; the
/// controller wraps every turn into [−π, π].
pub fn turn(rng: &mut SimRng) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    WANDER_TURN_SD * z
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmlab_protocol::seed::robot_stream;

    #[test]
    fn turn_is_one_scaled_normal_draw() {
        let mut rng = robot_stream(4, 1);
        let mut replay = robot_stream(4, 1);
        let got = turn(&mut rng);
        let z: f64 = replay.sample(StandardNormal);
        assert_eq!(got.to_bits(), ((PI / 12.0) * z).to_bits());
        assert_eq!(rng.random::<u64>(), replay.random::<u64>());
    }

    #[test]
    fn turns_have_fifteen_degree_spread() {
        let mut rng = robot_stream(2, 0);
        let n = 20_000;
        let sq: f64 = (0..n).map(|_| turn(&mut rng).powi(2)).sum();
        let sd = (sq / n as f64).sqrt();
        assert!((sd - 0.261_799_4).abs() < 0.008, "sd {sd}");
        assert_eq!(WANDER_SPEED, 0.25);
    }
}

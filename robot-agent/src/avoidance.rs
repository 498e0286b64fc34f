//! Obstacle avoidance: which side the IR sensors see an obstacle on, and the noisy turn away
//! from it (45° away from one side, 180° when both sides are blocked).

use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::{FRAC_PI_4, PI};
use swarmlab_protocol::seed::SimRng;
use swarmlab_protocol::RobotFrame;

/// Sensors on the robot's right half (sensor 0 is the rightmost).
pub const RIGHT_SENSORS: std::ops::RangeInclusive<usize> = 0..=3;
/// Sensors on the robot's left half (sensor 7 is the leftmost).
pub const LEFT_SENSORS: std::ops::RangeInclusive<usize> = 4..=7;
/// Standard deviation of the Gaussian noise added to every avoiding turn: 10°, in radians.
pub const AVOID_NOISE_SD: f64 = PI / 18.0;

/// Where the IR sensors see obstacles this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// Only the left sensors (4..=7) see something: turn right.
    Left,
    /// Only the right sensors (0..=3) see something: turn left.
    Right,
    /// Both halves see something: turn round.
    Both,
}

impl Obstacle {
    /// The turn before noise, radians, positive to the left: −45°, +45° or 180°.
    pub fn base_turn(self) -> f64 {
        match self {
            Obstacle::Left => -FRAC_PI_4,
            Obstacle::Right => FRAC_PI_4,
            Obstacle::Both => PI,
        }
    }
}

/// The obstacle the frame's IR sensors report, if any (a hit is a finite reading).
pub fn sense(frame: &RobotFrame) -> Option<Obstacle> {
    let right = RIGHT_SENSORS.into_iter().any(|k| frame.ir_hit(k));
    let left = LEFT_SENSORS.into_iter().any(|k| frame.ir_hit(k));
    match (left, right) {
        (true, true) => Some(Obstacle::Both),
        (true, false) => Some(Obstacle::Left),
        (false, true) => Some(Obstacle::Right),
        (false, false) => None,
    }
}

/// The avoiding turn for `obstacle`: its base turn plus one Normal(0, 10°) draw from `rng`.
/// Not normalised; the controller wraps every turn into [−π, π].
pub fn turn(obstacle: Obstacle, rng: &mut SimRng) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    obstacle.base_turn() + AVOID_NOISE_SD * z
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmlab_protocol::seed::robot_stream;

    fn frame_hitting(sensors: &[usize]) -> RobotFrame {
        let mut f = RobotFrame {
            ir: [f32::INFINITY; 8],
            ..Default::default()
        };
        for &k in sensors {
            f.ir[k] = 0.3;
        }
        f
    }

    #[test]
    fn sides_are_read_from_the_right_sensors() {
        assert_eq!(sense(&frame_hitting(&[])), None);
        assert_eq!(sense(&frame_hitting(&[0])), Some(Obstacle::Right));
        assert_eq!(sense(&frame_hitting(&[3])), Some(Obstacle::Right));
        assert_eq!(sense(&frame_hitting(&[4])), Some(Obstacle::Left));
        assert_eq!(sense(&frame_hitting(&[7, 5])), Some(Obstacle::Left));
        assert_eq!(sense(&frame_hitting(&[3, 4])), Some(Obstacle::Both));
        assert_eq!(sense(&frame_hitting(&[0, 7])), Some(Obstacle::Both));
    }

    #[test]
    fn nan_reading_is_not_a_hit() {
        let mut f = frame_hitting(&[]);
        f.ir[2] = f32::NAN;
        assert_eq!(sense(&f), None);
    }

    #[test]
    fn turn_is_base_plus_one_scaled_normal_draw() {
        let mut rng = robot_stream(9, 2);
        let mut replay = robot_stream(9, 2);
        let got = turn(Obstacle::Left, &mut rng);
        let z: f64 = replay.sample(StandardNormal);
        assert_eq!(got.to_bits(), (-FRAC_PI_4 + (PI / 18.0) * z).to_bits());
        // Exactly one draw was taken: the streams are still in step.
        assert_eq!(rng.random::<u64>(), replay.random::<u64>());
    }

    #[test]
    fn turn_noise_has_ten_degree_spread() {
        let mut rng = robot_stream(1, 0);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let e = turn(Obstacle::Right, &mut rng) - FRAC_PI_4;
            sum += e;
            sq += e * e;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((sd - 0.174_532_9).abs() < 0.005, "sd {sd}");
    }
}

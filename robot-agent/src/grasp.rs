//! Grasping and approaching: picking the closest visible puck of the robot's colour, grasping
//! it when within reach, heading for it otherwise.

use swarmlab_protocol::consts::{GRASP_DISTANCE, MAX_SPEED};
use swarmlab_protocol::{Color, PuckId, PuckSighting};

/// How far short of a puck's centre the approach aims, in metres: the speed is the distance
/// minus this, so the robot stops inside grasp range instead of driving over the puck.
pub const APPROACH_STANDOFF: f64 = 0.25;

/// What to do about the closest puck of the robot's colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reach {
    /// The puck is closer than [`GRASP_DISTANCE`]: grasp it, standing still.
    Grasp {
        /// The puck's id.
        puck: u32,
    },
    /// The puck is farther: turn to its bearing and drive towards it.
    Approach {
        /// The puck's bearing, radians, positive to the left.
        turn: f64,
        /// Travel this tick, metres, in [0, MAX_SPEED].
        speed: f64,
    },
}

/// Whether a sighting can be acted on: a real id, a finite non-negative distance and a
/// finite bearing. Anything else is bad input and is ignored.
fn usable(p: &PuckSighting) -> bool {
    p.id != PuckId::NONE && p.distance.is_finite() && p.distance >= 0.0 && p.bearing.is_finite()
}

/// The closest usable sighting of colour `color`; on equal distances the earlier one.
pub fn closest_of(pucks: &[PuckSighting], color: Color) -> Option<&PuckSighting> {
    let wire = color.to_wire();
    let mut best: Option<&PuckSighting> = None;
    for p in pucks.iter().filter(|p| p.color == wire && usable(p)) {
        if best.is_none_or(|b| p.distance < b.distance) {
            best = Some(p);
        }
    }
    best
}

/// Approach speed for a puck `distance` metres away: `clamp(distance − 0.25, 0, MAX_SPEED)`.
pub fn approach_speed(distance: f64) -> f64 {
    (distance - APPROACH_STANDOFF).clamp(0.0, MAX_SPEED)
}

/// Grasp or approach the closest puck of `color`, or `None` when none is in view.
pub fn plan(pucks: &[PuckSighting], color: Color) -> Option<Reach> {
    let p = closest_of(pucks, color)?;
    let distance = p.distance as f64;
    Some(if distance < GRASP_DISTANCE {
        Reach::Grasp { puck: p.id }
    } else {
        Reach::Approach {
            turn: p.bearing as f64,
            speed: approach_speed(distance),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn puck(id: u32, distance: f32, bearing: f32, color: Color) -> PuckSighting {
        PuckSighting {
            id,
            distance,
            bearing,
            color: color.to_wire(),
            pad: [0; 3],
        }
    }

    #[test]
    fn picks_the_closest_of_the_colour() {
        let pucks = [
            puck(1, 0.4, 0.1, Color::Green),
            puck(2, 1.5, -0.2, Color::Red),
            puck(3, 1.0, 0.3, Color::Red),
        ];
        assert_eq!(closest_of(&pucks, Color::Red).map(|p| p.id), Some(3));
        assert_eq!(closest_of(&pucks, Color::Green).map(|p| p.id), Some(1));
        assert_eq!(closest_of(&pucks[1..], Color::Green), None);
    }

    #[test]
    fn grasps_under_half_a_metre_only() {
        let near = [puck(7, 0.49, 0.2, Color::Red)];
        assert_eq!(plan(&near, Color::Red), Some(Reach::Grasp { puck: 7 }));
        let edge = [puck(8, 0.5, 0.2, Color::Red)];
        // 0.5 is not < 0.5: approach, speed 0.5 − 0.25 = 0.25.
        assert_eq!(
            plan(&edge, Color::Red),
            Some(Reach::Approach {
                turn: 0.2f32 as f64,
                speed: 0.25
            })
        );
        assert_eq!(plan(&near, Color::Green), None);
    }

    #[test]
    fn approach_speed_is_clamped_distance_minus_standoff() {
        assert!((approach_speed(0.3) - 0.05).abs() < 1e-12);
        assert!((approach_speed(0.45) - 0.2).abs() < 1e-12);
        assert_eq!(approach_speed(0.1), 0.0);
        assert_eq!(approach_speed(0.5), 0.25);
        assert_eq!(approach_speed(3.0), 0.25);
    }

    #[test]
    fn bad_sightings_are_ignored() {
        let pucks = [
            puck(1, f32::NAN, 0.0, Color::Red),
            puck(2, 0.2, f32::INFINITY, Color::Red),
            puck(PuckId::NONE, 0.2, 0.0, Color::Red),
            puck(4, -1.0, 0.0, Color::Red),
            puck(5, 2.0, -0.5, Color::Red),
        ];
        assert_eq!(closest_of(&pucks, Color::Red).map(|p| p.id), Some(5));
        let mut odd = puck(6, 0.1, 0.0, Color::Red);
        odd.color = 9;
        assert_eq!(closest_of(&[odd], Color::Red), None);
    }
}

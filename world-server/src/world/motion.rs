//! Motion with collisions: a robot turns on the spot, then travels along its heading as far
//! as the wall and the other robots allow.

use super::{RobotEntry, World};
use crate::geometry::{travel_to_disc, travel_to_wall, unit, wrap_angle};
use crate::grid::Aabb;
use std::f64::consts::PI;
use swarmlab_protocol::consts::{MAX_SPEED, ROBOT_RADIUS};

/// Travel is cut this much short of a contact, so rounding never makes discs overlap.
const CONTACT_SLACK: f64 = 1e-9;
/// How far a robot may have moved since the robot grid was built (within a step), plus a
/// margin for rounding: collision queries grow their box by this much.
const MOVE_MARGIN: f64 = MAX_SPEED + 1e-3;

impl World {
    /// Turns on the spot, then travels along the new heading as far as the wall and the
    /// other robots (at their positions so far this step) allow.
    pub(super) fn move_robot(&mut self, i: usize, turn: f64, speed: f64) {
        let heading = fast_wrap(self.robots[i].heading + turn);
        self.robots[i].heading = heading;
        if speed == 0.0 {
            return;
        }
        let u = unit(heading);
        self.facing[i] = (heading, u);
        let dir = if speed > 0.0 { u } else { -u };
        let want = speed.abs();
        let p = self.robots[i].pos;
        let wall = self.config.arena_radius - ROBOT_RADIUS;
        let mut allowed = want.min(travel_to_wall(&p, &dir, wall));
        let contact = 2.0 * ROBOT_RADIUS;
        let reach = want + contact;
        let robots = &self.robots;
        let mut limit = |j: usize| {
            let other = &robots[j];
            if j == i || (other.pos - p).norm_squared() > reach * reach {
                return;
            }
            allowed = allowed.min(travel_to_disc(&p, &dir, &other.pos, contact));
        };
        if self.uses_grid() {
            // The grid holds positions from the start of the step; robots moved since by at
            // most MAX_SPEED, so the grown box still holds every robot within `reach` now.
            let near = Aabb::around(&p, reach + MOVE_MARGIN);
            self.robot_grid
                .for_each_in(&near, |e: &RobotEntry| limit(e.id as usize));
        } else {
            (0..robots.len()).for_each(limit);
        }
        let travel = (allowed - CONTACT_SLACK).max(0.0);
        let robot = &mut self.robots[i];
        robot.pos += dir * travel;
        robot.odometry += travel;
    }
}

/// [`wrap_angle`], bit for bit, without its `%` for an angle already within (−2π, 2π)
/// (there `a % 2π` is `a` exactly): a heading plus a turn, or an atan2 less a heading.
#[inline]
pub(crate) fn fast_wrap(a: f64) -> f64 {
    if a.abs() < 2.0 * PI {
        if a <= -PI {
            a + 2.0 * PI
        } else if a > PI {
            a - 2.0 * PI
        } else {
            a
        }
    } else {
        wrap_angle(a)
    }
}

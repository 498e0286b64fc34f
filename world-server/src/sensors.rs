//! Sensors: what one robot's camera, IR ring and odometry report, computed from the state at
//! the start of a tick and written field by field into the frame (which lives in shared
//! memory on the IPC path).

use crate::geometry::{bearing, ray_to_circle, unit, Vec2};
use crate::world::World;
use services::consts::{ir_bearing, CAMERA_FOV, CAMERA_RANGE, IR_RANGE, IR_SENSORS, ROBOT_RADIUS};
use services::{PuckSighting, RobotFrame, RobotSighting};
use std::f64::consts::PI;

/// Half the angle one IR sensor covers (its sector of the front 180°).
const IR_HALF_SECTOR: f64 = PI / (2.0 * IR_SENSORS as f64);

impl World {
    /// Writes robot `id`'s sensor frame for the current tick into `out`, and remembers
    /// whether its IR ring saw an obstacle (a grasp is refused while avoiding).
    ///
    /// - Camera: pucks and robots whose centres are within 5 m and 30° of the heading,
    ///   closest first (ties by id), at most `CAMERA_MAX_*` of each; no occlusion.
    /// - IR: sensor k covers the 22.5° sector around `ir_bearing(k)`; it reads the distance
    ///   from the rim to the wall along its centre ray, or to the rim of a robot whose disc
    ///   overlaps the sector, whichever is nearer, if within 1 m; otherwise infinity.
    pub fn sense(&mut self, id: u32, out: &mut RobotFrame) {
        let i = id as usize;
        let (p, heading) = {
            let r = &self.robots()[i];
            (r.pos, r.heading)
        };
        out.tick = self.tick();
        out.robot = id;
        out.color = self.robots()[i].color.to_wire();
        out.odometry = self.robots()[i].odometry;

        // Camera: pucks.
        let mut n = 0usize;
        for puck in self.pucks() {
            let d2 = (puck.pos - p).norm_squared();
            if d2 > CAMERA_RANGE * CAMERA_RANGE {
                continue;
            }
            let b = bearing(&p, heading, &puck.pos);
            if b.abs() > CAMERA_FOV / 2.0 {
                continue;
            }
            let s = PuckSighting {
                id: puck.id,
                distance: d2.sqrt() as f32,
                bearing: b as f32,
                color: puck.color.to_wire(),
                pad: [0; 3],
            };
            n = insert_closest(&mut out.pucks, n, s, |a| (a.distance, a.id));
        }
        out.n_pucks = n as u8;
        out.pucks[n..].fill(PuckSighting::default());

        // Camera: robots. IR: robots.
        out.ir = [f32::INFINITY; IR_SENSORS];
        let mut n = 0usize;
        for (j, other) in self.robots().iter().enumerate() {
            if j == i {
                continue;
            }
            let v = other.pos - p;
            let d2 = v.norm_squared();
            let ir_reach = IR_RANGE + 2.0 * ROBOT_RADIUS;
            if d2 > CAMERA_RANGE * CAMERA_RANGE && d2 > ir_reach * ir_reach {
                continue;
            }
            let d = d2.sqrt();
            let b = bearing(&p, heading, &other.pos);
            if d <= CAMERA_RANGE && b.abs() <= CAMERA_FOV / 2.0 {
                let s = RobotSighting {
                    id: j as u32,
                    distance: d as f32,
                    bearing: b as f32,
                    color: other.color.to_wire(),
                    pad: [0; 3],
                };
                n = insert_closest(&mut out.robots, n, s, |a| (a.distance, a.id));
            }
            let gap = d - 2.0 * ROBOT_RADIUS;
            if gap <= IR_RANGE {
                let half = (ROBOT_RADIUS / d.max(ROBOT_RADIUS)).asin();
                for (k, reading) in out.ir.iter_mut().enumerate() {
                    let c = ir_bearing(k);
                    if b + half >= c - IR_HALF_SECTOR && b - half <= c + IR_HALF_SECTOR {
                        *reading = reading.min(gap.max(0.0) as f32);
                    }
                }
            }
        }
        out.n_robots = n as u8;
        out.robots[n..].fill(RobotSighting::default());

        // IR: the wall.
        let radius = self.config().arena_radius;
        for (k, reading) in out.ir.iter_mut().enumerate() {
            let u: Vec2 = unit(heading + ir_bearing(k));
            let gap = ray_to_circle(&p, &u, radius) - ROBOT_RADIUS;
            if gap <= IR_RANGE {
                *reading = reading.min(gap.max(0.0) as f32);
            }
        }
        let blocked = out.ir.iter().any(|r| r.is_finite());
        out.blocked = blocked as u8;
        self.robots_mut()[i].blocked = blocked;
    }
}

/// Inserts `s` into the first `n` entries of `list`, kept sorted by `key`; drops the
/// farthest when full. Returns the new count.
fn insert_closest<T: Copy, K: PartialOrd>(
    list: &mut [T],
    n: usize,
    s: T,
    key: impl Fn(&T) -> K,
) -> usize {
    let cap = list.len();
    let k = key(&s);
    let mut at = n;
    while at > 0 && key(&list[at - 1]) > k {
        at -= 1;
    }
    if at >= cap {
        return n;
    }
    let end = n.min(cap - 1);
    list.copy_within(at..end, at + 1);
    list[at] = s;
    (n + 1).min(cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_closest_in_order() {
        let mut list = [0u32; 3];
        let mut n = 0;
        for v in [5, 1, 4, 2, 3, 0] {
            n = insert_closest(&mut list, n, v, |a| *a);
        }
        assert_eq!(n, 3);
        assert_eq!(list, [0, 1, 2]);
    }
}

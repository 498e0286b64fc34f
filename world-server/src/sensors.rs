//! Sensors: what one robot's camera, IR ring and odometry report, computed from the state at
//! the start of a tick and written field by field into the frame (which lives in shared
//! memory on the IPC path).

use crate::geometry::{bearing, ray_to_circle, unit, Vec2};
use crate::grid::Aabb;
use crate::world::{fast_wrap, World, QUERY_MARGIN};
use std::f64::consts::PI;
use std::sync::LazyLock;
use swarmlab_protocol::consts::{
    ir_bearing, CAMERA_FOV, CAMERA_RANGE, IR_RANGE, IR_SENSORS, ROBOT_RADIUS,
};
use swarmlab_protocol::{PuckSighting, RobotFrame, RobotSighting};

/// Half the angle one IR sensor covers (its sector of the front 180°).
const IR_HALF_SECTOR: f64 = PI / (2.0 * IR_SENSORS as f64);

/// Half the camera's field of view.
const HALF_FOV: f64 = CAMERA_FOV / 2.0;
/// The cone test before the exact one: a target whose direction makes more than this angle
/// with the heading is out of view (the exact bound is `HALF_FOV`; the margin is far above
/// any rounding of either test).
const CONE_PREFILTER: f64 = HALF_FOV + 0.01;
/// Centre distance within which another robot can show on the IR ring.
const IR_REACH: f64 = IR_RANGE + 2.0 * ROBOT_RADIUS;
const _: () = assert!(
    IR_REACH < CAMERA_RANGE,
    "the IR ring reaches less far than the camera"
);

impl World {
    /// Writes robot `id`'s sensor frame for the current tick into `out`, and remembers
    /// whether its IR ring saw an obstacle (a grasp is refused while avoiding).
    ///
    /// - Camera: pucks and robots whose centres are within 5 m and 30° of the heading,
    ///   closest first (ties by id), at most `CAMERA_MAX_*` of each; no occlusion.
    /// - IR: sensor k covers the 22.5° sector around `ir_bearing(k)`; it reads the distance
    ///   from the rim to the wall along its centre ray, or to the rim of a robot whose disc
    ///   overlaps the sector, whichever is nearer, if within 1 m; otherwise infinity.
    ///
    /// Only the grid cells around the camera's cone and the IR ring are searched; every
    /// candidate then passes the same tests, in the same arithmetic, as in
    /// [`World::sense_brute`], and the closest-first lists do not depend on the order
    /// candidates arrive in (keys `(distance, id)` are unique), so the frames are identical.
    pub fn sense(&mut self, id: u32, out: &mut RobotFrame) {
        if !self.uses_grid() {
            return self.sense_brute(id, out);
        }
        let i = id as usize;
        let (p, heading, color, odometry) = {
            let r = &self.robots()[i];
            (r.pos, r.heading, r.color, r.odometry)
        };
        out.tick = self.tick();
        out.robot = id;
        out.color = color.to_wire();
        out.odometry = odometry;

        let h = self.facing(i);
        let cos2 = CONE_PREFILTER.cos().powi(2);
        // Could the direction v (at squared distance d2) be within the camera's half angle?
        let maybe_in_cone = |v: &Vec2, d2: f64| {
            let dot = v.dot(&h);
            dot >= 0.0 && dot * dot >= d2 * cos2
        };
        let margin = QUERY_MARGIN * (1.0 + self.config().arena_radius);
        let cone = Aabb::of_sector(
            &p,
            &h,
            (CONE_PREFILTER.cos(), CONE_PREFILTER.sin()),
            CAMERA_RANGE,
        )
        .grown(margin);

        // Camera: pucks.
        let mut n = 0usize;
        self.puck_grid().for_each_in(&cone, |puck| {
            let v = puck.pos - p;
            let d2 = v.norm_squared();
            if d2 > CAMERA_RANGE * CAMERA_RANGE || !maybe_in_cone(&v, d2) {
                return;
            }
            let b = fast_bearing(&p, heading, &puck.pos);
            if b.abs() > HALF_FOV {
                return;
            }
            let s = PuckSighting {
                id: puck.id,
                distance: d2.sqrt() as f32,
                bearing: b as f32,
                color: puck.color.to_wire(),
                pad: [0; 3],
            };
            n = insert_closest(&mut out.pucks, n, s, |a| (a.distance, a.id));
        });
        out.n_pucks = n as u8;
        out.pucks[n..].fill(PuckSighting::default());

        // Camera: robots. IR: robots.
        out.ir = [f32::INFINITY; IR_SENSORS];
        let mut n = 0usize;
        let near = cone.union(&Aabb::around(&p, IR_REACH + margin));
        self.robot_grid().for_each_in(&near, |other| {
            if other.id == id {
                return;
            }
            let v = other.pos - p;
            let d2 = v.norm_squared();
            // As `d2 > CAMERA_RANGE² && d2 > IR_REACH²` in the reference (IR_REACH is shorter).
            if d2 > CAMERA_RANGE * CAMERA_RANGE {
                return;
            }
            let d = d2.sqrt();
            let gap = d - 2.0 * ROBOT_RADIUS;
            let on_ir = gap <= IR_RANGE;
            let maybe_seen = d <= CAMERA_RANGE && maybe_in_cone(&v, d2);
            if !(on_ir || maybe_seen) {
                return;
            }
            let b = fast_bearing(&p, heading, &other.pos);
            if d <= CAMERA_RANGE && b.abs() <= HALF_FOV {
                let s = RobotSighting {
                    id: other.id,
                    distance: d as f32,
                    bearing: b as f32,
                    color: other.color.to_wire(),
                    pad: [0; 3],
                };
                n = insert_closest(&mut out.robots, n, s, |a| (a.distance, a.id));
            }
            if on_ir {
                ir_robot(&mut out.ir, b, d, gap);
            }
        });
        out.n_robots = n as u8;
        out.robots[n..].fill(RobotSighting::default());

        // IR: the wall, unless it is out of reach of every ray (the ray's length to the wall
        // is at least the radius less |p|).
        let radius = self.config().arena_radius;
        let wall_free = radius - ROBOT_RADIUS - IR_RANGE - margin - 1e-3;
        if wall_free <= 0.0 || p.norm_squared() >= wall_free * wall_free {
            ir_wall_near(&mut out.ir, &p, &h, heading, radius, margin);
        }
        let blocked = out.ir.iter().any(|r| r.is_finite());
        out.blocked = blocked as u8;
        self.set_blocked(i, blocked);
    }

    /// Every robot's frame for the current tick, `out[i]` for robot `i`: the same frames as
    /// [`World::sense`] robot by robot, computed in grid order (robots that are near each
    /// other one after the other), which keeps the cells they share in cache.
    pub fn sense_all(&mut self, out: &mut [RobotFrame]) {
        self.sense_range(0..out.len() as u32, out);
    }

    /// The frames of robots `ids` (a block), `out[k]` for robot `ids.start + k`, in grid
    /// order like [`World::sense_all`].
    pub fn sense_range(&mut self, ids: std::ops::Range<u32>, out: &mut [RobotFrame]) {
        assert_eq!(out.len(), ids.len(), "one frame per robot of the block");
        assert!(
            ids.end as usize <= self.robots().len(),
            "robots {ids:?} exist"
        );
        if !self.uses_grid() {
            for (k, f) in out.iter_mut().enumerate() {
                self.sense_brute(ids.start + k as u32, f);
            }
            return;
        }
        let mut order = std::mem::take(&mut self.sense_order);
        order.clear();
        order.extend(
            self.robot_grid()
                .entries()
                .iter()
                .map(|e| e.id)
                .filter(|id| ids.contains(id)),
        );
        for &id in &order {
            self.sense(id, &mut out[(id - ids.start) as usize]);
        }
        self.sense_order = order;
    }

    /// [`World::sense`] by scanning every puck and robot: the reference the grid search is
    /// tested against (and what `sense` does when puck ids are not unique).
    pub fn sense_brute(&mut self, id: u32, out: &mut RobotFrame) {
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
                ir_robot(&mut out.ir, b, d, gap);
            }
        }
        out.n_robots = n as u8;
        out.robots[n..].fill(RobotSighting::default());

        // IR: the wall.
        ir_wall(&mut out.ir, &p, heading, self.config().arena_radius);
        let blocked = out.ir.iter().any(|r| r.is_finite());
        out.blocked = blocked as u8;
        self.set_blocked(i, blocked);
    }
}

/// Lowers the IR readings of the sensors whose sector the disc of a robot at bearing `b`,
/// centre distance `d` and rim gap `gap` overlaps.
#[inline]
fn ir_robot(ir: &mut [f32; IR_SENSORS], b: f64, d: f64, gap: f64) {
    let half = (ROBOT_RADIUS / d.max(ROBOT_RADIUS)).asin();
    for (k, reading) in ir.iter_mut().enumerate() {
        let c = ir_bearing(k);
        if b + half >= c - IR_HALF_SECTOR && b - half <= c + IR_HALF_SECTOR {
            *reading = reading.min(gap.max(0.0) as f32);
        }
    }
}

/// Unit directions of the IR sensors relative to the heading, `(cos, sin)`.
static IR_DIRECTIONS: LazyLock<[(f64, f64); IR_SENSORS]> =
    LazyLock::new(|| std::array::from_fn(|k| (ir_bearing(k).cos(), ir_bearing(k).sin())));

/// [`ir_wall`] that first measures each ray along a direction rotated from `h` (off from
/// the exact one by rounding only) and skips the rays that end farther than range by more
/// than `margin`, far above that rounding; the others are computed exactly as in `ir_wall`.
#[inline]
fn ir_wall_near(
    ir: &mut [f32; IR_SENSORS],
    p: &Vec2,
    h: &Vec2,
    heading: f64,
    radius: f64,
    margin: f64,
) {
    for (k, reading) in ir.iter_mut().enumerate() {
        let (c, s) = IR_DIRECTIONS[k];
        let approx = Vec2::new(h.x * c - h.y * s, h.y * c + h.x * s);
        if ray_to_circle(p, &approx, radius) - ROBOT_RADIUS > IR_RANGE + margin {
            continue;
        }
        let u: Vec2 = unit(heading + ir_bearing(k));
        let gap = ray_to_circle(p, &u, radius) - ROBOT_RADIUS;
        if gap <= IR_RANGE {
            *reading = reading.min(gap.max(0.0) as f32);
        }
    }
}

/// [`crate::geometry::bearing`], bit for bit, through [`fast_wrap`].
#[inline]
fn fast_bearing(from: &Vec2, heading: f64, target: &Vec2) -> f64 {
    let v = target - from;
    fast_wrap(v.y.atan2(v.x) - heading)
}

/// Lowers the IR readings whose centre ray meets the wall within range.
#[inline]
fn ir_wall(ir: &mut [f32; IR_SENSORS], p: &Vec2, heading: f64, radius: f64) {
    for (k, reading) in ir.iter_mut().enumerate() {
        let u: Vec2 = unit(heading + ir_bearing(k));
        let gap = ray_to_circle(p, &u, radius) - ROBOT_RADIUS;
        if gap <= IR_RANGE {
            *reading = reading.min(gap.max(0.0) as f32);
        }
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
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_fast_wrap_is_the_wrap() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let check = |a: f64| {
            let want = crate::geometry::wrap_angle(a);
            assert_eq!(fast_wrap(a).to_bits(), want.to_bits(), "{a}");
        };
        for _ in 0..100_000 {
            check(rng.random_range(-7.0..7.0));
        }
        let tau = 2.0 * PI;
        for a in [
            PI,
            -PI,
            tau,
            -tau,
            0.0,
            -0.0,
            3.0 * PI,
            -3.0 * PI,
            1e300,
            f64::INFINITY,
        ] {
            for b in [a, a.next_up(), a.next_down()] {
                check(b);
            }
        }
    }

    #[test]
    fn the_fast_bearing_is_the_bearing() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let o = Vec2::new(0.5, -0.25);
        let check = |t: Vec2, h: f64| {
            assert_eq!(
                fast_bearing(&o, h, &t).to_bits(),
                bearing(&o, h, &t).to_bits(),
                "{t:?} {h}"
            );
        };
        for _ in 0..100_000 {
            let t = Vec2::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
            check(t, rng.random_range(-PI..=PI));
        }
        for h in [PI, -PI, 0.0, -0.0, PI / 2.0, 3.0 * PI, f64::NAN] {
            for t in [
                o,
                Vec2::new(-1.0, -0.25),
                Vec2::new(-1.0, -0.2500001),
                Vec2::new(0.5, 3.0),
            ] {
                check(t, h);
            }
        }
    }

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

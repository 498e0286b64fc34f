//! Plane geometry of the arena: angles, the circular wall, and sweeping a moving disc
//! against the wall and other discs.

use nalgebra::Vector2;
use std::f64::consts::PI;

/// A point or direction in the arena plane, metres.
pub type Vec2 = Vector2<f64>;

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a <= -PI {
        a += 2.0 * PI;
    } else if a > PI {
        a -= 2.0 * PI;
    }
    a
}

/// The unit vector at angle `a`.
pub fn unit(a: f64) -> Vec2 {
    Vec2::new(a.cos(), a.sin())
}

/// Bearing of `target` seen from `from` with heading `heading`, in (−π, π], positive left.
pub fn bearing(from: &Vec2, heading: f64, target: &Vec2) -> f64 {
    let v = target - from;
    wrap_angle(v.y.atan2(v.x) - heading)
}

/// Distance from `p` (inside a circle of radius `radius` centred at the origin) along unit
/// direction `u` to the circle. Zero if `p` is on or outside it.
pub fn ray_to_circle(p: &Vec2, u: &Vec2, radius: f64) -> f64 {
    let pu = p.dot(u);
    let c = p.norm_squared() - radius * radius;
    if c >= 0.0 {
        return 0.0;
    }
    -pu + (pu * pu - c).sqrt()
}

/// How far a disc whose centre is at `p` may travel along unit direction `d` before its
/// centre would leave the circle of radius `wall` (the arena radius less the disc's).
pub fn travel_to_wall(p: &Vec2, d: &Vec2, wall: f64) -> f64 {
    ray_to_circle(p, d, wall)
}

/// How far a disc centred at `p` may travel along unit direction `d` before it touches a
/// static disc centred at `c`, when contact happens at centre distance `contact`.
/// `f64::INFINITY` when it never touches; 0 when already touching and moving closer.
pub fn travel_to_disc(p: &Vec2, d: &Vec2, c: &Vec2, contact: f64) -> f64 {
    let m = p - c;
    let md = m.dot(d);
    if md >= 0.0 {
        return f64::INFINITY; // moving away or sideways
    }
    let k = m.norm_squared() - contact * contact;
    if k <= 0.0 {
        return 0.0; // already in contact and closing in
    }
    let disc = md * md - k;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    (-md - disc.sqrt()).max(0.0)
}

/// A uniform random point in the disc of radius `radius` centred at the origin, from two
/// uniform draws in [0, 1).
pub fn point_in_disc(radius: f64, u: f64, v: f64) -> Vec2 {
    let r = radius * u.sqrt();
    let a = 2.0 * PI * v;
    Vec2::new(r * a.cos(), r * a.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn wraps_angles() {
        assert!(close(wrap_angle(3.0 * PI), PI));
        assert!(close(wrap_angle(-PI), PI));
        assert!(close(wrap_angle(PI / 2.0 + 4.0 * PI), PI / 2.0));
        assert!(close(wrap_angle(-0.25), -0.25));
    }

    #[test]
    fn bearings_are_relative_and_left_positive() {
        let o = Vec2::zeros();
        assert!(close(bearing(&o, 0.0, &Vec2::new(0.0, 1.0)), PI / 2.0));
        assert!(close(
            bearing(&o, PI / 2.0, &Vec2::new(1.0, 0.0)),
            -PI / 2.0
        ));
        assert!(close(bearing(&o, 0.0, &Vec2::new(-1.0, 0.0)), PI));
    }

    #[test]
    fn rays_reach_the_wall() {
        let p = Vec2::new(3.0, 0.0);
        assert!(close(ray_to_circle(&p, &unit(0.0), 10.0), 7.0));
        assert!(close(ray_to_circle(&p, &unit(PI), 10.0), 13.0));
        assert!(close(
            ray_to_circle(&Vec2::new(0.0, 0.0), &unit(1.0), 10.0),
            10.0
        ));
        assert_eq!(ray_to_circle(&Vec2::new(11.0, 0.0), &unit(0.0), 10.0), 0.0);
    }

    #[test]
    fn discs_stop_at_contact() {
        let p = Vec2::new(0.0, 0.0);
        let c = Vec2::new(1.0, 0.0);
        assert!(close(travel_to_disc(&p, &unit(0.0), &c, 0.3), 0.7));
        assert_eq!(travel_to_disc(&p, &unit(PI), &c, 0.3), f64::INFINITY);
        // a glancing pass that misses
        assert_eq!(
            travel_to_disc(&p, &unit(PI / 2.0 - 0.01), &c, 0.3),
            f64::INFINITY
        );
        // touching and closing in: no travel
        assert!(travel_to_disc(&Vec2::new(0.7, 0.0), &unit(0.0), &c, 0.3) < 1e-9);
    }

    #[test]
    fn disc_points_stay_inside() {
        for i in 0..100 {
            let p = point_in_disc(9.0, i as f64 / 100.0, (i * 37 % 100) as f64 / 100.0);
            assert!(p.norm() <= 9.0 + 1e-12);
        }
    }
}

//! The `/scene` topic: a `foxglove.SceneUpdate` (Foxglove's JSON form) that draws the arena
//! (floor disc and wall ring), every robot as a cylinder in its colour and every puck as a
//! small sphere, all in the fixed frame [`FRAME_ID`]. Serialised straight from the records.
//! Only the fields that differ from Foxglove's defaults are written (no orientations,
//! lifetimes, empty primitive lists or opaque alphas), positions rounded to the centimetre.

use serde::ser::{SerializeSeq, Serializer};
use serde::Serialize;
use swarmlab_services::{Color, PuckRecord, RobotRecord};

/// The one frame every entity is drawn in: the arena, origin at its centre, z up.
pub const FRAME_ID: &str = "arena";
/// Height of a robot's cylinder, metres (drawing only).
const ROBOT_HEIGHT: f32 = 0.2;
/// Diameter of a puck's sphere, metres (drawing only).
const PUCK_SIZE: f32 = 0.12;
/// Points of the wall ring.
const WALL_POINTS: usize = 96;

#[derive(Serialize, Clone, Copy)]
struct Time {
    sec: u64,
    nsec: u32,
}

/// A point or a size; f32 is plenty for a drawing (positions are rounded to the cm).
#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f32,
    y: f32,
    z: f32,
}

/// A pose without `orientation`: Foxglove takes a missing one as the identity (every
/// shape here is round or at the origin).
#[derive(Serialize, Clone, Copy)]
struct Pose {
    position: Vec3,
}

/// An opaque colour: Foxglove takes a missing `a` as 1.
#[derive(Serialize, Clone, Copy)]
struct Rgb {
    r: f32,
    g: f32,
    b: f32,
}

#[derive(Serialize, Clone, Copy)]
struct Rgba {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

/// A cylinder; `bottom_scale` is left to Foxglove's default (1), `top_scale` when 1 too.
#[derive(Serialize)]
struct Cylinder<C: Serialize> {
    pose: Pose,
    size: Vec3,
    #[serde(skip_serializing_if = "is_one")]
    top_scale: f32,
    color: C,
}

fn is_one(v: &f32) -> bool {
    *v == 1.0
}

#[derive(Serialize)]
struct Sphere {
    pose: Pose,
    size: Vec3,
    color: Rgb,
}

/// A point on the floor: Foxglove takes a missing `z` as 0.
#[derive(Serialize, Clone, Copy)]
struct Vec2 {
    x: f32,
    y: f32,
}

/// A line loop at the origin (no `pose`: Foxglove's default is the origin, unrotated).
#[derive(Serialize)]
struct Line<'a> {
    #[serde(rename = "type")]
    kind: u8,
    thickness: f32,
    points: &'a [Vec2],
    color: Rgb,
}

/// The fields of a `foxglove.SceneEntity` every entity here sets; Foxglove takes the
/// rest (lifetime 0 = forever, not frame-locked, no metadata, empty primitive lists) as
/// their defaults.
#[derive(Serialize)]
struct ArenaEntity<'a> {
    timestamp: Time,
    frame_id: &'static str,
    id: &'static str,
    cylinders: [Cylinder<Rgba>; 1],
    lines: [Line<'a>; 1],
}

#[derive(Serialize)]
struct PucksEntity<'a> {
    timestamp: Time,
    frame_id: &'static str,
    id: &'static str,
    spheres: Pucks<'a>,
}

#[derive(Serialize)]
struct RobotsEntity<'a> {
    timestamp: Time,
    frame_id: &'static str,
    id: &'static str,
    cylinders: Robots<'a>,
}

/// `v` metres rounded to the centimetre: a drawing needs no finer.
fn round_cm(v: f64) -> f32 {
    (crate::numbers::round(v * 100.0) / 100.0) as f32
}

fn color_rgb(color: u8, online: bool, puck: bool) -> Rgb {
    let (r, g, b) = match Color::from_wire(color) {
        _ if !online => (0.5, 0.5, 0.5),
        Some(Color::Red) if puck => (1.0, 0.45, 0.45),
        Some(Color::Red) => (0.85, 0.1, 0.1),
        Some(Color::Green) if puck => (0.45, 0.9, 0.45),
        _ => (0.1, 0.65, 0.15),
    };
    Rgb { r, g, b }
}

/// The arena's fixed geometry, computed once.
pub struct Arena {
    radius: f64,
    wall: Vec<Vec2>,
}

impl Arena {
    /// The arena of radius `radius` metres.
    pub fn new(radius: f64) -> Arena {
        let wall = (0..WALL_POINTS)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / WALL_POINTS as f64;
                Vec2 {
                    x: round_cm(radius * a.cos()),
                    y: round_cm(radius * a.sin()),
                }
            })
            .collect();
        Arena { radius, wall }
    }
}

/// One `/scene` message: the robots every time; the pucks and the arena when asked (the
/// entities stay in the scene until replaced, so they are sent when they change).
pub struct SceneOut<'a> {
    /// Simulated time of the tick, nanoseconds.
    pub time_ns: u64,
    /// Every robot.
    pub robots: &'a [RobotRecord],
    /// Every puck, when they are to be (re)drawn.
    pub pucks: Option<&'a [PuckRecord]>,
    /// The arena, when it is to be (re)drawn.
    pub arena: Option<&'a Arena>,
}

struct Robots<'a>(&'a [RobotRecord]);

impl Serialize for Robots<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let diameter = 2.0 * swarmlab_services::consts::ROBOT_RADIUS as f32;
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for r in self.0 {
            // A cylinder looks the same in every heading: no orientation.
            seq.serialize_element(&Cylinder {
                pose: Pose {
                    position: Vec3 {
                        x: round_cm(r.x),
                        y: round_cm(r.y),
                        z: ROBOT_HEIGHT / 2.0,
                    },
                },
                size: Vec3 {
                    x: diameter,
                    y: diameter,
                    z: ROBOT_HEIGHT,
                },
                top_scale: 0.6,
                color: color_rgb(r.color, r.online != 0, false),
            })?;
        }
        seq.end()
    }
}

struct Pucks<'a>(&'a [PuckRecord]);

impl Serialize for Pucks<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for p in self.0 {
            seq.serialize_element(&Sphere {
                pose: Pose {
                    position: Vec3 {
                        x: round_cm(p.x as f64),
                        y: round_cm(p.y as f64),
                        z: PUCK_SIZE / 2.0,
                    },
                },
                size: Vec3 {
                    x: PUCK_SIZE,
                    y: PUCK_SIZE,
                    z: PUCK_SIZE,
                },
                color: color_rgb(p.color, true, true),
            })?;
        }
        seq.end()
    }
}

struct Entities<'a>(&'a SceneOut<'a>);

impl Serialize for Entities<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let scene = self.0;
        let timestamp = Time {
            sec: scene.time_ns / 1_000_000_000,
            nsec: (scene.time_ns % 1_000_000_000) as u32,
        };
        let n = 1 + scene.pucks.is_some() as usize + scene.arena.is_some() as usize;
        let mut seq = s.serialize_seq(Some(n))?;
        if let Some(arena) = scene.arena {
            seq.serialize_element(&ArenaEntity {
                timestamp,
                frame_id: FRAME_ID,
                id: "arena",
                cylinders: [Cylinder {
                    pose: Pose {
                        position: Vec3 {
                            x: 0.0,
                            y: 0.0,
                            z: -0.01,
                        },
                    },
                    size: Vec3 {
                        x: 2.0 * arena.radius as f32,
                        y: 2.0 * arena.radius as f32,
                        z: 0.02,
                    },
                    top_scale: 1.0,
                    color: Rgba {
                        r: 0.85,
                        g: 0.85,
                        b: 0.8,
                        a: 0.6,
                    },
                }],
                lines: [Line {
                    kind: 1,
                    thickness: 0.05,
                    points: &arena.wall,
                    color: Rgb {
                        r: 0.2,
                        g: 0.2,
                        b: 0.2,
                    },
                }],
            })?;
        }
        if let Some(pucks) = scene.pucks {
            seq.serialize_element(&PucksEntity {
                timestamp,
                frame_id: FRAME_ID,
                id: "pucks",
                spheres: Pucks(pucks),
            })?;
        }
        seq.serialize_element(&RobotsEntity {
            timestamp,
            frame_id: FRAME_ID,
            id: "robots",
            cylinders: Robots(scene.robots),
        })?;
        seq.end()
    }
}

impl Serialize for SceneOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        // No `deletions`: entities are replaced by id, never deleted.
        let mut st = s.serialize_struct("SceneUpdate", 1)?;
        st.serialize_field("entities", &Entities(self))?;
        st.end()
    }
}

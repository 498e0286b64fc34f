//! The `/scene` topic: a `foxglove.SceneUpdate` (Foxglove's JSON form) that draws the arena
//! (floor disc and wall ring), every robot as a cylinder in its colour and every puck as a
//! small sphere, all in the fixed frame [`FRAME_ID`]. Serialised straight from the records.

use serde::ser::{SerializeSeq, Serializer};
use serde::Serialize;
use services::{Color, PuckRecord, RobotRecord};

/// The one frame every entity is drawn in: the arena, origin at its centre, z up.
pub const FRAME_ID: &str = "arena";
/// Height of a robot's cylinder, metres (drawing only).
const ROBOT_HEIGHT: f64 = 0.2;
/// Diameter of a puck's sphere, metres (drawing only).
const PUCK_SIZE: f64 = 0.12;
/// Points of the wall ring.
const WALL_POINTS: usize = 96;

#[derive(Serialize, Clone, Copy)]
struct Time {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize, Clone, Copy)]
struct Rgba {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

#[derive(Serialize)]
struct Cylinder {
    pose: Pose,
    size: Vec3,
    bottom_scale: f64,
    top_scale: f64,
    color: Rgba,
}

#[derive(Serialize)]
struct Sphere {
    pose: Pose,
    size: Vec3,
    color: Rgba,
}

#[derive(Serialize)]
struct Line<'a> {
    #[serde(rename = "type")]
    kind: u8,
    pose: Pose,
    thickness: f64,
    scale_invariant: bool,
    points: &'a [Vec3],
    color: Rgba,
    colors: [Rgba; 0],
    indices: [u32; 0],
}

/// One `foxglove.SceneEntity` with the primitive lists this scene uses.
#[derive(Serialize)]
struct Entity<C: Serialize, S: Serialize, L: Serialize> {
    timestamp: Time,
    frame_id: &'static str,
    id: &'static str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [u8; 0],
    arrows: [u8; 0],
    cubes: [u8; 0],
    spheres: S,
    cylinders: C,
    lines: L,
    triangles: [u8; 0],
    texts: [u8; 0],
    models: [u8; 0],
}

const NO_TURN: Quat = Quat {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

fn round_mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn color_rgba(color: u8, online: bool, puck: bool) -> Rgba {
    let (r, g, b) = match Color::from_wire(color) {
        _ if !online => (0.5, 0.5, 0.5),
        Some(Color::Red) if puck => (1.0, 0.45, 0.45),
        Some(Color::Red) => (0.85, 0.1, 0.1),
        Some(Color::Green) if puck => (0.45, 0.9, 0.45),
        _ => (0.1, 0.65, 0.15),
    };
    Rgba { r, g, b, a: 1.0 }
}

/// The arena's fixed geometry, computed once.
pub struct Arena {
    radius: f64,
    wall: Vec<Vec3>,
}

impl Arena {
    /// The arena of radius `radius` metres.
    pub fn new(radius: f64) -> Arena {
        let wall = (0..WALL_POINTS)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / WALL_POINTS as f64;
                Vec3 {
                    x: round_mm(radius * a.cos()),
                    y: round_mm(radius * a.sin()),
                    z: 0.0,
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
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for r in self.0 {
            seq.serialize_element(&Cylinder {
                pose: Pose {
                    position: Vec3 {
                        x: round_mm(r.x),
                        y: round_mm(r.y),
                        z: ROBOT_HEIGHT / 2.0,
                    },
                    // A cylinder looks the same in every heading.
                    orientation: NO_TURN,
                },
                size: Vec3 {
                    x: 2.0 * services::consts::ROBOT_RADIUS,
                    y: 2.0 * services::consts::ROBOT_RADIUS,
                    z: ROBOT_HEIGHT,
                },
                bottom_scale: 1.0,
                top_scale: 0.6,
                color: color_rgba(r.color, r.online != 0, false),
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
                        x: round_mm(p.x as f64),
                        y: round_mm(p.y as f64),
                        z: PUCK_SIZE / 2.0,
                    },
                    orientation: NO_TURN,
                },
                size: Vec3 {
                    x: PUCK_SIZE,
                    y: PUCK_SIZE,
                    z: PUCK_SIZE,
                },
                color: color_rgba(p.color, true, true),
            })?;
        }
        seq.end()
    }
}

struct Entities<'a>(&'a SceneOut<'a>);

impl Serialize for Entities<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let scene = self.0;
        let t = Time {
            sec: scene.time_ns / 1_000_000_000,
            nsec: (scene.time_ns % 1_000_000_000) as u32,
        };
        let forever = Time { sec: 0, nsec: 0 };
        let n = 1 + scene.pucks.is_some() as usize + scene.arena.is_some() as usize;
        let mut seq = s.serialize_seq(Some(n))?;
        if let Some(arena) = scene.arena {
            let centre = Pose {
                position: Vec3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: NO_TURN,
            };
            seq.serialize_element(&Entity {
                timestamp: t,
                frame_id: FRAME_ID,
                id: "arena",
                lifetime: forever,
                frame_locked: false,
                metadata: [],
                arrows: [],
                cubes: [],
                spheres: [0u8; 0],
                cylinders: [Cylinder {
                    pose: Pose {
                        position: Vec3 {
                            x: 0.0,
                            y: 0.0,
                            z: -0.01,
                        },
                        ..centre
                    },
                    size: Vec3 {
                        x: 2.0 * arena.radius,
                        y: 2.0 * arena.radius,
                        z: 0.02,
                    },
                    bottom_scale: 1.0,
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
                    pose: centre,
                    thickness: 0.05,
                    scale_invariant: false,
                    points: &arena.wall,
                    color: Rgba {
                        r: 0.2,
                        g: 0.2,
                        b: 0.2,
                        a: 1.0,
                    },
                    colors: [],
                    indices: [],
                }],
                triangles: [],
                texts: [],
                models: [],
            })?;
        }
        if let Some(pucks) = scene.pucks {
            seq.serialize_element(&Entity {
                timestamp: t,
                frame_id: FRAME_ID,
                id: "pucks",
                lifetime: forever,
                frame_locked: false,
                metadata: [],
                arrows: [],
                cubes: [],
                spheres: Pucks(pucks),
                cylinders: [0u8; 0],
                lines: [0u8; 0],
                triangles: [],
                texts: [],
                models: [],
            })?;
        }
        seq.serialize_element(&Entity {
            timestamp: t,
            frame_id: FRAME_ID,
            id: "robots",
            lifetime: forever,
            frame_locked: false,
            metadata: [],
            arrows: [],
            cubes: [],
            spheres: [0u8; 0],
            cylinders: Robots(scene.robots),
            lines: [0u8; 0],
            triangles: [],
            texts: [],
            models: [],
        })?;
        seq.end()
    }
}

impl Serialize for SceneOut<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("SceneUpdate", 2)?;
        st.serialize_field("deletions", &[0u8; 0])?;
        st.serialize_field("entities", &Entities(self))?;
        st.end()
    }
}

//! The `/scene` and `/transforms` topics, built from the Foxglove SDK's own message types
//! (`foxglove.SceneUpdate`, `foxglove.FrameTransforms`), so they conform by construction.
//!
//! Every robot is an entity `robot_<id>` in its own frame `robot_<id>` (frame-locked): a
//! cylinder in its colour (grey when offline), an arrow along its heading and a text label
//! with its id. `/transforms` moves those frames (`arena` → `robot_<id>`), so the 3D panel
//! can follow a robot, and a robot's entity is sent again only when its colour or liveness
//! changed (and at every keyframe). The arena (floor disc and wall ring) and the pucks
//! (spheres) are entities in the fixed frame [`FRAME_ID`]. Entities have lifetime 0 (they
//! stay until replaced by one of the same id), no deletions are sent. The encoder keeps one
//! prebuilt entity per robot and one transform per robot and only updates their numbers, so
//! a tick allocates nothing once the swarm's entities exist.

use foxglove::messages::{
    ArrowPrimitive, Color as Rgba, CylinderPrimitive, FrameTransform, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
};
use prost::Message;
use swarmlab_services::{Color, PuckRecord, RobotRecord};

/// The fixed frame: the arena, origin at its centre, z up.
pub const FRAME_ID: &str = "arena";
/// Height of a robot's cylinder, metres (drawing only).
const ROBOT_HEIGHT: f64 = 0.2;
/// Diameter of a puck's sphere, metres (drawing only).
const PUCK_SIZE: f64 = 0.12;
/// Points of the wall ring.
const WALL_POINTS: usize = 96;
/// `SceneUpdate.entities`' field number.
const ENTITIES: u32 = 2;
/// `FrameTransforms.transforms`' field number.
const TRANSFORMS: u32 = 1;

/// The name of robot `id`'s frame and entity.
pub fn robot_frame(id: u32) -> String {
    format!("robot_{id}")
}

/// `v` rounded to a multiple of `1/scale`, as f64 (the scene's numbers are doubles).
/// `scale` is a power of two, so the result is a short binary fraction whose double has
/// zero low mantissa bytes: zstd packs those, where a decimal rounding (0.001) leaves a
/// double with a full, random mantissa.
fn rounded(v: f64, scale: f64) -> f64 {
    crate::numbers::round(v * scale) / scale
}

/// Positions of the scene and the transforms: multiples of 1/1024 m (about a millimetre).
const POSITION_SCALE: f64 = 1024.0;
/// Quaternion components: multiples of 1/16384 (a heading to about 0.01°).
const ROTATION_SCALE: f64 = 16384.0;

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Rgba> {
    Some(Rgba { r, g, b, a })
}

fn color_of(color: u8, online: bool, puck: bool) -> Option<Rgba> {
    match Color::from_wire(color) {
        _ if !online => rgba(0.5, 0.5, 0.5, 1.0),
        Some(Color::Red) if puck => rgba(1.0, 0.45, 0.45, 1.0),
        Some(Color::Red) => rgba(0.85, 0.1, 0.1, 1.0),
        Some(Color::Green) if puck => rgba(0.45, 0.9, 0.45, 1.0),
        _ => rgba(0.1, 0.65, 0.15, 1.0),
    }
}

fn identity() -> Option<Quaternion> {
    Some(Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    })
}

fn at(x: f64, y: f64, z: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: identity(),
    })
}

fn timestamp(time_ns: u64) -> Option<Timestamp> {
    let sec = u32::try_from(time_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Some(Timestamp::new(sec, (time_ns % 1_000_000_000) as u32))
}

fn vector(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

/// A robot's entity in its own frame, coloured for `color` and `online`.
fn robot_entity(id: u32) -> SceneEntity {
    let frame = robot_frame(id);
    let diameter = 2.0 * swarmlab_services::consts::ROBOT_RADIUS;
    SceneEntity {
        frame_id: frame.clone(),
        id: frame,
        frame_locked: true,
        cylinders: vec![CylinderPrimitive {
            pose: at(0.0, 0.0, ROBOT_HEIGHT / 2.0),
            size: vector(diameter, diameter, ROBOT_HEIGHT),
            bottom_scale: 1.0,
            top_scale: 0.6,
            color: None,
        }],
        arrows: vec![ArrowPrimitive {
            pose: at(0.0, 0.0, ROBOT_HEIGHT),
            shaft_length: 0.18,
            shaft_diameter: 0.03,
            head_length: 0.08,
            head_diameter: 0.07,
            color: rgba(0.1, 0.1, 0.1, 1.0),
        }],
        texts: vec![TextPrimitive {
            pose: at(0.0, 0.0, ROBOT_HEIGHT + 0.15),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: rgba(0.0, 0.0, 0.0, 1.0),
            text: id.to_string(),
        }],
        ..SceneEntity::default()
    }
}

/// What the scene last drew of a robot: its colour byte and whether it was online.
type Drawn = Option<(u8, bool)>;

/// Encodes `/scene` and `/transforms` messages from the world's records.
pub struct SceneEncoder {
    arena: SceneEntity,
    pucks: SceneEntity,
    ids: Vec<u32>,
    robots: Vec<SceneEntity>,
    drawn: Vec<Drawn>,
    transforms: Vec<FrameTransform>,
}

impl SceneEncoder {
    /// An encoder for an arena of radius `radius` metres.
    pub fn new(radius: f64) -> SceneEncoder {
        let wall = (0..=WALL_POINTS)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / WALL_POINTS as f64;
                Point3 {
                    x: rounded(radius * a.cos(), POSITION_SCALE),
                    y: rounded(radius * a.sin(), POSITION_SCALE),
                    z: 0.0,
                }
            })
            .collect();
        let arena = SceneEntity {
            frame_id: FRAME_ID.into(),
            id: "arena".into(),
            cylinders: vec![CylinderPrimitive {
                pose: at(0.0, 0.0, -0.01),
                size: vector(2.0 * radius, 2.0 * radius, 0.02),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: rgba(0.85, 0.85, 0.8, 0.6),
            }],
            lines: vec![LinePrimitive {
                // A line strip closed by its last point (the first again).
                r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
                pose: at(0.0, 0.0, 0.0),
                thickness: 0.05,
                scale_invariant: false,
                points: wall,
                color: rgba(0.2, 0.2, 0.2, 1.0),
                ..LinePrimitive::default()
            }],
            ..SceneEntity::default()
        };
        let pucks = SceneEntity {
            frame_id: FRAME_ID.into(),
            id: "pucks".into(),
            ..SceneEntity::default()
        };
        SceneEncoder {
            arena,
            pucks,
            ids: Vec::new(),
            robots: Vec::new(),
            drawn: Vec::new(),
            transforms: Vec::new(),
        }
    }

    /// Makes sure there is an entity and a transform for every robot of `robots` (in the
    /// same order; built once).
    fn cover(&mut self, robots: &[RobotRecord]) {
        let stale = self.ids.len() != robots.len()
            || self.ids.iter().zip(robots).any(|(id, r)| *id != r.robot);
        if !stale {
            return;
        }
        self.ids = robots.iter().map(|r| r.robot).collect();
        self.robots = robots.iter().map(|r| robot_entity(r.robot)).collect();
        self.drawn = vec![None; robots.len()];
        self.transforms = robots
            .iter()
            .map(|r| FrameTransform {
                parent_frame_id: FRAME_ID.into(),
                child_frame_id: robot_frame(r.robot),
                ..FrameTransform::default()
            })
            .collect();
    }

    /// One `/scene` message at `time_ns` into `buf` (cleared first): the arena when
    /// `arena`, the pucks when given, every robot when `all_robots`, else the robots whose
    /// colour or liveness changed since they were last drawn. Returns the number of
    /// entities written (0: nothing was due, `buf` is empty).
    pub fn scene_into(
        &mut self,
        time_ns: u64,
        robots: &[RobotRecord],
        pucks: Option<&[PuckRecord]>,
        arena: bool,
        all_robots: bool,
        buf: &mut Vec<u8>,
    ) -> usize {
        buf.clear();
        self.cover(robots);
        let ts = timestamp(time_ns);
        let mut n = 0;
        if arena {
            self.arena.timestamp = ts;
            prost::encoding::message::encode(ENTITIES, &self.arena, buf);
            n += 1;
        }
        if let Some(pucks) = pucks {
            let e = &mut self.pucks;
            e.timestamp = ts;
            e.spheres.clear();
            e.spheres.extend(pucks.iter().map(|p| SpherePrimitive {
                pose: at(
                    rounded(p.x as f64, POSITION_SCALE),
                    rounded(p.y as f64, POSITION_SCALE),
                    PUCK_SIZE / 2.0,
                ),
                size: vector(PUCK_SIZE, PUCK_SIZE, PUCK_SIZE),
                color: color_of(p.color, true, true),
            }));
            prost::encoding::message::encode(ENTITIES, &*e, buf);
            n += 1;
        }
        for ((r, e), drawn) in robots.iter().zip(&mut self.robots).zip(&mut self.drawn) {
            let now = Some((r.color, r.online != 0));
            if !all_robots && *drawn == now {
                continue;
            }
            *drawn = now;
            e.timestamp = ts;
            if let Some(c) = e.cylinders.first_mut() {
                c.color = color_of(r.color, r.online != 0, false);
            }
            prost::encoding::message::encode(ENTITIES, &*e, buf);
            n += 1;
        }
        n
    }

    /// One `/transforms` message at `time_ns` into `buf` (cleared first): every robot's
    /// frame, `arena` → `robot_<id>`, at its position (to about the millimetre) and heading
    /// (the millirad of `/robots`, turned about z).
    pub fn transforms_into(&mut self, time_ns: u64, robots: &[RobotRecord], buf: &mut Vec<u8>) {
        buf.clear();
        self.cover(robots);
        let ts = timestamp(time_ns);
        for (r, t) in robots.iter().zip(&mut self.transforms) {
            let half = rounded(r.heading, 1000.0) / 2.0;
            t.timestamp = ts;
            t.translation = vector(
                rounded(r.x, POSITION_SCALE),
                rounded(r.y, POSITION_SCALE),
                0.0,
            );
            t.rotation = Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: rounded(half.sin(), ROTATION_SCALE),
                w: rounded(half.cos(), ROTATION_SCALE),
            });
            prost::encoding::message::encode(TRANSFORMS, &*t, buf);
        }
    }
}

/// Decodes a `/scene` message with the SDK's type (for tests and tools).
pub fn decode_scene(data: &[u8]) -> Result<foxglove::messages::SceneUpdate, prost::DecodeError> {
    foxglove::messages::SceneUpdate::decode(data)
}

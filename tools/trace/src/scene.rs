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
    scene_entity_deletion, ArrowPrimitive, Color as Rgba, CylinderPrimitive, FrameTransform,
    LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion, SpherePrimitive,
    TextPrimitive, Timestamp, Vector3,
};
use prost::Message;
use swarmlab_protocol::{Color, PuckRecord, RobotRecord};

/// The fixed frame: the arena, origin at its centre, z up.
pub const FRAME_ID: &str = "arena";
/// Height of a robot's cylinder, metres (drawing only).
const ROBOT_HEIGHT: f64 = 0.2;
/// Diameter of a puck's sphere, metres (drawing only).
const PUCK_SIZE: f64 = 0.12;
/// Points of the wall ring.
const WALL_POINTS: usize = 96;
/// `SceneUpdate.deletions`' field number.
const DELETIONS: u32 = 1;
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

/// The name of puck slot `slot`'s entity.
pub fn puck_entity_id(slot: usize) -> String {
    format!("puck_{slot}")
}

/// A puck slot's entity: one sphere, placed and coloured by [`SceneEncoder::scene_into`].
fn puck_entity(slot: usize) -> SceneEntity {
    SceneEntity {
        frame_id: FRAME_ID.into(),
        id: puck_entity_id(slot),
        spheres: vec![SpherePrimitive {
            pose: at(0.0, 0.0, PUCK_SIZE / 2.0),
            size: vector(PUCK_SIZE, PUCK_SIZE, PUCK_SIZE),
            color: None,
        }],
        ..SceneEntity::default()
    }
}

/// A robot's entity in its own frame, coloured for `color` and `online`.
fn robot_entity(id: u32) -> SceneEntity {
    let frame = robot_frame(id);
    let diameter = 2.0 * swarmlab_protocol::consts::ROBOT_RADIUS;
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
    /// One entity per puck slot, and what it last drew.
    pucks: Vec<SceneEntity>,
    pucks_drawn: Vec<Option<PuckRecord>>,
    /// Puck slots that existed and no longer do, to delete in the next scene.
    gone: Vec<SceneEntityDeletion>,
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
        SceneEncoder {
            arena,
            pucks: Vec::new(),
            pucks_drawn: Vec::new(),
            gone: Vec::new(),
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

    /// Makes sure there is an entity for every puck slot of `pucks`; slots beyond them are
    /// to be deleted.
    fn cover_pucks(&mut self, pucks: &[PuckRecord], time_ns: u64) {
        let had = self.pucks.len();
        if had == pucks.len() {
            return;
        }
        for slot in pucks.len()..had {
            self.gone.push(SceneEntityDeletion {
                timestamp: timestamp(time_ns),
                r#type: scene_entity_deletion::Type::MatchingId as i32,
                id: puck_entity_id(slot),
            });
        }
        self.pucks.truncate(pucks.len());
        self.pucks_drawn.truncate(pucks.len());
        for slot in had..pucks.len() {
            self.pucks.push(puck_entity(slot));
            self.pucks_drawn.push(None);
        }
    }

    /// One `/scene` message at `time_ns` into `buf` (cleared first): the arena when
    /// `arena`; when `pucks` are given, the slots whose puck changed since they were last
    /// drawn (every slot when `all`); every robot when `all`, else the robots whose colour
    /// or liveness changed since they were last drawn. Returns the number of entities and
    /// deletions written (0: nothing was due, `buf` is empty).
    pub fn scene_into(
        &mut self,
        time_ns: u64,
        robots: &[RobotRecord],
        pucks: Option<&[PuckRecord]>,
        arena: bool,
        all: bool,
        buf: &mut Vec<u8>,
    ) -> usize {
        buf.clear();
        self.cover(robots);
        if let Some(pucks) = pucks {
            self.cover_pucks(pucks, time_ns);
        }
        let ts = timestamp(time_ns);
        let mut n = 0;
        for d in self.gone.drain(..) {
            prost::encoding::message::encode(DELETIONS, &d, buf);
            n += 1;
        }
        if arena {
            self.arena.timestamp = ts;
            prost::encoding::message::encode(ENTITIES, &self.arena, buf);
            n += 1;
        }
        for ((p, e), drawn) in pucks
            .unwrap_or_default()
            .iter()
            .zip(&mut self.pucks)
            .zip(&mut self.pucks_drawn)
        {
            if !all && *drawn == Some(*p) {
                continue;
            }
            *drawn = Some(*p);
            e.timestamp = ts;
            if let Some(sphere) = e.spheres.first_mut() {
                sphere.pose = at(
                    rounded(p.x as f64, POSITION_SCALE),
                    rounded(p.y as f64, POSITION_SCALE),
                    PUCK_SIZE / 2.0,
                );
                sphere.color = color_of(p.color, true, true);
            }
            prost::encoding::message::encode(ENTITIES, &*e, buf);
            n += 1;
        }
        for ((r, e), drawn) in robots.iter().zip(&mut self.robots).zip(&mut self.drawn) {
            let now = Some((r.color, r.online != 0));
            if !all && *drawn == now {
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

/// Decodes a `/transforms` message with the SDK's type (for tests and tools).
pub fn decode_transforms(
    data: &[u8],
) -> Result<foxglove::messages::FrameTransforms, prost::DecodeError> {
    foxglove::messages::FrameTransforms::decode(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn puck(id: u32, x: f32) -> PuckRecord {
        PuckRecord {
            id,
            color: Color::Red.to_wire(),
            pad: [0; 3],
            x,
            y: 0.5,
        }
    }

    fn ids(update: &foxglove::messages::SceneUpdate) -> Vec<&str> {
        update.entities.iter().map(|e| e.id.as_str()).collect()
    }

    #[test]
    fn only_changed_puck_slots_are_drawn_and_slots_that_went_are_deleted() {
        let mut enc = SceneEncoder::new(5.0);
        let mut buf = Vec::new();
        let three = [puck(1, 0.0), puck(2, 1.0), puck(3, 2.0)];
        enc.scene_into(0, &[], Some(&three), false, true, &mut buf);
        let all = decode_scene(&buf).unwrap();
        assert_eq!(ids(&all), ["puck_0", "puck_1", "puck_2"]);

        // A grasp put a new puck in slot 1.
        let grasped = [puck(1, 0.0), puck(7, -1.0), puck(3, 2.0)];
        assert_eq!(
            enc.scene_into(10, &[], Some(&grasped), false, false, &mut buf),
            1
        );
        let one = decode_scene(&buf).unwrap();
        assert_eq!(ids(&one), ["puck_1"]);
        let at = one.entities[0].spheres[0].pose.unwrap().position.unwrap();
        assert_eq!(at.x, -1.0);
        assert_eq!(
            enc.scene_into(20, &[], Some(&grasped), false, false, &mut buf),
            0,
            "nothing changed, nothing written"
        );
        assert!(buf.is_empty());

        // One slot fewer: it is deleted, nothing else is drawn.
        enc.scene_into(30, &[], Some(&grasped[..2]), false, false, &mut buf);
        let fewer = decode_scene(&buf).unwrap();
        assert!(fewer.entities.is_empty());
        assert_eq!(fewer.deletions.len(), 1);
        assert_eq!(fewer.deletions[0].id, "puck_2");
    }
}

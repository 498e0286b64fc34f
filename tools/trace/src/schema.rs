//! The JSON Schemas embedded in every trace, one per topic (`jsonschema` schema encoding,
//! `json` message encoding), so a reader needs no project code to decode a message.
//! `/scene` uses the name `foxglove.SceneUpdate` so Foxglove draws it in its 3D panel; its
//! schema here describes the subset of Foxglove's fields this recorder writes (Foxglove
//! fills in the rest with its defaults).

use serde_json::{json, Value};

/// Schema name of `/robots`.
pub const ROBOTS: &str = "swarmlab.Robots";
/// Schema name of `/pucks`.
pub const PUCKS: &str = "swarmlab.Pucks";
/// Schema name of `/events`.
pub const EVENTS: &str = "swarmlab.Events";
/// Schema name of `/scene` (Foxglove's).
pub const SCENE: &str = "foxglove.SceneUpdate";

fn pair(items: &str, what: &str) -> Value {
    json!({"type": "array", "items": {"type": items}, "minItems": 2, "maxItems": 2,
           "description": format!("{what}, [red, green]")})
}

fn color() -> Value {
    json!({"type": "string", "enum": ["red", "green"]})
}

/// A `/robots` column: one `item` per robot.
fn column(item: Value, what: &str) -> Value {
    json!({"type": "array", "items": item, "description": format!("{what}, per robot")})
}

/// The schema of `/robots`: column-oriented, element `i` of every array is robot `id[i]`.
pub fn robots() -> Value {
    let int = |what: &str| column(json!({"type": "integer", "minimum": 0}), what);
    let num = |what: &str| column(json!({"type": "number"}), what);
    let bool = |what: &str| column(json!({"type": "boolean"}), what);
    let mut required = vec!["tick"];
    required.extend_from_slice(super::messages::ROBOT_COLUMNS);
    json!({
        "title": ROBOTS,
        "description": "Every robot's state after `tick` steps (one message per tick), one array \
                        per field: element i of every array is robot id[i]; all arrays have one \
                        element per robot",
        "type": "object",
        "required": required,
        "properties": {
            "tick": {"type": "integer", "minimum": 0, "description": "steps done"},
            "id": int("robot id (ascending)"),
            "x": num("centre x, metres (mm)"),
            "y": num("centre y, metres (mm)"),
            "heading": num("heading, radians (mrad)"),
            "odometry": num("distance travelled, metres (mm)"),
            "color": column(color(), "the colour it forages"),
            "behaviour": column(json!({"type": "string",
                                       "enum": ["avoid", "grasp", "approach", "wander", "idle"]}),
                                "behaviour of the command applied in the last step"),
            "online": bool("its agent is alive"),
            "blocked": bool("its IR ring saw an obstacle"),
            "foraged": column(pair("integer", "pucks foraged so far"), "pucks foraged"),
            "changes_to": column(pair("integer", "colour changes so far to each colour"),
                                 "colour changes"),
            "rejected": int("commands refused so far"),
            "missed": int("ticks without a command so far"),
            "shares": column(pair("number", "stimulus S at the latest camera shot"), "stimuli"),
            "scores": column(pair("number", "score S/theta (ratio model: puck minus robot share)"),
                             "scores"),
            "thresholds": column(pair("number", "response thresholds theta"), "thresholds"),
            "shots": int("camera shots so far")
        }
    })
}

/// The schema of `/pucks`.
pub fn pucks() -> Value {
    json!({
        "title": PUCKS,
        "description": "Every puck on the floor after `tick` steps (written when the set changed)",
        "type": "object",
        "required": ["tick", "pucks"],
        "properties": {
            "tick": {"type": "integer", "minimum": 0},
            "pucks": {"type": "array", "items": {
                "type": "object",
                "required": ["id", "color", "x", "y"],
                "properties": {
                    "id": {"type": "integer"},
                    "color": color(),
                    "x": {"type": "number", "description": "metres"},
                    "y": {"type": "number", "description": "metres"}
                }
            }}
        }
    })
}

/// The schema of `/events`.
pub fn events() -> Value {
    let int = json!({"type": "integer"});
    let num = json!({"type": "number"});
    json!({
        "title": EVENTS,
        "description": "What happened in the step that led to the state of `tick` (one message per tick)",
        "type": "object",
        "required": ["tick", "events"],
        "properties": {
            "tick": {"type": "integer", "minimum": 0},
            "events": {"type": "array", "items": {
                "type": "object",
                "required": ["kind"],
                "properties": {
                    "kind": {"type": "string", "enum": [
                        "grasp", "color_change", "schedule_change", "puck_recolored",
                        "rejected", "agent_joined", "agent_left", "deadline_missed", "unknown"]},
                    "robot": int, "puck": int, "replacement": int, "color": color(),
                    "from": color(), "to": color(), "red_share": num, "recolored": int,
                    "old": int, "new": int, "x": num, "y": num,
                    "reason": {"type": "string"},
                    "agent": int, "first_robot": int, "last_robot": int, "code": int
                }
            }}
        }
    })
}

/// The schema of `/scene`: the part of Foxglove's `foxglove.SceneUpdate` written here
/// (Foxglove takes every field left out as its default).
pub fn scene() -> Value {
    let num = json!({"type": "number"});
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}});
    let vec3 = json!({"type": "object", "description": "a missing component is 0",
        "properties": {"x": num, "y": num, "z": num}});
    let pose = json!({"type": "object",
        "description": "a missing orientation is the identity, a missing position the origin",
        "properties": {"position": vec3}});
    let rgba = json!({"type": "object", "description": "a missing alpha is 1",
        "properties": {"r": num, "g": num, "b": num, "a": num}});
    let spheres = json!({"type": "array", "items": {"type": "object", "properties": {
        "pose": pose, "size": vec3, "color": rgba}}});
    let cylinders = json!({"type": "array", "items": {"type": "object", "properties": {
        "pose": pose, "size": vec3,
        "top_scale": {"type": "number", "description": "1 when missing"},
        "color": rgba}}});
    let lines = json!({"type": "array", "items": {"type": "object", "properties": {
        "type": {"type": "integer", "description": "0 strip, 1 loop, 2 list"},
        "pose": pose, "thickness": num, "points": {"type": "array", "items": vec3},
        "color": rgba}}});
    let entity = json!({"type": "object", "required": ["timestamp", "frame_id", "id"],
        "description": "lifetime 0 (forever), not frame-locked; primitive lists left out are empty",
        "properties": {
        "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
        "spheres": spheres, "cylinders": cylinders, "lines": lines}});
    json!({
        "title": SCENE,
        "description": "Entities to draw in a 3D panel: the arena, robots and pucks",
        "type": "object",
        "properties": {
            "entities": {"type": "array", "items": entity}
        }
    })
}

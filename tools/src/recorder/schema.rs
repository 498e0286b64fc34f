//! The JSON Schemas embedded in every trace, one per topic (`jsonschema` schema encoding,
//! `json` message encoding), so a reader needs no project code to decode a message.
//! `/scene` uses the name `foxglove.SceneUpdate` so Foxglove draws it in its 3D panel; its
//! schema here describes the subset of Foxglove's fields this recorder writes.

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

/// The schema of `/robots`.
pub fn robots() -> Value {
    json!({
        "title": ROBOTS,
        "description": "Every robot's state after `tick` steps (one message per tick)",
        "type": "object",
        "required": ["tick", "robots"],
        "properties": {
            "tick": {"type": "integer", "minimum": 0, "description": "steps done"},
            "robots": {"type": "array", "items": {
                "type": "object",
                "required": ["id", "x", "y", "heading", "color", "behaviour", "foraged", "changes_to"],
                "properties": {
                    "id": {"type": "integer", "description": "robot id"},
                    "x": {"type": "number", "description": "centre x, metres"},
                    "y": {"type": "number", "description": "centre y, metres"},
                    "heading": {"type": "number", "description": "heading, radians"},
                    "odometry": {"type": "number", "description": "distance travelled, metres"},
                    "color": color(),
                    "behaviour": {"type": "string",
                                  "enum": ["avoid", "grasp", "approach", "wander", "idle"],
                                  "description": "behaviour of the command applied in the last step"},
                    "online": {"type": "boolean"},
                    "blocked": {"type": "boolean", "description": "IR ring saw an obstacle"},
                    "foraged": pair("integer", "pucks foraged so far"),
                    "changes_to": pair("integer", "colour changes so far to each colour"),
                    "rejected": {"type": "integer", "description": "commands refused so far"},
                    "missed": {"type": "integer", "description": "ticks without a command so far"},
                    "shares": pair("number", "stimulus S at the latest camera shot"),
                    "scores": pair("number", "score S/theta (ratio model: puck minus robot share)"),
                    "thresholds": pair("number", "response thresholds theta"),
                    "shots": {"type": "integer", "description": "camera shots so far"}
                }
            }}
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

/// The schema of `/scene`: the part of Foxglove's `foxglove.SceneUpdate` written here.
pub fn scene() -> Value {
    let num = json!({"type": "number"});
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}});
    let vec3 = json!({"type": "object", "properties": {"x": num, "y": num, "z": num}});
    let quat = json!({"type": "object", "properties": {"x": num, "y": num, "z": num, "w": num}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let rgba = json!({"type": "object", "properties": {"r": num, "g": num, "b": num, "a": num}});
    let any_list = json!({"type": "array"});
    let spheres = json!({"type": "array", "items": {"type": "object", "properties": {
        "pose": pose, "size": vec3, "color": rgba}}});
    let cylinders = json!({"type": "array", "items": {"type": "object", "properties": {
        "pose": pose, "size": vec3, "bottom_scale": num, "top_scale": num, "color": rgba}}});
    let lines = json!({"type": "array", "items": {"type": "object", "properties": {
        "type": {"type": "integer", "description": "0 strip, 1 loop, 2 list"},
        "pose": pose, "thickness": num, "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": vec3}, "color": rgba,
        "colors": {"type": "array", "items": rgba},
        "indices": {"type": "array", "items": {"type": "integer"}}}}});
    let metadata = json!({"type": "array", "items": {"type": "object", "properties": {
        "key": {"type": "string"}, "value": {"type": "string"}}}});
    let entity = json!({"type": "object", "properties": {
        "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
        "lifetime": time, "frame_locked": {"type": "boolean"}, "metadata": metadata,
        "arrows": any_list, "cubes": any_list, "triangles": any_list, "texts": any_list,
        "models": any_list, "spheres": spheres, "cylinders": cylinders, "lines": lines}});
    json!({
        "title": SCENE,
        "description": "Entities to draw in a 3D panel: the arena, robots and pucks",
        "type": "object",
        "properties": {
            "deletions": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "type": {"type": "integer"}, "id": {"type": "string"}}}},
            "entities": {"type": "array", "items": entity}
        }
    })
}

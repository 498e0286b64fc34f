//! The schemas embedded in every trace: MCAP's `protobuf` schema encoding, a binary
//! `google.protobuf.FileDescriptorSet` per topic, so a reader needs no project code to
//! decode a message. swarmlab's own messages live in one file, `swarmlab.proto` (package
//! `swarmlab`), described here field by field with the same names and tags as the prost
//! structs of [`crate::proto`]; `/scene` and `/transforms` carry the Foxglove SDK's own
//! descriptors of `foxglove.SceneUpdate` and `foxglove.FrameTransforms`.

use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto,
    FileDescriptorProto, FileDescriptorSet,
};

/// Schema name of `/robots`.
pub const ROBOTS: &str = "swarmlab.Robots";
/// Schema name of `/pucks`.
pub const PUCKS: &str = "swarmlab.Pucks";
/// Schema name of `/events`.
pub const EVENTS: &str = "swarmlab.Events";
/// Schema name of `/scene` (Foxglove's).
pub const SCENE: &str = "foxglove.SceneUpdate";
/// Schema name of `/transforms` (Foxglove's).
pub const TRANSFORMS: &str = "foxglove.FrameTransforms";
/// The schema encoding of every topic.
pub const SCHEMA_ENCODING: &str = "protobuf";
/// The message encoding of every topic.
pub const MESSAGE_ENCODING: &str = "protobuf";

/// A field: name, number, type, repeated or not, and the type name of a message or enum.
struct F(&'static str, i32, Type, bool, &'static str);

fn message(name: &str, fields: &[F]) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.into()),
        field: fields
            .iter()
            .map(
                |F(name, number, ty, repeated, type_name)| FieldDescriptorProto {
                    name: Some((*name).into()),
                    number: Some(*number),
                    label: Some(if *repeated {
                        Label::Repeated
                    } else {
                        Label::Optional
                    } as i32),
                    r#type: Some(*ty as i32),
                    type_name: (!type_name.is_empty()).then(|| (*type_name).into()),
                    json_name: Some((*name).into()),
                    ..FieldDescriptorProto::default()
                },
            )
            .collect(),
        ..DescriptorProto::default()
    }
}

fn enumeration(name: &str, values: &[&str]) -> EnumDescriptorProto {
    EnumDescriptorProto {
        name: Some(name.into()),
        value: values
            .iter()
            .enumerate()
            .map(|(i, v)| EnumValueDescriptorProto {
                name: Some((*v).into()),
                number: Some(i as i32),
                options: None,
            })
            .collect(),
        ..EnumDescriptorProto::default()
    }
}

/// `swarmlab.proto`: every message and enum of swarmlab's own topics.
pub fn swarmlab_file() -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some("swarmlab.proto".into()),
        package: Some("swarmlab".into()),
        message_type: vec![
            robots_message(),
            puck_message(),
            pucks_message(),
            event_message(),
            events_message(),
        ],
        enum_type: vec![
            enumeration("Color", &["RED", "GREEN"]),
            enumeration(
                "Behaviour",
                &["AVOID", "GRASP", "APPROACH", "WANDER", "IDLE"],
            ),
        ],
        syntax: Some("proto3".into()),
        ..FileDescriptorProto::default()
    }
}

/// The full name of the colour enum, the type of every colour field.
const COLOR: &str = ".swarmlab.Color";

/// `swarmlab.Robots`: one tick's robots, column by column.
fn robots_message() -> DescriptorProto {
    use Type::*;
    message(
        "Robots",
        &[
            F("tick", 1, Uint64, false, ""),
            F("id", 2, Uint32, true, ""),
            F("x_mm", 3, Sint32, true, ""),
            F("y_mm", 4, Sint32, true, ""),
            F("heading_mrad", 5, Sint32, true, ""),
            F("odometry_mm", 6, Sint32, true, ""),
            F("color", 7, Enum, true, COLOR),
            F("behaviour", 8, Enum, true, ".swarmlab.Behaviour"),
            F("online", 9, Bool, true, ""),
            F("blocked", 10, Bool, true, ""),
            F("foraged_red", 11, Uint32, true, ""),
            F("foraged_green", 12, Uint32, true, ""),
            F("changes_to_red", 13, Uint32, true, ""),
            F("changes_to_green", 14, Uint32, true, ""),
            F("rejected", 15, Uint32, true, ""),
            F("missed", 16, Uint32, true, ""),
            F("shares_red", 17, Float, true, ""),
            F("shares_green", 18, Float, true, ""),
            F("scores_red", 19, Float, true, ""),
            F("scores_green", 20, Float, true, ""),
            F("thresholds_red", 21, Float, true, ""),
            F("thresholds_green", 22, Float, true, ""),
            F("shots", 23, Uint32, true, ""),
        ],
    )
}

/// `swarmlab.Puck`: one puck on the floor.
fn puck_message() -> DescriptorProto {
    use Type::*;
    message(
        "Puck",
        &[
            F("id", 1, Uint32, false, ""),
            F("color", 2, Enum, false, COLOR),
            F("x_mm", 3, Sint32, false, ""),
            F("y_mm", 4, Sint32, false, ""),
        ],
    )
}

/// `swarmlab.Pucks`: the pucks on the floor at a tick.
fn pucks_message() -> DescriptorProto {
    use Type::*;
    message(
        "Pucks",
        &[
            F("tick", 1, Uint64, false, ""),
            F("pucks", 2, Message, true, ".swarmlab.Puck"),
        ],
    )
}

/// `swarmlab.Event`: one event, its kind and the fields of every kind, with the enum of
/// its kinds.
fn event_message() -> DescriptorProto {
    use Type::*;
    let mut event = message(
        "Event",
        &[
            F("kind", 1, Enum, false, ".swarmlab.Event.Kind"),
            F("robot", 2, Uint32, false, ""),
            F("puck", 3, Uint32, false, ""),
            F("color", 4, Enum, false, COLOR),
            F("replacement", 5, Uint32, false, ""),
            F("x_mm", 6, Sint32, false, ""),
            F("y_mm", 7, Sint32, false, ""),
            F("from", 8, Enum, false, COLOR),
            F("to", 9, Enum, false, COLOR),
            F("red_share", 10, Float, false, ""),
            F("recolored", 11, Uint32, false, ""),
            F("old", 12, Uint32, false, ""),
            F("new", 13, Uint32, false, ""),
            F("reason", 14, String, false, ""),
            F("agent", 15, Uint32, false, ""),
            F("first_robot", 16, Uint32, false, ""),
            F("last_robot", 17, Uint32, false, ""),
            F("code", 18, Uint32, false, ""),
        ],
    );
    event.enum_type.push(enumeration(
        "Kind",
        &[
            "UNKNOWN",
            "GRASP",
            "COLOR_CHANGE",
            "SCHEDULE_CHANGE",
            "PUCK_RECOLORED",
            "REJECTED",
            "AGENT_JOINED",
            "AGENT_LEFT",
            "DEADLINE_MISSED",
        ],
    ));
    event
}

/// `swarmlab.Events`: one tick's events.
fn events_message() -> DescriptorProto {
    use Type::*;
    message(
        "Events",
        &[
            F("tick", 1, Uint64, false, ""),
            F("events", 2, Message, true, ".swarmlab.Event"),
        ],
    )
}

/// The binary FileDescriptorSet embedded as the schema of `/robots`, `/pucks` and
/// `/events` (the one file holds all three).
pub fn swarmlab_descriptor_set() -> Vec<u8> {
    FileDescriptorSet {
        file: vec![swarmlab_file()],
    }
    .encode_to_vec()
}

/// The schema of `/scene`: the SDK's FileDescriptorSet of `foxglove.SceneUpdate`.
pub fn scene() -> Vec<u8> {
    foxglove_schema::<foxglove::messages::SceneUpdate>()
}

/// The schema of `/transforms`: the SDK's FileDescriptorSet of `foxglove.FrameTransforms`.
pub fn transforms() -> Vec<u8> {
    foxglove_schema::<foxglove::messages::FrameTransforms>()
}

fn foxglove_schema<T: foxglove::Encode>() -> Vec<u8> {
    // The SDK's generated types always have their schema.
    T::get_schema()
        .map(|s| s.data.into_owned())
        .unwrap_or_default()
}

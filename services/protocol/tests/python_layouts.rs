//! The Python package (`python/swarmlab/layout.py`) mirrors the protocol's `#[repr(C)]`
//! messages field by field. This test writes every message's size, alignment and field
//! offsets, as the Rust compiler lays them out, to `python/tests/rust_layouts.json`, and
//! fails when the file in the tree differs (a changed message): rerun it with
//! `SWARMLAB_BLESS=1` to rewrite the file, then the Python layout test says which ctypes
//! field to change. The file also carries the model registry (`Model::ALL`: each model's
//! wire byte and name), which the Python test holds `swarmlab.layout.MODELS` to.

use std::mem::{align_of, offset_of, size_of};
use swarmlab_protocol::command::{CommandHeader, ModelReport, RobotCommand};
use swarmlab_protocol::frame::{FrameHeader, PuckSighting, RobotFrame, RobotSighting};
use swarmlab_protocol::info::{RunInfo, PROTOCOL_VERSION};
use swarmlab_protocol::state::{ControllerState, QueueState, ResumeHeader};
use swarmlab_protocol::Model;

macro_rules! layout {
    ($out:expr, $t:ident { $($f:ident),* $(,)? }) => {{
        let fields: Vec<String> = vec![$(format!("\"{}\": {}", stringify!($f), offset_of!($t, $f))),*];
        $out.push(format!(
            "  \"{}\": {{\"size\": {}, \"align\": {}, \"fields\": {{{}}}}}",
            stringify!($t),
            size_of::<$t>(),
            align_of::<$t>(),
            fields.join(", ")
        ));
    }};
}

fn layouts() -> String {
    let mut out = Vec::new();
    layout!(
        out,
        FrameHeader {
            tick,
            flags,
            robots
        }
    );
    layout!(
        out,
        PuckSighting {
            id,
            distance,
            bearing,
            color,
            pad
        }
    );
    layout!(
        out,
        RobotSighting {
            id,
            distance,
            bearing,
            color,
            pad
        }
    );
    layout!(
        out,
        RobotFrame {
            tick,
            odometry,
            robot,
            color,
            n_pucks,
            n_robots,
            blocked,
            ir,
            pucks,
            robots
        }
    );
    layout!(out, CommandHeader { tick, agent, flags });
    layout!(
        out,
        ModelReport {
            shares,
            scores,
            thresholds,
            shots
        }
    );
    layout!(out, QueueState { bits, len, pad });
    layout!(
        out,
        ControllerState {
            rng_word_pos,
            thresholds,
            next_shot_at,
            estimate,
            shots,
            color,
            valid,
            pad,
            queue,
            robot_queue,
            past,
            past_len,
            pad2
        }
    );
    layout!(
        out,
        RobotCommand {
            tick,
            robot,
            grasp,
            turn,
            speed,
            color,
            behaviour,
            shot,
            pad,
            report,
            state
        }
    );
    layout!(
        out,
        ResumeHeader {
            tick,
            flags,
            robots
        }
    );
    layout!(
        out,
        RunInfo {
            protocol,
            robots,
            agents,
            queue_len,
            seed,
            steps,
            model,
            readings,
            pad,
            adaptive,
            nonce
        }
    );
    // `RunInfo.model`'s byte of every registered model, with its name.
    let models: Vec<String> = Model::ALL
        .iter()
        .map(|m| format!("[{}, \"{}\"]", m.to_wire(), m.name()))
        .collect();
    format!(
        "{{\n  \"protocol\": {PROTOCOL_VERSION},\n  \"models\": [{}],\n  \"structs\": {{\n  {}\n  }}\n}}\n",
        models.join(", "),
        out.join(",\n  ")
    )
}

#[test]
fn the_python_package_has_the_rust_layouts() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../python/tests/rust_layouts.json");
    let want = layouts();
    if std::env::var_os("SWARMLAB_BLESS").is_some() {
        std::fs::write(&path, &want).expect("writing rust_layouts.json");
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert_eq!(
        have, want,
        "{} is stale: rerun with SWARMLAB_BLESS=1, then mirror the change (a message's fields, a model) in python/swarmlab/layout.py",
        path.display()
    );
}

//! The crate layering, read from `cargo metadata` and held here: every workspace crate has a
//! floor, every dependency goes down a floor, and the edges that would undo the layering
//! (the protocol on a transport, the trace codec or the analysis on shared memory or the
//! network) are refused even when they come in through another crate. ARCHITECTURE.md draws
//! the same floors; a new crate gets one here or this test fails.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// The floors, bottom first. A crate may depend on crates of lower floors only.
const FLOORS: &[(&str, u8)] = &[
    // The vocabulary, and the one place processes are spawned: no transport, no I/O.
    ("swarmlab-protocol", 0),
    ("swarmlab-proc", 0),
    // Transports (shared memory, the network) and the trace codec (MCAP, no transport).
    ("swarmlab-ipc", 1),
    ("swarmlab-remote", 1),
    ("swarmlab-trace", 1),
    // The processes and what reads their files.
    ("swarmlab-world-server", 2),
    ("swarmlab-robot-agent", 2),
    ("swarmlab-recorder", 2),
    ("swarmlab-analysis", 2),
    // The world and the controllers in one process.
    ("swarmlab-engine", 3),
    // The tools.
    ("swarmlab-bench", 4),
    ("swarmlab-cli", 5),
    ("swarmlab-tests", 6),
];

/// Packages a crate must not reach through any chain of (non-dev) dependencies.
const NEVER: &[(&str, &[&str])] = &[
    (
        "swarmlab-protocol",
        &[
            "iceoryx2",
            "iceoryx2-cal",
            "iceoryx2-bb-posix",
            "zenoh",
            "mcap",
            "foxglove",
        ],
    ),
    (
        "swarmlab-trace",
        &[
            "iceoryx2",
            "zenoh",
            "swarmlab-ipc",
            "swarmlab-remote",
            "swarmlab-recorder",
        ],
    ),
    (
        "swarmlab-analysis",
        &[
            "iceoryx2",
            "zenoh",
            "swarmlab-ipc",
            "swarmlab-remote",
            "swarmlab-recorder",
            "swarmlab-world-server",
        ],
    ),
    ("swarmlab-ipc", &["zenoh", "swarmlab-remote"]),
    ("swarmlab-remote", &["iceoryx2", "swarmlab-ipc"]),
    (
        "swarmlab-recorder",
        &["zenoh", "swarmlab-remote", "swarmlab-world-server"],
    ),
    (
        "swarmlab-world-server",
        &["swarmlab-trace", "swarmlab-recorder", "swarmlab-analysis"],
    ),
    (
        "swarmlab-robot-agent",
        &[
            "swarmlab-world-server",
            "swarmlab-trace",
            "swarmlab-recorder",
        ],
    ),
];

struct Graph {
    /// Workspace package name -> its direct dependencies, with whether each is dev-only.
    direct: BTreeMap<String, Vec<(String, bool)>>,
    /// Package name -> the package names of its normal and build dependencies (resolved).
    resolved: BTreeMap<String, BTreeSet<String>>,
}

fn metadata() -> Graph {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--locked"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("running cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON");
    let members: BTreeSet<&str> = m["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut names = BTreeMap::new();
    let mut direct = BTreeMap::new();
    for p in m["packages"].as_array().expect("packages") {
        let id = p["id"].as_str().expect("package id");
        let name = p["name"].as_str().expect("package name").to_string();
        names.insert(id.to_string(), name.clone());
        if members.contains(id) {
            let deps = p["dependencies"]
                .as_array()
                .expect("dependencies")
                .iter()
                .map(|d| {
                    (
                        d["name"].as_str().expect("dependency name").to_string(),
                        d["kind"].as_str() == Some("dev"),
                    )
                })
                .collect();
            direct.insert(name, deps);
        }
    }
    let mut resolved = BTreeMap::new();
    for node in m["resolve"]["nodes"].as_array().expect("resolve nodes") {
        let name = names[node["id"].as_str().expect("node id")].clone();
        let deps: BTreeSet<String> = node["deps"]
            .as_array()
            .expect("node deps")
            .iter()
            .filter(|d| {
                d["dep_kinds"]
                    .as_array()
                    .is_some_and(|ks| ks.iter().any(|k| k["kind"].as_str() != Some("dev")))
            })
            .map(|d| names[d["pkg"].as_str().expect("dep pkg")].clone())
            .collect();
        resolved
            .entry(name)
            .or_insert_with(BTreeSet::new)
            .extend(deps);
    }
    Graph { direct, resolved }
}

fn floor(name: &str) -> Option<u8> {
    FLOORS.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}

/// Every package `name` reaches through normal and build dependencies.
fn reach(g: &Graph, name: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo = vec![name.to_string()];
    while let Some(n) = todo.pop() {
        for d in g.resolved.get(&n).into_iter().flatten() {
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    seen
}

#[test]
fn every_workspace_crate_has_a_floor_and_depends_only_downwards() {
    let g = metadata();
    let mut wrong = Vec::new();
    for (name, deps) in &g.direct {
        let Some(own) = floor(name) else {
            wrong.push(format!("{name} has no floor in tests/tests/layers.rs"));
            continue;
        };
        for (dep, dev) in deps {
            let Some(theirs) = floor(dep) else { continue };
            // A test may use what sits beside or above the code it tests only as a
            // dev-dependency of a higher crate: never, here. Dev or not, the edge goes down.
            if theirs >= own {
                let kind = if *dev { "dev-dependency" } else { "dependency" };
                wrong.push(format!(
                    "{name} (floor {own}) has a {kind} on {dep} (floor {theirs})"
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "layering broken:\n{}", wrong.join("\n"));
}

#[test]
fn no_crate_reaches_what_its_layer_forbids() {
    let g = metadata();
    let mut wrong = Vec::new();
    for (name, never) in NEVER {
        assert!(
            g.direct.contains_key(*name),
            "{name} is not a workspace crate"
        );
        let reached = reach(&g, name);
        for n in *never {
            if reached.contains(*n) {
                wrong.push(format!("{name} reaches {n}"));
            }
        }
    }
    assert!(wrong.is_empty(), "forbidden edges:\n{}", wrong.join("\n"));
}

#[test]
fn the_forbidden_edge_check_sees_an_edge_through_another_crate() {
    // The check must see what a crate brings in through another: the cli reaches iceoryx2
    // both directly and through the world-server, mcap through the trace codec and the recorder.
    let g = metadata();
    let cli = reach(&g, "swarmlab-cli");
    assert!(cli.contains("iceoryx2") && cli.contains("zenoh") && cli.contains("mcap"));
    let trace = reach(&g, "swarmlab-trace");
    assert!(trace.contains("swarmlab-protocol") && trace.contains("mcap"));
}

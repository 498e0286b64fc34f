//! The live view, end to end: `swarm run --live` and `swarm replay --live` serve the Foxglove
//! WebSocket protocol through the SDK's server; a client that speaks it (the `foxglove.sdk.v1`
//! subprotocol) gets the server information, the trace's channels with their schemas and
//! decodable `/scene` messages with one entity per robot, the same bytes as the trace file's.
//! A viewer that never reads does not keep a run from finishing, and bad addresses, taken
//! ports and a replay without `--live` are refused clearly.

use prost::Message as _;
use serde_json::Value;
use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};
use swarmlab_tests::{json, setup, stderr};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// Longest a `swarm` command or a wait of these tests may take (a hang, not a speed limit).
const LIMIT: Duration = Duration::from_secs(300);

/// The subprotocol the SDK's server negotiates (inline schemas in `advertise`).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

type Ws = WebSocket<TcpStream>;

/// A port nobody listens on now (the system's choice, released again).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Connects to the live server on `port` with the Foxglove SDK's subprotocol, trying again
/// until it listens (it starts with the run) or `LIMIT` passes.
fn connect(port: u16) -> Ws {
    connect_as(port, SUBPROTOCOL)
}

/// Connects to the live server on `port` asking for `subprotocol`, which the server must
/// grant by that name.
fn connect_as(port: u16, subprotocol: &'static str) -> Ws {
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().unwrap();
    let until = Instant::now() + LIMIT;
    loop {
        if let Ok(stream) = TcpStream::connect_timeout(&addr, Duration::from_secs(5)) {
            stream.set_read_timeout(Some(LIMIT)).unwrap();
            let mut req = format!("ws://{addr}").into_client_request().unwrap();
            req.headers_mut().insert(
                "Sec-WebSocket-Protocol",
                HeaderValue::from_static(subprotocol),
            );
            let (ws, resp) = tungstenite::client(req, stream).expect("the WebSocket handshake");
            assert_eq!(
                resp.headers()
                    .get("Sec-WebSocket-Protocol")
                    .and_then(|v| v.to_str().ok()),
                Some(subprotocol)
            );
            return ws;
        }
        assert!(Instant::now() < until, "no live server on port {port}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The next text message, as JSON.
fn next_json(ws: &mut Ws) -> Value {
    loop {
        match ws.read().expect("reading the live server") {
            Message::Text(t) => return serde_json::from_str(&t).unwrap(),
            Message::Binary(_) | Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => {}
            Message::Close(c) => panic!("the server closed the connection: {c:?}"),
        }
    }
}

/// Reads the server information and the advertisements until every topic of a trace is
/// advertised; topic → channel.
fn handshake(ws: &mut Ws) -> BTreeMap<String, Value> {
    let info = next_json(ws);
    assert_eq!(info["op"], "serverInfo", "{info}");
    assert_eq!(info["name"], "swarmlab", "{info}");
    let mut channels = BTreeMap::new();
    let topics = ["/robots", "/pucks", "/events", "/scene", "/transforms"];
    while !topics.iter().all(|t| channels.contains_key(*t)) {
        let m = next_json(ws);
        if m["op"] == "advertise" {
            for c in m["channels"].as_array().unwrap() {
                channels.insert(c["topic"].as_str().unwrap().to_string(), c.clone());
            }
        }
    }
    let scene = &channels["/scene"];
    assert_eq!(scene["encoding"], "protobuf");
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    assert_eq!(scene["schemaEncoding"], "protobuf");
    assert_eq!(channels["/robots"]["schemaName"], "swarmlab.Robots");
    channels
}

/// Subscribes to `topics` (subscription id k + 1 for the k-th).
fn subscribe(ws: &mut Ws, channels: &BTreeMap<String, Value>, topics: &[&str]) {
    let subs: Vec<Value> = topics
        .iter()
        .enumerate()
        .map(|(k, t)| serde_json::json!({ "id": k + 1, "channelId": channels[*t]["id"] }))
        .collect();
    let msg = serde_json::json!({ "op": "subscribe", "subscriptions": subs });
    ws.send(Message::Text(msg.to_string().into())).unwrap();
}

/// The next message-data frame: (subscription id, log time, payload).
fn next_data(ws: &mut Ws) -> (u32, u64, Vec<u8>) {
    loop {
        match ws.read().expect("reading the live server") {
            Message::Binary(b) if b.first() == Some(&1) && b.len() >= 13 => {
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return (sub, time, b[13..].to_vec());
            }
            Message::Close(c) => panic!("the server closed the connection: {c:?}"),
            _ => {}
        }
    }
}

/// Robots drawn in a `/scene` message.
fn robot_entities(data: &[u8]) -> usize {
    let scene = swarmlab_trace::scene::decode_scene(data).expect("a decodable SceneUpdate");
    scene
        .entities
        .iter()
        .filter(|e| e.id.starts_with("robot_"))
        .count()
}

/// Reads `/scene` messages (subscription `sub`) until one draws every one of `robots`.
fn scene_with_every_robot(ws: &mut Ws, sub: u32, robots: usize) -> (u64, Vec<u8>) {
    loop {
        let (s, time, data) = next_data(ws);
        if s == sub && robot_entities(&data) == robots {
            return (time, data);
        }
    }
}

#[test]
fn a_live_run_serves_the_scene_with_every_robot() {
    let mut t = setup("live-run");
    let port = free_port();
    let mut cmd = t.swarm_run();
    cmd.args(["--robots", "6", "--agents", "2", "--steps", "100000"])
        .args(["--no-record", "--json", "--quiet", "--realtime", "1"])
        .args(["--live", &format!("127.0.0.1:{port}")]);
    let run = t.spawn(cmd);
    let mut ws = connect(port);
    let channels = handshake(&mut ws);
    subscribe(&mut ws, &channels, &["/scene", "/robots"]);
    // A new subscription is answered with a whole scene.
    let (time, _) = scene_with_every_robot(&mut ws, 1, 6);
    assert_eq!(time % 10_000_000, 0, "log times are ticks of 10 ms");
    // `/robots` decodes with the trace's own message type: six robots.
    loop {
        let (s, _, data) = next_data(&mut ws);
        if s == 2 {
            let robots = swarmlab_trace::proto::Robots::decode(&data[..]).unwrap();
            assert_eq!(robots.id, (0..6).collect::<Vec<u32>>());
            break;
        }
    }
    drop(ws);
    t.signal(run, libc::SIGINT);
    let out = t.wait(run, LIMIT);
    let v = json(&out);
    let live = &v["live"];
    assert_eq!(live["url"], format!("ws://127.0.0.1:{port}"), "{v}");
    assert!(live["ticks_served"].as_u64().unwrap() > 0, "{live}");
    assert!(live["ticks_dropped"].is_u64(), "{live}");
    assert!(live["viewers"].as_u64().unwrap() >= 1, "{live}");
}

#[test]
fn studio_1_and_lichtblick_clients_are_served_as_the_sdks_own_are() {
    // Foxglove Studio 1.x, Lichtblick and @foxglove/ws-protocol ask for
    // `foxglove.websocket.v1`; the SDK's clients for `foxglove.sdk.v1`. Both get the same
    // server, topics and messages.
    let mut t = setup("live-subprotocols");
    let port = free_port();
    let mut cmd = t.swarm_run();
    cmd.args(["--robots", "4", "--agents", "1", "--steps", "100000"])
        .args(["--no-record", "--quiet", "--realtime", "1"])
        .args(["--live", &format!("127.0.0.1:{port}")]);
    let run = t.spawn(cmd);
    let mut old = connect_as(port, "foxglove.websocket.v1");
    let mut sdk = connect_as(port, SUBPROTOCOL);
    let (old_channels, sdk_channels) = (handshake(&mut old), handshake(&mut sdk));
    assert_eq!(
        old_channels.keys().collect::<Vec<_>>(),
        sdk_channels.keys().collect::<Vec<_>>()
    );
    for (ws, channels) in [(&mut old, &old_channels), (&mut sdk, &sdk_channels)] {
        subscribe(ws, channels, &["/scene"]);
        scene_with_every_robot(ws, 1, 4);
    }
    drop((old, sdk));
    t.signal(run, libc::SIGINT);
    let out = t.wait(run, LIMIT);
    // Stopped by the signal, as a user stops a live run: exit 130, nothing else wrong.
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
}

/// The `/scene` messages of a trace file, in order.
fn file_scenes(path: &Path) -> Vec<(u64, Vec<u8>)> {
    let buf = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&buf)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene")
        .map(|m| (m.log_time, m.data.into_owned()))
        .collect()
}

/// A replay being served: the trace, the `swarm replay` process and a client past the
/// handshake, with the channels it was offered.
struct Replaying {
    trace: std::path::PathBuf,
    process: usize,
    ws: Ws,
    channels: BTreeMap<String, Value>,
}

/// Records 300 ticks of 4 robots in 1 agent (with `record` flags added) to `run.mcap`, serves
/// it with `swarm replay --live` at `realtime` and connects a client.
fn record_and_replay(t: &mut swarmlab_tests::Setup, record: &[&str], realtime: &str) -> Replaying {
    let trace = t.path("run.mcap");
    let mut cmd = t.swarm_run();
    cmd.args([
        "--robots", "4", "--agents", "1", "--steps", "300", "--quiet",
    ])
    .args(record)
    .arg("--record")
    .arg(&trace);
    let out = t.output(cmd, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    let port = free_port();
    let mut cmd = t.swarm();
    cmd.arg("replay")
        .arg(&trace)
        .args(["--live", &port.to_string(), "--realtime", realtime]);
    let process = t.spawn(cmd);
    let mut ws = connect(port);
    let channels = handshake(&mut ws);
    Replaying {
        trace,
        process,
        ws,
        channels,
    }
}

#[test]
fn a_replay_of_a_file_without_the_scene_draws_it_from_the_records() {
    let mut t = setup("live-redraw");
    let Replaying {
        trace,
        process: replay,
        mut ws,
        channels,
    } = record_and_replay(&mut t, &[], "4");
    assert!(file_scenes(&trace).is_empty(), "recorded without --scene");
    assert_eq!(channels["/scene"]["schemaName"], "foxglove.SceneUpdate");
    assert_eq!(
        channels["/transforms"]["schemaName"],
        "foxglove.FrameTransforms"
    );
    subscribe(&mut ws, &channels, &["/scene", "/transforms"]);
    // Playback starts with the first subscription, so the other may miss tick 0; a
    // subscription is answered with a keyframe (the first tick's, or the next drawing's):
    // every robot. The transforms put each robot's frame where the file's `/robots` has it
    // at the same tick.
    let (mut whole, mut tf) = (false, None);
    while !whole || tf.is_none() {
        let (sub, time, data) = next_data(&mut ws);
        match sub {
            1 => whole |= robot_entities(&data) == 4,
            _ => tf = tf.or(Some((time, data))),
        }
    }
    let (time, data) = tf.unwrap();
    let tf = swarmlab_trace::scene::decode_transforms(&data).unwrap();
    let tick = time / 10_000_000;
    let file = swarmlab_trace::read::read_trace(&trace).unwrap();
    let at_tick = file.robots.iter().find(|r| r.tick.0 == tick).unwrap();
    assert_eq!(tf.transforms.len(), 4);
    for (f, r) in tf.transforms.iter().zip(&at_tick.robots) {
        assert_eq!(f.child_frame_id, format!("robot_{}", r.id));
        let at = f.translation.unwrap();
        assert!((at.x - r.x as f64).abs() < 1e-3 && (at.y - r.y as f64).abs() < 1e-3);
    }
    let out = t.wait(replay, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn a_replay_serves_the_files_own_messages() {
    let mut t = setup("live-replay");
    let Replaying {
        trace,
        process: replay,
        mut ws,
        channels,
    } = record_and_replay(&mut t, &["--scene"], "2");
    subscribe(&mut ws, &channels, &["/scene"]);
    // Playback starts with the subscription: the first scene is the file's first, a
    // keyframe with every robot, byte for byte.
    let (_, time, data) = next_data(&mut ws);
    let file = file_scenes(&trace);
    assert_eq!((time, &data), (file[0].0, &file[0].1));
    assert_eq!(robot_entities(&data), 4);
    let (_, time, data) = next_data(&mut ws);
    assert_eq!((time, &data), (file[1].0, &file[1].1));
    let out = t.wait(replay, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("to 1 viewer"), "{}", stderr(&out));
}

#[test]
fn a_viewer_that_never_reads_does_not_hold_the_run() {
    let mut t = setup("live-stall");
    let port = free_port();
    let mut cmd = t.swarm_run();
    cmd.args(["--robots", "20", "--agents", "2", "--steps", "6000"])
        .args(["--no-record", "--json", "--quiet"])
        .args(["--live", &format!("127.0.0.1:{port}")]);
    let run = t.spawn(cmd);
    let mut ws = connect(port);
    let channels = handshake(&mut ws);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    subscribe(&mut ws, &channels, &topics);
    // From here on the client reads nothing; the run must end all the same.
    let out: Output = t.wait(run, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["ticks"], 6000, "{v}");
    let live = &v["live"];
    assert!(live["ticks_served"].as_u64().unwrap() > 0, "{live}");
    assert!(live["ticks_dropped"].is_u64(), "{live}");
    drop(ws);
}

#[test]
fn realtime_paces_a_run_without_a_live_view_to_its_end() {
    let mut t = setup("live-realtime");
    let mut cmd = t.swarm_run();
    cmd.args(["--robots", "4", "--agents", "1", "--steps", "200"])
        .args(["--no-record", "--json", "--quiet", "--realtime", "20"]);
    let out = t.output(cmd, LIMIT);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["ticks"], 200, "{v}");
    assert!(v.get("live").is_none(), "{v}");
}

#[test]
fn bad_addresses_taken_ports_and_a_replay_without_live_are_refused() {
    let mut t = setup("live-bad");
    for bad in ["nonsense", "127.0.0.1:99999", "example.org:80"] {
        let mut cmd = t.swarm_run();
        cmd.args(["--steps", "10", "--no-record", "--live", bad]);
        let out = t.output(cmd, LIMIT);
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains(bad), "{bad}: {}", stderr(&out));
    }
    let mut cmd = t.swarm_run();
    cmd.args(["--steps", "10", "--no-record", "--realtime", "0"]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));

    // A port something else holds: a clear error, nothing started.
    let holder = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = holder.local_addr().unwrap().port();
    let mut cmd = t.swarm_run();
    cmd.args([
        "--steps",
        "10",
        "--no-record",
        "--agents",
        "1",
        "--robots",
        "2",
    ])
    .args(["--live", &format!("127.0.0.1:{port}")]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("cannot serve the live view"), "{err}");
    assert!(err.contains(&port.to_string()), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let mut cmd = t.swarm();
    cmd.args(["replay", "x.mcap"]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--live"), "{}", stderr(&out));

    // Not a trace: a clear error, not a server.
    std::fs::write(t.path("not.mcap"), b"hello").unwrap();
    let mut cmd = t.swarm();
    cmd.args(["replay", "not.mcap", "--live", &free_port().to_string()]);
    let out = t.output(cmd, LIMIT);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("not.mcap"), "{}", stderr(&out));
}

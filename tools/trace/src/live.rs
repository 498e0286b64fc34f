//! [`LiveEncoder`]: a run's messages for a live viewer, tick by tick, with no I/O: the same
//! topics, schemas and bytes as a trace file's, from the file's own [`TickEncoder`] on the
//! same schedule. Two things differ, both because a viewer comes and goes: a topic nobody
//! watches is not encoded, and [`LiveEncoder::restart`] (a viewer subscribed) makes the next
//! tick encode as a file's first tick does (every event message, the pucks, a keyframe), so
//! a viewer that joins has the whole scene at once.

pub use crate::encode::slot;
use crate::encode::TickEncoder;
use crate::writer::{RecorderOptions, TickSample};
use swarmlab_protocol::Config;

/// The schema name, schema encoding and schema data of each topic, in
/// [`crate::TOPICS`] order: the same as a trace file's channels.
pub fn schemas() -> [(&'static str, &'static str, Vec<u8>); 5] {
    use crate::schema;
    let ours = schema::swarmlab_descriptor_set();
    [
        (schema::ROBOTS, schema::SCHEMA_ENCODING, ours.clone()),
        (schema::PUCKS, schema::SCHEMA_ENCODING, ours.clone()),
        (schema::EVENTS, schema::SCHEMA_ENCODING, ours),
        (schema::SCENE, schema::SCHEMA_ENCODING, schema::scene()),
        (
            schema::TRANSFORMS,
            schema::SCHEMA_ENCODING,
            schema::transforms(),
        ),
    ]
}

/// Encodes ticks into live messages; allocates nothing per tick once the swarm's messages
/// have their size.
pub struct LiveEncoder {
    ticks: TickEncoder,
}

impl LiveEncoder {
    /// An encoder for a run of `config`, scheduled as a trace file with the default
    /// [`RecorderOptions`].
    pub fn new(config: &Config) -> LiveEncoder {
        LiveEncoder {
            ticks: TickEncoder::new(
                config.arena_radius,
                config.robots as usize,
                config.pucks as usize,
                RecorderOptions::default(),
            ),
        }
    }

    /// The next tick is encoded as a file's first tick: the events message even when empty,
    /// the pucks, and a keyframe of the scene (every entity).
    pub fn restart(&mut self) {
        self.ticks.restart();
    }

    /// Encodes tick `s`, calling `emit(slot, log_time_ns, bytes)` for each message, in the
    /// order a trace file has them; a topic whose `wanted` entry (by [`slot`]) is false is
    /// neither encoded nor emitted. A tick not after the last one is ignored.
    pub fn encode_tick(
        &mut self,
        s: &TickSample<'_>,
        wanted: [bool; 5],
        emit: impl FnMut(usize, u64, &[u8]),
    ) {
        self.ticks.encode_tick_to(s, wanted, emit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::writer::{RunEnd, TraceMeta, TraceWriter, TICK_NS};
    use crate::TOPICS;
    use std::io::Cursor;
    use swarmlab_protocol::{
        Color, PuckRecord, RobotRecord, Scenario, Tick, TraceEvent, TraceEventKind,
    };

    fn config() -> Config {
        Scenario {
            robots: Some(5),
            pucks: Some(4),
            ..Scenario::default()
        }
        .validate()
        .unwrap()
    }

    /// A made-up run: robots circle, one changes colour every 37 ticks, a puck moves every
    /// 13 ticks with a grasp event.
    fn ticks(n: u64) -> Vec<(Vec<RobotRecord>, Vec<PuckRecord>, Vec<TraceEvent>)> {
        (0..n)
            .map(|t| {
                let robots = (0..5u32)
                    .map(|i| RobotRecord {
                        x: (t as f64 * 0.01 + i as f64).cos() * 3.0,
                        y: (t as f64 * 0.01 + i as f64).sin() * 3.0,
                        heading: t as f64 * 0.01,
                        robot: i,
                        color: if (t / 37 + i as u64).is_multiple_of(2) {
                            Color::Red.to_wire()
                        } else {
                            Color::Green.to_wire()
                        },
                        online: 1,
                        ..RobotRecord::default()
                    })
                    .collect();
                let pucks = (0..4u32)
                    .map(|k| PuckRecord {
                        id: k + 4 * (t / 13) as u32,
                        color: Color::Red.to_wire(),
                        x: k as f32 + (t / 13) as f32 * 0.25,
                        y: 1.0,
                        ..PuckRecord::default()
                    })
                    .collect();
                let events = if t.is_multiple_of(13) && t > 0 {
                    vec![TraceEvent {
                        kind: TraceEventKind::Grasp as u8,
                        robot: 1,
                        ..TraceEvent::default()
                    }]
                } else {
                    Vec::new()
                };
                (robots, pucks, events)
            })
            .collect()
    }

    fn sample<'a>(
        t: u64,
        x: &'a (Vec<RobotRecord>, Vec<PuckRecord>, Vec<TraceEvent>),
    ) -> TickSample<'a> {
        TickSample {
            seq: t,
            tick: Tick(t),
            robots: &x.0,
            pucks: Some(&x.1),
            events: Some(&x.2),
        }
    }

    type Messages = Vec<(String, u64, Vec<u8>)>;

    fn live(data: &[(Vec<RobotRecord>, Vec<PuckRecord>, Vec<TraceEvent>)]) -> Messages {
        let mut enc = LiveEncoder::new(&config());
        let mut out = Vec::new();
        for (t, x) in data.iter().enumerate() {
            enc.encode_tick(&sample(t as u64, x), [true; 5], |slot, time, bytes| {
                out.push((TOPICS[slot].to_string(), time, bytes.to_vec()))
            });
        }
        out
    }

    #[test]
    fn live_messages_are_the_files_messages() {
        let data = ticks(350);
        let meta = TraceMeta {
            config: config(),
            scenario_source: "test".into(),
            engine: "in-process".into(),
            resumed: false,
            started_utc: "2026-06-15T04:30:00Z".into(),
        };
        // A file with the scene, which the live view always draws.
        let options = RecorderOptions {
            scene: true,
            ..RecorderOptions::default()
        };
        let mut w = TraceWriter::new(Cursor::new(Vec::new()), &meta, options).unwrap();
        for (t, x) in data.iter().enumerate() {
            w.write_tick(&sample(t as u64, x)).unwrap();
        }
        let (_, out) = w.finish(&RunEnd::default()).unwrap();
        let bytes = out.into_inner();
        let file: Messages = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.log_time, m.data.into_owned())
            })
            .collect();
        let live = live(&data);
        // The file may draw its last tick once more when it is finished; the rest is equal,
        // message for message, byte for byte.
        assert!(live.len() > 350 + 70, "{}", live.len());
        assert_eq!(&file[..live.len()], &live[..]);
        // The schemas are the file's.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        for (topic, (name, encoding, data)) in TOPICS.iter().zip(schemas()) {
            let channel = summary
                .channels
                .values()
                .find(|c| c.topic == *topic)
                .unwrap();
            let schema = channel.schema.as_ref().unwrap();
            assert_eq!(
                (schema.name.as_str(), schema.encoding.as_str()),
                (name, encoding)
            );
            assert_eq!(&schema.data[..], &data[..]);
        }
    }

    #[test]
    fn a_restart_draws_every_robot_and_unwatched_topics_are_not_encoded() {
        let data = ticks(30);
        let mut enc = LiveEncoder::new(&config());
        let mut scenes = Vec::new();
        let wanted = [false, false, false, true, false];
        for (t, x) in data.iter().enumerate().take(25) {
            if t == 23 {
                enc.restart();
            }
            enc.encode_tick(&sample(t as u64, x), wanted, |slot, time, bytes| {
                assert_eq!(slot, slot::SCENE);
                scenes.push((time / TICK_NS, crate::scene::decode_scene(bytes).unwrap()));
            });
        }
        let ticks: Vec<u64> = scenes.iter().map(|(t, _)| *t).collect();
        // Tick 0 is a keyframe; 10 has nothing new to draw, 20 the pucks changed at 13; 23
        // is the restart, off the scene's clock.
        assert_eq!(ticks, [0, 20, 23]);
        let (_, keyframe) = scenes.last().unwrap();
        let robots = keyframe
            .entities
            .iter()
            .filter(|e| e.id.starts_with("robot_"))
            .count();
        assert_eq!(robots, 5);
    }
}

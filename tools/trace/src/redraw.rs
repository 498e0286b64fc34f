//! [`SceneRedraw`]: the Foxglove scene (`/scene`, `/transforms`) of a trace file that holds
//! none (a file is recorded without it unless asked, `swarm record --scene`), drawn from the
//! file's own `/robots` and `/pucks` messages as they are read, on the trace's schedule (the
//! same [`TickEncoder`] as a file with the scene): `swarm replay --live` serves it beside the
//! file's topics. The drawing is of the file's numbers (millimetres, milliradians), so it
//! matches a recorded scene to within a millimetre, not to the byte.

use crate::encode::{slot, TickEncoder};
use crate::proto;
use crate::writer::{RecorderOptions, TickSample, TICK_NS};
use prost::Message;
use swarmlab_protocol::{PuckRecord, RobotRecord, Tick};

/// A message the redraw could not read.
#[derive(Debug, thiserror::Error)]
#[error("{topic} message at tick {tick} does not decode: {source}")]
pub struct RedrawError {
    /// Its topic.
    pub topic: &'static str,
    /// The tick of its log time.
    pub tick: u64,
    /// The decoder's error, or the ragged column of a `/robots` message.
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

/// Draws the scene of a trace from its messages, tick by tick.
pub struct SceneRedraw {
    ticks: TickEncoder,
    robots: Vec<RobotRecord>,
    pucks: Option<Vec<PuckRecord>>,
    /// The tick whose messages are being read, and whether its `/robots` came.
    tick: Option<u64>,
    have_robots: bool,
}

/// `/scene` and `/transforms` only.
const WANTED: [bool; 5] = {
    let mut w = [false; 5];
    w[slot::SCENE] = true;
    w[slot::TRANSFORMS] = true;
    w
};

fn metres(k: i32) -> f64 {
    k as f64 / 1000.0
}

impl SceneRedraw {
    /// A redraw for an arena of `arena_radius` metres.
    pub fn new(arena_radius: f64) -> SceneRedraw {
        SceneRedraw {
            ticks: TickEncoder::new(arena_radius, 0, 0, RecorderOptions::default()),
            robots: Vec::new(),
            pucks: None,
            tick: None,
            have_robots: false,
        }
    }

    /// The next tick drawn is drawn whole (a keyframe), for a viewer that just subscribed.
    pub fn restart(&mut self) {
        self.ticks.restart();
    }

    /// Call before a message of the file at `log_time` is played: when it belongs to a later
    /// tick than the messages read so far, that tick is over and its scene is drawn
    /// (`emit(slot, log_time, bytes)`, slots of [`crate::encode::slot`]).
    pub fn before(&mut self, log_time: u64, emit: impl FnMut(usize, u64, &[u8])) {
        let tick = log_time / TICK_NS;
        if self.tick.is_some_and(|t| tick > t) {
            self.draw(emit);
        }
    }

    /// Reads a message of the file: `/robots` and `/pucks` are kept for the tick's drawing,
    /// other topics are ignored.
    pub fn read(&mut self, topic: &str, log_time: u64, data: &[u8]) -> Result<(), RedrawError> {
        let tick = log_time / TICK_NS;
        let bad = |topic, source: Box<dyn std::error::Error + Send + Sync>| RedrawError {
            topic,
            tick,
            source,
        };
        match topic {
            "/robots" => {
                let m = proto::Robots::decode(data).map_err(|e| bad("/robots", e.into()))?;
                // A ragged message is refused, as the reader refuses it.
                let n = m.robots().map_err(|e| bad("/robots", e.into()))?;
                self.robots.clear();
                self.robots.extend((0..n).map(|i| RobotRecord {
                    robot: m.id[i],
                    x: metres(m.x_mm[i]),
                    y: metres(m.y_mm[i]),
                    heading: metres(m.heading_mrad[i]),
                    color: proto::color_from(m.color[i]).to_wire(),
                    online: u8::from(m.online[i]),
                    ..RobotRecord::default()
                }));
                self.have_robots = true;
            }
            "/pucks" => {
                let m = proto::Pucks::decode(data).map_err(|e| bad("/pucks", e.into()))?;
                let pucks = self.pucks.get_or_insert_with(Vec::new);
                pucks.clear();
                pucks.extend(m.pucks.iter().map(|p| PuckRecord {
                    id: p.id,
                    color: proto::color_from(p.color).to_wire(),
                    pad: [0; 3],
                    x: metres(p.x_mm) as f32,
                    y: metres(p.y_mm) as f32,
                }));
            }
            _ => return Ok(()),
        }
        self.tick = Some(tick);
        Ok(())
    }

    /// The file ended: draws its last tick, and the final state as a file with the scene
    /// ends (the last tick always drawn).
    pub fn finish(&mut self, mut emit: impl FnMut(usize, u64, &[u8])) {
        self.draw(&mut emit);
        self.ticks.encode_last_to(emit);
    }

    /// Draws the tick read so far (when its robots came).
    fn draw(&mut self, emit: impl FnMut(usize, u64, &[u8])) {
        let Some(tick) = self.tick.take() else {
            return;
        };
        if !std::mem::take(&mut self.have_robots) {
            return;
        }
        let sample = TickSample {
            seq: tick,
            tick: Tick(tick),
            robots: &self.robots,
            pucks: self.pucks.as_deref(),
            events: None,
        };
        self.ticks.encode_tick_to(&sample, WANTED, emit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::writer::{RunEnd, TraceMeta, TraceWriter};
    use crate::TOPICS;
    use std::io::Cursor;
    use swarmlab_protocol::{Color, Scenario};

    /// A made-up run of 3 robots and 2 pucks over `n` ticks, written with `options`.
    fn file(n: u64, options: RecorderOptions) -> Vec<u8> {
        let config = Scenario {
            robots: Some(3),
            pucks: Some(2),
            ..Scenario::default()
        }
        .validate()
        .unwrap();
        let meta = TraceMeta {
            config,
            scenario_source: "test".into(),
            engine: "in-process".into(),
            resumed: false,
            started_utc: "2026-06-15T04:30:00Z".into(),
        };
        let mut w = TraceWriter::new(Cursor::new(Vec::new()), &meta, options).unwrap();
        for t in 0..n {
            // Positions on whole millimetres and headings on whole milliradians, so the file's
            // numbers are the world's and the two drawings agree to the byte.
            let robots: Vec<RobotRecord> = (0..3u32)
                .map(|i| RobotRecord {
                    robot: i,
                    x: (t as i64 * 3 + i as i64 * 1000) as f64 / 1000.0,
                    y: -(i as f64),
                    heading: (t as i64 * 7 % 3000) as f64 / 1000.0,
                    color: if (t / 40 + i as u64).is_multiple_of(2) {
                        Color::Red.to_wire()
                    } else {
                        Color::Green.to_wire()
                    },
                    online: u8::from(!(i == 2 && t > 120)),
                    ..RobotRecord::default()
                })
                .collect();
            let pucks: Vec<PuckRecord> = (0..2u32)
                .map(|k| PuckRecord {
                    id: k + 2 * (t / 33) as u32,
                    color: Color::Green.to_wire(),
                    pad: [0; 3],
                    x: k as f32 + (t / 33) as f32 * 0.25,
                    y: 0.5,
                })
                .collect();
            w.write_tick(&TickSample {
                seq: t,
                tick: Tick(t),
                robots: &robots,
                pucks: Some(&pucks),
                events: Some(&[]),
            })
            .unwrap();
        }
        w.finish(&RunEnd::default()).unwrap().1.into_inner()
    }

    type Messages = Vec<(String, u64, Vec<u8>)>;

    fn messages(bytes: &[u8], topics: &[&str]) -> Messages {
        mcap::MessageStream::new(bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .filter(|m| topics.contains(&m.channel.topic.as_str()))
            .map(|m| (m.channel.topic.clone(), m.log_time, m.data.into_owned()))
            .collect()
    }

    #[test]
    fn a_file_without_the_scene_is_drawn_as_a_file_with_it() {
        let with = file(
            257,
            RecorderOptions {
                scene: true,
                ..RecorderOptions::default()
            },
        );
        let without = file(257, RecorderOptions::default());
        assert!(messages(&without, &["/scene", "/transforms"]).is_empty());

        let mut redraw = SceneRedraw::new(Scenario::default().validate().unwrap().arena_radius);
        let mut drawn: Messages = Vec::new();
        let mut keep = |slot: usize, t: u64, b: &[u8]| {
            drawn.push((TOPICS[slot].to_string(), t, b.to_vec()));
        };
        for (topic, t, data) in messages(&without, &TOPICS) {
            redraw.before(t, &mut keep);
            redraw.read(&topic, t, &data).unwrap();
        }
        redraw.finish(&mut keep);
        assert_eq!(drawn, messages(&with, &["/scene", "/transforms"]));
    }

    #[test]
    fn a_message_that_does_not_decode_is_an_error_naming_it() {
        let mut redraw = SceneRedraw::new(5.0);
        let e = redraw.read("/robots", 3 * TICK_NS, &[0xff]).unwrap_err();
        assert_eq!((e.topic, e.tick), ("/robots", 3));
        assert!(e.to_string().starts_with("/robots message at tick 3"));
        redraw
            .read("/events", 0, &[0xff])
            .expect("other topics are not read");
    }
}

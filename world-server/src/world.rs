//! The arena and its step: robots, pucks, the colour schedule, grasps and motion with
//! collisions. Pure: no IPC, no clock, only the world's seeded stream. The same `World` runs
//! in the world-server process, in the in-process engine, in tests and in benchmarks.

use crate::events::{EventSink, Rejection, WorldEvent};
use crate::geometry::{point_in_disc, travel_to_disc, travel_to_wall, unit, wrap_angle, Vec2};
use rand::Rng;
use services::color::initial_color;
use services::consts::{GRASP_DISTANCE, MAX_SPEED, PUCK_WALL_MARGIN, ROBOT_RADIUS};
use services::seed::{world_stream, SimRng};
use services::{Behaviour, Color, Config, ModelReport, PuckId, RobotCommand, RobotId, Schedule};
use std::f64::consts::PI;

/// Gap kept between robots when they are placed at the start, metres.
const PLACEMENT_GAP: f64 = 0.05;
/// Travel is cut this much short of a contact, so rounding never makes discs overlap.
const CONTACT_SLACK: f64 = 1e-9;

/// One robot's state as the world keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Centre, metres from the arena centre.
    pub pos: Vec2,
    /// Heading, radians in (−π, π].
    pub heading: f64,
    /// The colour it forages.
    pub color: Color,
    /// False once its agent is gone: it stays where it is, an obstacle.
    pub online: bool,
    /// Distance travelled so far, metres.
    pub odometry: f64,
    /// Whether an IR sensor saw an obstacle in this tick's frame.
    pub blocked: bool,
    /// Pucks foraged `[red, green]`.
    pub foraged: [u32; 2],
    /// Colour changes to `[red, green]`.
    pub changes_to: [u32; 2],
    /// Commands refused.
    pub rejected: u32,
    /// Ticks without a command from its agent (deadline missed).
    pub missed: u32,
    /// The model internals of its latest accepted command.
    pub report: ModelReport,
    /// The behaviour of the command applied in the latest step (`Idle` for none).
    pub behaviour: Behaviour,
}

impl Robot {
    /// A robot at `pos` with `heading` and `color`, online, with nothing counted yet.
    pub fn at(pos: Vec2, heading: f64, color: Color) -> Robot {
        Robot {
            pos,
            heading,
            color,
            online: true,
            odometry: 0.0,
            blocked: false,
            foraged: [0; 2],
            changes_to: [0; 2],
            rejected: 0,
            missed: 0,
            report: ModelReport::default(),
            behaviour: Behaviour::Idle,
        }
    }
}

/// A puck on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Puck {
    /// Its id; a replacement gets a new one.
    pub id: u32,
    /// Position, metres from the arena centre.
    pub pos: Vec2,
    /// Its colour.
    pub color: Color,
}

/// Running statistics for the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Stats {
    /// Per schedule phase: sum over its ticks of the share of red robots.
    pub red_share_sum: Vec<f64>,
    /// Per schedule phase: ticks counted.
    pub phase_ticks: Vec<u64>,
    /// Commands refused, per [`Rejection::ALL`] index.
    pub rejections: [u64; Rejection::ALL.len()],
}

/// The world state.
pub struct World {
    config: Config,
    tick: u64,
    robots: Vec<Robot>,
    pucks: Vec<Puck>,
    next_puck_id: u32,
    rng: SimRng,
    stats: Stats,
    digest: blake3::Hasher,
}

/// Why a world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// Random placement found no free spot for a robot.
    #[error("could not place robot {robot} without overlap after {attempts} attempts")]
    Placement {
        /// The robot that did not fit.
        robot: u32,
        /// Attempts made.
        attempts: u32,
    },
}

impl World {
    /// Places robots and pucks at random from the config's seed.
    pub fn new(config: &Config) -> Result<World, WorldError> {
        let mut rng = world_stream(config.seed);
        let radius = config.arena_radius;
        let mut robots: Vec<Robot> = Vec::with_capacity(config.robots as usize);
        let free = radius - ROBOT_RADIUS - PLACEMENT_GAP;
        let min_gap = 2.0 * ROBOT_RADIUS + PLACEMENT_GAP;
        const ATTEMPTS: u32 = 100_000;
        for id in 0..config.robots {
            let mut placed = None;
            for _ in 0..ATTEMPTS {
                let p = point_in_disc(free, rng.random(), rng.random());
                if robots.iter().all(|r| (r.pos - p).norm() >= min_gap) {
                    placed = Some(p);
                    break;
                }
            }
            let pos = placed.ok_or(WorldError::Placement {
                robot: id,
                attempts: ATTEMPTS,
            })?;
            let heading = wrap_angle(rng.random_range(-PI..PI));
            robots.push(Robot::at(pos, heading, initial_color(id, config.robots)));
        }
        let red = red_count(config.pucks, config.schedule.phases()[0].red_share);
        let mut world = World {
            config: config.clone(),
            tick: 0,
            robots,
            pucks: Vec::with_capacity(config.pucks as usize),
            next_puck_id: 0,
            rng,
            stats: Stats {
                red_share_sum: vec![0.0; config.schedule.phases().len()],
                phase_ticks: vec![0; config.schedule.phases().len()],
                ..Stats::default()
            },
            digest: blake3::Hasher::new(),
        };
        for i in 0..config.pucks {
            let color = if i < red { Color::Red } else { Color::Green };
            let puck = world.new_puck(color);
            world.pucks.push(puck);
        }
        Ok(world)
    }

    /// A world in a given state, for tests and benchmarks: `robots` and `pucks` replace the
    /// random placement; the seed still drives replacements.
    pub fn from_parts(config: &Config, robots: Vec<Robot>, pucks: Vec<Puck>) -> World {
        let mut world = World::new(&Config {
            robots: robots.len() as u32,
            agents: 1,
            pucks: 0,
            ..config.clone()
        })
        .expect("an empty placement always succeeds");
        world.config.pucks = pucks.len() as u32;
        world.next_puck_id = pucks.iter().map(|p| p.id + 1).max().unwrap_or(0);
        world.robots = robots;
        world.pucks = pucks;
        world
    }

    fn new_puck(&mut self, color: Color) -> Puck {
        let pos = point_in_disc(
            self.config.arena_radius - PUCK_WALL_MARGIN,
            self.rng.random(),
            self.rng.random(),
        );
        let id = self.next_puck_id;
        self.next_puck_id = self.next_puck_id.wrapping_add(1);
        Puck { id, pos, color }
    }

    /// The validated scenario.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The next tick to be stepped (ticks done so far).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Whether every tick of the run has been stepped.
    pub fn finished(&self) -> bool {
        self.tick >= self.config.steps
    }

    /// The robots, in id order.
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }

    /// The pucks on the floor.
    pub fn pucks(&self) -> &[Puck] {
        &self.pucks
    }

    /// Running statistics.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.config.schedule
    }

    /// Hex digest of the state after every tick stepped so far.
    pub fn digest_hex(&self) -> String {
        self.digest.finalize().to_hex().to_string()
    }

    /// Share of robots currently foraging red.
    pub fn red_robot_share(&self) -> f64 {
        let red = self.robots.iter().filter(|r| r.color == Color::Red).count();
        red as f64 / self.robots.len().max(1) as f64
    }

    /// Takes robot `id` offline (its agent is gone) or back online.
    pub fn set_online(&mut self, id: RobotId, online: bool) {
        if let Some(r) = self.robots.get_mut(id.index()) {
            r.online = online;
        }
    }

    /// Counts a tick in which robot `id` got no command in time.
    pub fn count_missed(&mut self, id: RobotId) {
        if let Some(r) = self.robots.get_mut(id.index()) {
            r.missed += 1;
        }
    }

    pub(crate) fn robots_mut(&mut self) -> &mut [Robot] {
        &mut self.robots
    }

    /// Advances one tick: applies `commands` (one per robot, in robot-id order), then moves
    /// to the next schedule phase if one starts. A command that fails validation is
    /// reported and replaced by a null command.
    pub fn step(&mut self, commands: &[RobotCommand], events: &mut impl EventSink) {
        assert_eq!(
            commands.len(),
            self.robots.len(),
            "one command per robot, in robot-id order"
        );
        let tick = self.tick;
        for (i, cmd) in commands.iter().enumerate() {
            self.robots[i].behaviour = Behaviour::Idle;
            if !self.robots[i].online {
                continue;
            }
            let id = RobotId(i as u32);
            match self.validate(id, cmd) {
                Ok(color) => self.apply(id, cmd, color, events),
                Err(reason) => {
                    self.robots[i].rejected += 1;
                    let slot = Rejection::ALL
                        .iter()
                        .position(|r| *r == reason)
                        .unwrap_or(0);
                    self.stats.rejections[slot] += 1;
                    events.event(WorldEvent::Rejected {
                        tick,
                        robot: id,
                        reason,
                    });
                }
            }
        }
        self.tick += 1;
        self.account(tick);
        if let Some(phase) = self
            .config
            .schedule
            .phases()
            .iter()
            .find(|p| p.start == self.tick && self.tick < self.config.steps)
            .copied()
        {
            let recolored = self.rebalance(phase.red_share, events);
            events.event(WorldEvent::ScheduleChange {
                tick: self.tick,
                red_share: phase.red_share,
                recolored,
            });
        }
        self.fold_digest();
    }

    /// Checks a command against the robot's state; returns its colour.
    fn validate(&self, id: RobotId, cmd: &RobotCommand) -> Result<Color, Rejection> {
        if cmd.tick != self.tick {
            return Err(Rejection::WrongTick);
        }
        if cmd.robot != id.0 {
            return Err(Rejection::WrongRobot);
        }
        if !cmd.turn.is_finite() || !cmd.speed.is_finite() {
            return Err(Rejection::NotFinite);
        }
        if (cmd.speed as f64).abs() > MAX_SPEED + 1e-6 {
            return Err(Rejection::SpeedOutOfRange);
        }
        if (cmd.turn as f64).abs() > PI + 1e-6 {
            return Err(Rejection::TurnOutOfRange);
        }
        let color = Color::from_wire(cmd.color).ok_or(Rejection::UnknownColor)?;
        if cmd.grasp != PuckId::NONE {
            let robot = &self.robots[id.index()];
            let puck = self
                .pucks
                .iter()
                .find(|p| p.id == cmd.grasp)
                .ok_or(Rejection::NoSuchPuck)?;
            if (puck.pos - robot.pos).norm() >= GRASP_DISTANCE {
                return Err(Rejection::PuckTooFar);
            }
            if puck.color != color {
                return Err(Rejection::PuckWrongColor);
            }
            if robot.blocked {
                return Err(Rejection::GraspWhileAvoiding);
            }
        }
        Ok(color)
    }

    fn apply(
        &mut self,
        id: RobotId,
        cmd: &RobotCommand,
        color: Color,
        events: &mut impl EventSink,
    ) {
        let tick = self.tick;
        let i = id.index();
        self.robots[i].behaviour = Behaviour::from_wire(cmd.behaviour);
        if self.robots[i].behaviour != Behaviour::Idle {
            self.robots[i].report = cmd.report;
        }
        let from = self.robots[i].color;
        if color != from {
            self.robots[i].color = color;
            self.robots[i].changes_to[color.index()] += 1;
            events.event(WorldEvent::ColorChange {
                tick,
                robot: id,
                from,
                to: color,
            });
        }
        if cmd.grasp != PuckId::NONE {
            // Validated above: the puck exists, is in reach and of the robot's colour. A puck
            // taken earlier in this step has been replaced and its id is gone (two robots
            // within reach of one puck are within IR range of each other, so this cannot
            // happen to a valid command).
            if let Some(slot) = self.pucks.iter().position(|p| p.id == cmd.grasp) {
                let taken = self.pucks[slot];
                let replacement = self.new_puck(taken.color);
                self.pucks[slot] = replacement;
                self.robots[i].foraged[taken.color.index()] += 1;
                events.event(WorldEvent::Grasp {
                    tick,
                    robot: id,
                    puck: PuckId(taken.id),
                    color: taken.color,
                    replacement: PuckId(replacement.id),
                    replacement_pos: replacement.pos,
                });
            }
        }
        self.move_robot(i, cmd.turn as f64, cmd.speed as f64);
    }

    /// Turns on the spot, then travels along the new heading as far as the wall and the
    /// other robots (at their positions so far this step) allow.
    fn move_robot(&mut self, i: usize, turn: f64, speed: f64) {
        let heading = wrap_angle(self.robots[i].heading + turn);
        self.robots[i].heading = heading;
        if speed == 0.0 {
            return;
        }
        let dir = if speed > 0.0 {
            unit(heading)
        } else {
            -unit(heading)
        };
        let want = speed.abs();
        let p = self.robots[i].pos;
        let wall = self.config.arena_radius - ROBOT_RADIUS;
        let mut allowed = want.min(travel_to_wall(&p, &dir, wall));
        let contact = 2.0 * ROBOT_RADIUS;
        let reach = want + contact;
        for (j, other) in self.robots.iter().enumerate() {
            if j == i || (other.pos - p).norm_squared() > reach * reach {
                continue;
            }
            allowed = allowed.min(travel_to_disc(&p, &dir, &other.pos, contact));
        }
        let travel = (allowed - CONTACT_SLACK).max(0.0);
        let robot = &mut self.robots[i];
        robot.pos += dir * travel;
        robot.odometry += travel;
    }

    /// Brings the puck population to the red share of a new phase at once: the fewest pucks
    /// change colour, chosen at random; each recoloured puck keeps its place and gets a new
    /// id (it is a new puck).
    fn rebalance(&mut self, red_share: f64, events: &mut impl EventSink) -> u32 {
        let target = red_count(self.config.pucks, red_share);
        let red = self.pucks.iter().filter(|p| p.color == Color::Red).count() as u32;
        let (from, to, n) = if red > target {
            (Color::Red, Color::Green, red - target)
        } else {
            (Color::Green, Color::Red, target - red)
        };
        let mut candidates: Vec<usize> = (0..self.pucks.len())
            .filter(|&k| self.pucks[k].color == from)
            .collect();
        for chosen in 0..n as usize {
            let pick = self.rng.random_range(chosen..candidates.len());
            candidates.swap(chosen, pick);
            let puck = &mut self.pucks[candidates[chosen]];
            let old = puck.id;
            puck.color = to;
            puck.id = self.next_puck_id;
            self.next_puck_id = self.next_puck_id.wrapping_add(1);
            events.event(WorldEvent::PuckRecolored {
                tick: self.tick,
                old: PuckId(old),
                new: PuckId(puck.id),
                color: to,
                pos: puck.pos,
            });
        }
        n
    }

    fn account(&mut self, tick: u64) {
        let phase = self.config.schedule.phase_of(tick);
        let share = self.red_robot_share();
        self.stats.red_share_sum[phase] += share;
        self.stats.phase_ticks[phase] += 1;
    }

    fn fold_digest(&mut self) {
        let h = &mut self.digest;
        h.update(&self.tick.to_le_bytes());
        for r in &self.robots {
            h.update(&r.pos.x.to_bits().to_le_bytes());
            h.update(&r.pos.y.to_bits().to_le_bytes());
            h.update(&r.heading.to_bits().to_le_bytes());
            h.update(&[r.color as u8, r.online as u8]);
        }
        for p in &self.pucks {
            h.update(&p.id.to_le_bytes());
            h.update(&p.pos.x.to_bits().to_le_bytes());
            h.update(&p.pos.y.to_bits().to_le_bytes());
            h.update(&[p.color as u8]);
        }
    }
}

/// Number of red pucks for a red share: `round(share × pucks)`.
pub fn red_count(pucks: u32, red_share: f64) -> u32 {
    ((red_share * pucks as f64).round() as u32).min(pucks)
}

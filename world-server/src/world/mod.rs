//! The arena and its step: robots, pucks, the colour schedule, grasps and motion with
//! collisions. Pure: no IPC, no clock, only the world's seeded stream. The same `World` runs
//! in the world-server process, in the in-process engine, in tests and in benchmarks.
//!
//! Neighbour searches (camera, IR, collisions, placement) go through uniform grids
//! ([`crate::grid`]) rebuilt after every step, and grasps find their puck through an id index,
//! so a tick costs O(robots + pucks). The brute-force scans they replace are kept as the
//! reference ([`World::set_brute_force`]); both give bit-identical states.
//!
//! The step's parts live beside it: motion with collisions ([`motion`]), the puck
//! population ([`pucks`]) and the state digest ([`digest`]).

mod digest;
mod motion;
mod pucks;

pub(crate) use motion::fast_wrap;
pub use pucks::red_count;

use crate::events::{EventSink, WorldEvent};
use crate::geometry::{point_in_disc, unit, wrap_angle, Vec2};
use crate::grid::{Aabb, Entry, Grid, IdIndex, PlacementGrid};
use rand::Rng;
use std::f64::consts::PI;
use swarmlab_protocol::color::initial_color;
use swarmlab_protocol::consts::{GRASP_DISTANCE, MAX_SPEED, ROBOT_RADIUS};
use swarmlab_protocol::seed::{world_stream, SimRng};
use swarmlab_protocol::summary::{red_share, PhaseShares};
use swarmlab_protocol::{
    Behaviour, Color, Config, ModelReport, PuckId, Rejection, RobotCommand, RobotId, Schedule,
};

/// Gap kept between robots when they are placed at the start, metres.
const PLACEMENT_GAP: f64 = 0.05;
/// Cell edge of the robot and puck grids, metres: a camera query covers about 3 × 3 cells.
pub(crate) const GRID_CELL: f64 = 2.5;
/// Margin added to every query box against rounding, metres.
pub(crate) const QUERY_MARGIN: f64 = 1e-6;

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
    /// The mean share of red robots per schedule phase, folded tick by tick.
    pub red_shares: PhaseShares,
    /// Commands refused, per [`Rejection::code`].
    pub rejections: [u64; Rejection::ALL.len()],
}

impl Entry for Puck {
    #[inline]
    fn pos(&self) -> Vec2 {
        self.pos
    }
}

/// What the robot grid keeps of a robot: what the camera reports and where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RobotEntry {
    /// Centre at the start of the step.
    pub pos: Vec2,
    /// Its id (index).
    pub id: u32,
    /// Its colour at the start of the step.
    pub color: Color,
}

impl Entry for RobotEntry {
    #[inline]
    fn pos(&self) -> Vec2 {
        self.pos
    }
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
    /// Every robot as it was at the start of the current step. Robots move only in
    /// [`World::step`], which rebuilds it at its end.
    robot_grid: Grid<RobotEntry>,
    /// Every puck; rebuilt at the end of a step in which a puck was replaced or recoloured.
    puck_grid: Grid<Puck>,
    pucks_changed: bool,
    /// Puck id → slot in `pucks`.
    puck_slots: IdIndex,
    /// False when two pucks share an id (only [`World::from_parts`] can make that): then
    /// every search scans, as the id index cannot tell them apart.
    unique_ids: bool,
    brute_force: bool,
    /// State bytes not yet folded into `digest`: ticks are gathered and hashed in batches
    /// of at least [`DIGEST_BATCH`] bytes, where BLAKE3 hashes many chunks at once.
    digest_buf: Vec<u8>,
    /// Scratch for [`World::sense_range`]: robot ids in grid order.
    pub(crate) sense_order: Vec<u32>,
    /// Per robot, a heading and its unit vector as `move_robot` last computed them, for the
    /// next frame (valid while the robot's heading is still that one).
    facing: Vec<(f64, Vec2)>,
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
        // Same test as scanning every placed robot for one closer than `min_gap`, through a
        // grid of the placed ones.
        let mut placed_grid = PlacementGrid::new(radius, min_gap, config.robots as usize);
        for id in 0..config.robots {
            let mut placed = None;
            for _ in 0..ATTEMPTS {
                let p = point_in_disc(free, rng.random(), rng.random());
                let near = Aabb::around(&p, min_gap + QUERY_MARGIN);
                if !placed_grid.any_in(&near, |q| (q - p).norm() < min_gap) {
                    placed = Some(p);
                    break;
                }
            }
            let pos = placed.ok_or(WorldError::Placement {
                robot: id,
                attempts: ATTEMPTS,
            })?;
            placed_grid.push(pos);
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
                red_shares: PhaseShares::new(&config.schedule),
                ..Stats::default()
            },
            digest: blake3::Hasher::new(),
            robot_grid: Grid::new(radius, GRID_CELL, 0),
            puck_grid: Grid::new(radius, GRID_CELL, 0),
            pucks_changed: false,
            puck_slots: IdIndex::default(),
            unique_ids: true,
            brute_force: false,
            digest_buf: Vec::new(),
            sense_order: Vec::new(),
            facing: Vec::new(),
        };
        for i in 0..config.pucks {
            let color = if i < red { Color::Red } else { Color::Green };
            let puck = world.new_puck(color);
            world.pucks.push(puck);
        }
        world.index_all();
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
        world.index_all();
        world
    }

    /// Sizes and fills the grids, the id index and the digest buffer for the current robots
    /// and pucks.
    fn index_all(&mut self) {
        let radius = self.config.arena_radius;
        self.robot_grid = Grid::new(radius, GRID_CELL, self.robots.len());
        self.puck_grid = Grid::new(radius, GRID_CELL, self.pucks.len());
        self.puck_slots = IdIndex::with_capacity(self.pucks.len());
        self.unique_ids = true;
        for (slot, p) in self.pucks.iter().enumerate() {
            self.unique_ids &= self.puck_slots.insert(p.id, slot);
        }
        let tick_bytes = 8 + 26 * self.robots.len() + 21 * self.pucks.len();
        self.digest_buf.reserve(digest::DIGEST_BATCH + tick_bytes);
        self.sense_order = Vec::with_capacity(self.robots.len());
        self.facing = self
            .robots
            .iter()
            .map(|r| (r.heading, unit(r.heading)))
            .collect();
        self.rebuild_robot_grid();
        self.rebuild_puck_grid();
    }

    fn rebuild_robot_grid(&mut self) {
        let robots = &self.robots;
        self.robot_grid.rebuild(robots.len(), |i| RobotEntry {
            pos: robots[i].pos,
            id: i as u32,
            color: robots[i].color,
        });
    }

    fn rebuild_puck_grid(&mut self) {
        let pucks = &self.pucks;
        self.puck_grid.rebuild(pucks.len(), |i| pucks[i]);
        self.pucks_changed = false;
    }

    /// Makes every neighbour search scan all robots and pucks instead of the grids: the
    /// O(robots × (robots + pucks)) reference that tests and benchmarks compare against. The
    /// state it produces is bit-identical to the grid's.
    pub fn set_brute_force(&mut self, on: bool) {
        self.brute_force = on;
    }

    /// Whether neighbour searches go through the grids (see [`World::set_brute_force`]).
    pub fn uses_grid(&self) -> bool {
        !self.brute_force && self.unique_ids
    }

    /// `unit(heading)` of robot `i`, from the last move when its heading is unchanged since.
    #[inline]
    pub(crate) fn facing(&self, i: usize) -> Vec2 {
        let (h, u) = self.facing[i];
        let heading = self.robots[i].heading;
        if h.to_bits() == heading.to_bits() {
            u
        } else {
            unit(heading)
        }
    }

    pub(crate) fn robot_grid(&self) -> &Grid<RobotEntry> {
        &self.robot_grid
    }

    pub(crate) fn puck_grid(&self) -> &Grid<Puck> {
        &self.puck_grid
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
        let mut h = self.digest.clone();
        h.update(&self.digest_buf);
        h.finalize().to_hex().to_string()
    }

    /// Share of robots currently foraging red.
    pub fn red_robot_share(&self) -> f64 {
        red_share(self.robots.iter().map(|r| r.color))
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

    /// Records whether robot `i`'s IR ring saw an obstacle in this tick's frame.
    pub(crate) fn set_blocked(&mut self, i: usize, blocked: bool) {
        self.robots[i].blocked = blocked;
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
                    self.stats.rejections[reason.code() as usize] += 1;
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
        self.rebuild_robot_grid();
        if self.pucks_changed {
            self.rebuild_puck_grid();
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
            let slot = self.puck_slot(cmd.grasp).ok_or(Rejection::NoSuchPuck)?;
            let puck = &self.pucks[slot];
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
            if let Some(slot) = self.puck_slot(cmd.grasp) {
                let taken = self.pucks[slot];
                let replacement = self.new_puck(taken.color);
                self.pucks[slot] = replacement;
                self.puck_slots.remove(taken.id);
                self.puck_slots.insert(replacement.id, slot);
                self.pucks_changed = true;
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

    /// Counts the red share of the state after the step of `tick` in its phase.
    fn account(&mut self, tick: u64) {
        let share = self.red_robot_share();
        self.stats
            .red_shares
            .add(&self.config.schedule, tick + 1, share);
    }
}

//! The in-process engine: the same `World` and `Controller` code as the processes, linked
//! into one loop with no IPC. It is the reference the multi-process runtime must match
//! digest for digest, and the baseline the benchmarks measure against. [`capture`] records
//! it as the same trace the world-server publishes.

pub mod capture;
pub mod offthread;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use swarmlab_protocol::RunSummary;
use swarmlab_protocol::{Config, RobotCommand, RobotFrame};
use swarmlab_robot_agent::controller::Controller;
use swarmlab_world_server::{summarise, EventSink, World, WorldError, WorldEvent};

/// The engine's state: a world and one controller per robot, with frame and command
/// buffers allocated once.
pub struct Engine {
    world: World,
    controllers: Vec<Controller>,
    frames: Vec<RobotFrame>,
    commands: Vec<RobotCommand>,
}

impl Engine {
    /// Builds the world and the controllers from the config's seed.
    pub fn new(config: &Config) -> Result<Engine, WorldError> {
        let world = World::new(config)?;
        let controllers = (0..config.robots)
            .map(|id| Controller::of_config(config, id))
            .collect();
        let n = config.robots as usize;
        Ok(Engine {
            world,
            controllers,
            frames: vec![RobotFrame::default(); n],
            commands: vec![RobotCommand::default(); n],
        })
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The controllers, in robot-id order.
    pub fn controllers(&self) -> &[Controller] {
        &self.controllers
    }

    /// One tick: sense every robot, let each controller decide, step the world.
    pub fn tick(&mut self, events: &mut impl EventSink) {
        for (i, (frame, (ctl, cmd))) in self
            .frames
            .iter_mut()
            .zip(self.controllers.iter_mut().zip(self.commands.iter_mut()))
            .enumerate()
        {
            self.world.sense(i as u32, frame);
            ctl.decide_into(frame, cmd);
        }
        self.world.step(&self.commands, events);
    }

    /// Runs every remaining tick (or until `stop`), calling `progress` now and then.
    pub fn run(
        &mut self,
        events: &mut impl EventSink,
        stop: Option<&AtomicBool>,
        mut progress: impl FnMut(&World),
    ) -> RunSummary {
        let started = Instant::now();
        let first = self.world.tick();
        while !self.world.finished() {
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                break;
            }
            self.tick(events);
            if self.world.tick().is_multiple_of(64) {
                progress(&self.world);
            }
        }
        let elapsed = started.elapsed().as_secs_f64();
        let ticks = (self.world.tick() - first) as f64;
        let tps = if elapsed > 0.0 { ticks / elapsed } else { 0.0 };
        summarise(&self.world, "in-process", 0, tps)
    }
}

impl Engine {
    /// Like [`Engine::run`], calling `after` with the world and the step's events once before
    /// the first tick (no events) and after every tick (the recorder's hook). An error from
    /// `after` stops the run and is returned.
    pub fn run_observed<E>(
        &mut self,
        stop: Option<&AtomicBool>,
        mut progress: impl FnMut(&World),
        mut after: impl FnMut(&World, &[WorldEvent]) -> Result<(), E>,
    ) -> Result<RunSummary, E> {
        let mut events: Vec<WorldEvent> = Vec::with_capacity(64);
        after(&self.world, &events)?;
        let started = Instant::now();
        let first = self.world.tick();
        while !self.world.finished() {
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                break;
            }
            events.clear();
            self.tick(&mut events);
            after(&self.world, &events)?;
            if self.world.tick().is_multiple_of(64) {
                progress(&self.world);
            }
        }
        let elapsed = started.elapsed().as_secs_f64();
        let ticks = (self.world.tick() - first) as f64;
        let tps = if elapsed > 0.0 { ticks / elapsed } else { 0.0 };
        Ok(summarise(&self.world, "in-process", 0, tps))
    }
}

/// Runs a whole scenario in-process and summarises it.
pub fn run_in_process(config: &Config) -> Result<RunSummary, WorldError> {
    let mut engine = Engine::new(config)?;
    Ok(engine.run(&mut swarmlab_world_server::NoEvents, None, |_| {}))
}

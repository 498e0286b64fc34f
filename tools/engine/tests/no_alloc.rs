//! The world allocates nothing per tick in steady state: sensing every robot and stepping
//! (grids rebuilt, pucks replaced, the digest folded) run on buffers sized at start-up.
//! A counting global allocator watches only the world's calls.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use swarmlab_protocol::{RobotCommand, RobotFrame, Scenario};
use swarmlab_robot_agent::Controller;
use swarmlab_world_server::{NoEvents, World};

struct Counting;

thread_local! {
    static WATCH: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if WATCH.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Allocations made by `f`.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    WATCH.with(|w| w.set(true));
    f();
    WATCH.with(|w| w.set(false));
    COUNT.with(Cell::get)
}

#[test]
fn steady_state_ticks_allocate_nothing() {
    for (robots, pucks, radius) in [(20, 50, 10.01), (500, 1250, 50.05)] {
        let cfg = Scenario {
            robots: Some(robots),
            pucks: Some(pucks),
            arena_radius: Some(radius),
            steps: Some(10_000),
            schedule: Some("0:0.3".into()),
            ..Scenario::default()
        }
        .validate()
        .unwrap();
        let mut world = World::new(&cfg).unwrap();
        let mut ctl: Vec<Controller> = (0..cfg.robots)
            .map(|id| Controller::of_config(&cfg, id))
            .collect();
        let n = robots as usize;
        let mut frames = vec![RobotFrame::default(); n];
        let mut commands = vec![RobotCommand::default(); n];
        let mut world_allocs = 0;
        let mut foraged_before = 0;
        for tick in 0..400 {
            let sensed = allocations(|| {
                if tick % 2 == 0 {
                    world.sense_all(&mut frames);
                } else {
                    for (i, f) in frames.iter_mut().enumerate() {
                        world.sense(i as u32, f);
                    }
                }
            });
            for ((c, f), cmd) in ctl.iter_mut().zip(&frames).zip(commands.iter_mut()) {
                c.decide_into(f, cmd);
            }
            let stepped = allocations(|| world.step(&commands, &mut NoEvents));
            if tick == 100 {
                foraged_before = foraged(&world);
            }
            if tick >= 100 {
                world_allocs += sensed + stepped;
            }
        }
        assert!(
            foraged(&world) > foraged_before,
            "{robots} robots: pucks were replaced during the watched ticks"
        );
        assert_eq!(world_allocs, 0, "{robots} robots: allocations in 300 ticks");
    }
}

fn foraged(w: &World) -> u32 {
    w.robots().iter().map(|r| r.foraged[0] + r.foraged[1]).sum()
}

#[test]
fn the_counter_counts() {
    let n = allocations(|| {
        let v: Vec<u64> = Vec::with_capacity(10);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
}

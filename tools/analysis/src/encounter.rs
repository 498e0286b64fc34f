//! Encounter rates: what the robots' cameras actually saw, shot by shot, and the share of red
//! among foraged pucks that those rates predict (the theory line of the paper's Fig. 7).
//!
//! The paper argues that a robot meets pucks of a colour in proportion to that colour's
//! share, and robots forage each colour in proportion to its share, so the red share of
//! foraged pucks is p²/(p² + q²) (15.5 % at 30 % red). Here each camera shot is replayed
//! from the trace: a shot is a tick where a robot's `shots` counter goes up; it was taken on
//! the frame of the state before that step (the robot's pose and the puck set at that tick,
//! the latter rebuilt from `/pucks`), with the world's camera geometry (centres within
//! [`CAMERA_RANGE`] and half of [`CAMERA_FOV`] of the heading, the [`CAMERA_MAX_PUCKS`]
//! closest). Per schedule phase it counts the pucks of each colour in view and the share of
//! shots that see at least one puck of a colour, by the colour of the robot, and compares
//! the measured red share of foraged pucks with:
//!
//! - `paper`: p²/(p² + q²);
//! - `linear`: ρp / (ρp + (1 − ρ)q), the paper's argument with the measured red-robot share
//!   ρ (a robot finds pucks at a rate proportional to their density);
//! - `encounter`: ρ·e_r / (ρ·e_r + (1 − ρ)·e_g), with e_c the measured share of shots (of
//!   all robots) that see at least one puck of colour c: a robot that sees one puck of its
//!   colour goes for it, so what counts is whether one is in view, not how many;
//! - `poisson`: the same with e_c = 1 − exp(−λ_c), λ_c = density of colour c × camera area
//!   (pucks uniform in the disc [`PUCK_WALL_MARGIN`] inside the wall): no trace data but ρ;
//! - `own`: the same with the rate at which robots of colour c see a puck of their own
//!   colour (which includes the pucks a robot is already approaching).

use crate::series::Series;
use serde::Serialize;
use swarmlab_protocol::consts::{CAMERA_FOV, CAMERA_MAX_PUCKS, CAMERA_RANGE, PUCK_WALL_MARGIN};
use swarmlab_protocol::{Color, Config, Model};
use swarmlab_trace::messages::{PuckJson, RobotJson};
use swarmlab_trace::read::Trace;

/// The area one camera shot covers: a 60° sector of 5 m radius (13.09 m²).
pub const CAMERA_AREA: f64 = CAMERA_FOV / 2.0 * CAMERA_RANGE * CAMERA_RANGE;

/// The angle `a` in (−π, π], as the world wraps bearings.
fn wrap(a: f64) -> f64 {
    let tau = 2.0 * std::f64::consts::PI;
    let mut a = a % tau;
    if a <= -std::f64::consts::PI {
        a += tau;
    } else if a > std::f64::consts::PI {
        a -= tau;
    }
    a
}

/// Pucks of each colour `[red, green]` a camera at (`x`, `y`) facing `heading` reports: the
/// world's test (centre within range and within half the field of view of the heading), at
/// most [`CAMERA_MAX_PUCKS`] of them, the closest first (ties by id).
pub fn in_view(x: f64, y: f64, heading: f64, pucks: &[PuckJson]) -> [u32; 2] {
    let mut seen: Vec<(f64, u32, Color)> = pucks
        .iter()
        .filter_map(|p| {
            let (dx, dy) = (p.x as f64 - x, p.y as f64 - y);
            let d2 = dx * dx + dy * dy;
            if d2 > CAMERA_RANGE * CAMERA_RANGE {
                return None;
            }
            let b = wrap(dy.atan2(dx) - heading);
            (b.abs() <= CAMERA_FOV / 2.0).then_some((d2, p.id, p.color))
        })
        .collect();
    seen.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut n = [0u32; 2];
    for (_, _, c) in seen.iter().take(CAMERA_MAX_PUCKS) {
        n[c.index()] += 1;
    }
    n
}

/// Shots counted: how many, the pucks of each colour in view summed over them, and how many
/// saw at least one puck of each colour.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ShotTally {
    /// Shots.
    pub shots: u64,
    /// Pucks in view `[red, green]`, summed over the shots.
    pub in_view: [u64; 2],
    /// Shots that saw at least one puck `[red, green]`.
    pub seeing: [u64; 2],
    /// Pucks on the floor `[red, green]`, summed over the shots.
    pub on_floor: [u64; 2],
}

impl ShotTally {
    /// Counts one shot that saw `n` pucks with `floor` pucks on the floor.
    pub fn add(&mut self, n: [u32; 2], floor: [u32; 2]) {
        self.shots += 1;
        for c in 0..2 {
            self.in_view[c] += n[c] as u64;
            self.seeing[c] += (n[c] > 0) as u64;
            self.on_floor[c] += floor[c] as u64;
        }
    }

    /// The rates per shot.
    pub fn rates(&self) -> ShotRates {
        let per = |x: u64| {
            if self.shots == 0 {
                f64::NAN
            } else {
                x as f64 / self.shots as f64
            }
        };
        ShotRates {
            shots: self.shots,
            pucks_in_view: [per(self.in_view[0]), per(self.in_view[1])],
            sees: [per(self.seeing[0]), per(self.seeing[1])],
        }
    }
}

/// Per-shot rates of a set of shots (NaN, written `null`, for no shot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShotRates {
    /// Shots.
    pub shots: u64,
    /// Mean pucks in view per shot `[red, green]`.
    pub pucks_in_view: [f64; 2],
    /// Share of shots that see at least one puck `[red, green]`.
    pub sees: [f64; 2],
}

/// The share of red among foraged pucks when `rho` of the robots forage red and a robot of
/// colour c finds pucks at rate `rate[c]`: ρ·r / (ρ·r + (1 − ρ)·g). NaN when both are 0.
pub fn red_share_of_foraged(rho: f64, rate: [f64; 2]) -> f64 {
    let red = rho * rate[0];
    let green = (1.0 - rho) * rate[1];
    red / (red + green)
}

/// The paper's p²/(p² + q²).
pub fn paper_theory(p: f64) -> f64 {
    let q = 1.0 - p;
    p * p / (p * p + q * q)
}

/// The exponent k with p^k / (p^k + q^k) = `share` (the paper's k is 2); `None` at p = ½ or
/// for a share of 0 or 1.
pub fn fitted_exponent(p: f64, share: f64) -> Option<f64> {
    let k = (share / (1.0 - share)).ln() / (p / (1.0 - p)).ln();
    k.is_finite().then_some(k)
}

/// Encounters in one schedule phase.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseEncounters {
    /// The phase, from 1.
    pub phase: usize,
    /// First tick (state) of the phase.
    pub start: u64,
    /// The tick after its last state in the trace (the next phase's start, or the end).
    pub end: u64,
    /// The schedule's red share of pucks p.
    pub puck_red_share: f64,
    /// Mean pucks on the floor per shot `[red, green]`.
    pub pucks_on_floor: [f64; 2],
    /// ρ: the mean share of red robots over the phase's states.
    pub red_robot_share: f64,
    /// The share of the phase's shots that red robots took.
    pub red_shot_share: f64,
    /// All shots of the phase.
    pub all: ShotRates,
    /// Shots of robots foraging red.
    pub red_robots: ShotRates,
    /// Shots of robots foraging green.
    pub green_robots: ShotRates,
    /// Share of a colour's robots' shots that see a puck of their own colour `[red, green]`.
    pub sees_own: [f64; 2],
    /// Pucks of each colour expected in view, density × camera area `[red, green]`.
    pub poisson_lambda: [f64; 2],
    /// Pucks foraged in the phase `[red, green]`.
    pub foraged: [u32; 2],
    /// Measured share of red among them (`null` when none was foraged).
    pub foraged_red_share: Option<f64>,
    /// The paper's p²/(p² + q²).
    pub paper: f64,
    /// ρp / (ρp + (1 − ρ)q).
    pub linear: f64,
    /// ρ·e_r / (ρ·e_r + (1 − ρ)·e_g), e_c from all shots: the encounter model.
    pub encounter: f64,
    /// The same with e_c = 1 − exp(−λ_c).
    pub poisson: f64,
    /// The same with each colour's robots' rate of seeing their own colour.
    pub own: f64,
    /// k with p^k / (p^k + q^k) equal to the measured share (the paper's k is 2).
    pub fitted_exponent: Option<f64>,
}

/// A check of the replay against what the robots themselves reported: the no-queue model's
/// stimulus is the colour share of the pucks in its latest shot, so in a `noqueue` trace
/// every replayed shot must give the shares the robot reported (to the trace's rounding).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ReplayCheck {
    /// Shots compared.
    pub shots: u64,
    /// Shots whose replayed shares equal the reported ones (within 10⁻³).
    pub matching: u64,
}

/// A trace's encounters, per reached schedule phase.
#[derive(Debug, Clone, Serialize)]
pub struct Encounters {
    /// For a `noqueue` trace: the replay checked against the robots' own reports.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay_check: Option<ReplayCheck>,
    /// The area one shot covers, m².
    pub camera_area: f64,
    /// The area pucks are placed in, m².
    pub puck_area: f64,
    /// Per schedule phase the trace reached (a step done in it), in order.
    pub phases: Vec<PhaseEncounters>,
}

impl Encounters {
    /// The first schedule phase, if the trace reached it.
    pub fn first_phase(&self) -> Option<&PhaseEncounters> {
        self.phases.iter().find(|p| p.phase == 1)
    }
}

fn colour_counts(pucks: &[PuckJson]) -> [u32; 2] {
    let mut n = [0u32; 2];
    for p in pucks {
        n[p.color.index()] += 1;
    }
    n
}

/// Replays every camera shot of `trace` (whose per-tick series is `series`).
pub fn measure(trace: &Trace, config: &Config, series: &Series) -> Encounters {
    let phases = config.schedule.phases();
    let inner = (config.arena_radius - PUCK_WALL_MARGIN).max(0.0);
    let puck_area = std::f64::consts::PI * inner * inner;
    let mut check = (config.model == Model::NoQueue).then(ReplayCheck::default);
    let shots = PhaseShots::replay(trace, config, check.as_mut());
    let last = trace.robots.last().map_or(0, |m| m.tick.0);
    let mut out = Vec::new();
    for (i, p) in phases.iter().enumerate() {
        let end = phases
            .get(i + 1)
            .map_or(config.steps, |n| n.start)
            .min(last);
        if end <= p.start || shots.states[i] == 0 {
            continue;
        }
        let rho = shots.share_sum[i] / shots.states[i] as f64;
        let phase = PhaseSpan {
            index: i,
            start: p.start,
            end,
            red_share: p.red_share,
        };
        out.push(phase_encounters(
            &phase,
            shots.tallies[i],
            rho,
            series,
            puck_area,
        ));
    }
    Encounters {
        replay_check: check,
        camera_area: CAMERA_AREA,
        puck_area,
        phases: out,
    }
}

/// The camera shots of a trace per schedule phase, and the states each phase spans.
struct PhaseShots {
    /// Per phase: the shots of all robots, of red robots and of green robots.
    tallies: Vec<[ShotTally; 3]>,
    /// Per phase: the sum of the red-robot share over its states.
    share_sum: Vec<f64>,
    /// Per phase: the states (ticks before a step) in it.
    states: Vec<u64>,
}

impl PhaseShots {
    /// Replays every camera shot of `trace`: a robot whose `shots` counter went up from a
    /// tick to the next took one on the state of the first, with that tick's pucks; a
    /// shot of the no-queue model also goes to `check`.
    fn replay(trace: &Trace, config: &Config, mut check: Option<&mut ReplayCheck>) -> Self {
        let n = config.schedule.phases().len();
        let mut shots = PhaseShots {
            tallies: vec![[ShotTally::default(); 3]; n], // all, red robots, green robots
            share_sum: vec![0.0f64; n],
            states: vec![0u64; n],
        };
        let mut puck_at = 0usize;
        let empty: Vec<PuckJson> = Vec::new();
        for w in trace.robots.windows(2) {
            let (before, after) = (&w[0], &w[1]);
            let t = before.tick.0;
            let phase = config.schedule.phase_of(t);
            shots.share_sum[phase] +=
                swarmlab_protocol::summary::red_share(before.robots.iter().map(|r| r.color));
            shots.states[phase] += 1;
            while puck_at + 1 < trace.pucks.len() && trace.pucks[puck_at + 1].tick.0 <= t {
                puck_at += 1;
            }
            let pucks = trace
                .pucks
                .get(puck_at)
                .filter(|m| m.tick.0 <= t)
                .map_or(&empty, |m| &m.pucks);
            let floor = colour_counts(pucks);
            let by_id = |id: u32| -> Option<&RobotJson> {
                match before.robots.get(id as usize) {
                    Some(r) if r.id == id => Some(r),
                    _ => before.robots.iter().find(|r| r.id == id),
                }
            };
            for a in &after.robots {
                let Some(b) = by_id(a.id) else { continue };
                if a.shots <= b.shots {
                    continue;
                }
                let seen = in_view(b.x as f64, b.y as f64, b.heading as f64, pucks);
                if let Some(check) = check.as_deref_mut().filter(|_| a.shots == b.shots + 1) {
                    check.note(seen, a.shares);
                }
                shots.tallies[phase][0].add(seen, floor);
                shots.tallies[phase][1 + b.color.index()].add(seen, floor);
            }
        }
        shots
    }
}

impl ReplayCheck {
    /// One shot of the no-queue model that saw `seen` pucks of each colour, after which
    /// the robot's shares were `shares`.
    fn note(&mut self, seen: [u32; 2], shares: [f32; 2]) {
        let total = (seen[0] + seen[1]).max(1) as f64;
        let expect = seen.map(|n| n as f64 / total);
        self.shots += 1;
        self.matching += expect
            .iter()
            .zip(shares)
            .all(|(e, r)| (e - r as f64).abs() < 1e-3) as u64;
    }
}

/// A schedule phase as far as the trace reached: its index, first and last tick, and its
/// red share of pucks.
struct PhaseSpan {
    /// Index from 0.
    index: usize,
    /// First tick.
    start: u64,
    /// Last tick (the next phase's start, or the run's end).
    end: u64,
    /// Red share of the pucks.
    red_share: f64,
}

/// The pucks of each colour the swarm foraged from tick `start` to tick `end` (none when
/// the series lacks either).
fn foraged_between(series: &Series, start: u64, end: u64) -> [u32; 2] {
    let foraged_at = |tick: u64| -> Option<[u32; 2]> {
        let k = tick.checked_sub(series.first_tick)? as usize;
        series.foraged.get(k).copied()
    };
    match (foraged_at(start), foraged_at(end)) {
        (Some(a), Some(b)) => [b[0].saturating_sub(a[0]), b[1].saturating_sub(a[1])],
        _ => [0, 0],
    }
}

/// One phase's encounter rates from its shots (`[all, red, green]`) and mean red-robot
/// share `rho`, the red share of foraged pucks measured, and what each model predicts.
fn phase_encounters(
    p: &PhaseSpan,
    [all, red, green]: [ShotTally; 3],
    rho: f64,
    series: &Series,
    puck_area: f64,
) -> PhaseEncounters {
    let foraged = foraged_between(series, p.start, p.end);
    let total = foraged[0] + foraged[1];
    let measured = (total > 0).then(|| foraged[0] as f64 / total as f64);
    let all_rates = all.rates();
    let per_shot = |x: u64| {
        if all.shots == 0 {
            0.0
        } else {
            x as f64 / all.shots as f64
        }
    };
    let on_floor = [per_shot(all.on_floor[0]), per_shot(all.on_floor[1])];
    let lambda = on_floor.map(|n| n * CAMERA_AREA / puck_area);
    let (red_rates, green_rates) = (red.rates(), green.rates());
    let sees_own = [red_rates.sees[0], green_rates.sees[1]];
    PhaseEncounters {
        phase: p.index + 1,
        start: p.start,
        end: p.end,
        puck_red_share: p.red_share,
        pucks_on_floor: on_floor,
        red_robot_share: rho,
        red_shot_share: if all.shots == 0 {
            f64::NAN
        } else {
            red.shots as f64 / all.shots as f64
        },
        all: all_rates,
        red_robots: red_rates,
        green_robots: green_rates,
        sees_own,
        poisson_lambda: lambda,
        foraged,
        foraged_red_share: measured,
        paper: paper_theory(p.red_share),
        linear: red_share_of_foraged(rho, [p.red_share, 1.0 - p.red_share]),
        encounter: red_share_of_foraged(rho, all_rates.sees),
        poisson: red_share_of_foraged(rho, lambda.map(|l| 1.0 - (-l).exp())),
        own: red_share_of_foraged(rho, sees_own),
        fitted_exponent: measured.and_then(|s| fitted_exponent(p.red_share, s)),
    }
}

#[cfg(test)]
mod tests;

//! `Scenario::validate`: every field of a raw [`Scenario`] checked, in a fixed order, and
//! its defaults filled in, into a [`Config`].

use super::{field, Config, Scenario, ScenarioError, Schedule, PAPER_ARENA_RADIUS, PAPER_SCHEDULE};
use super::{AdaptiveParams, EnergyCoefficients, Model};
use crate::readings::{QueueFill, RatioOwn, RatioRule, Readings, ShotPush, Thresholds};

impl Scenario {
    /// Checks every field and fills in defaults. The first field that is wrong is the
    /// error, in this order: `robots`, `pucks`, `steps`, `agents`, `model`, `queue_len`,
    /// `seed`, `deadline_ms`, `arena_radius` (and whether the robots fit), `schedule`, the
    /// readings, the adaptive model's parameters, the energy coefficients.
    pub fn validate(&self) -> Result<Config, ScenarioError> {
        let robots = count("robots", self.robots, 20, 1, 65_535)? as u32;
        let pucks = count("pucks", self.pucks, 50, 0, 1_000_000)? as u32;
        let steps = count("steps", self.steps, 3000, 1, 100_000_000)? as u64;
        let agents = self.checked_agents(robots)?;
        let model = self.checked_model()?;
        let queue_len = count("queue_len", self.queue_len, 20, 1, 4096)? as u32;
        let seed = match &self.seed {
            None => 1,
            Some(raw) => raw.value().map_err(|m| field("seed", m))?,
        };
        let deadline_ms = count("deadline_ms", self.deadline_ms, 1000, 1, 600_000)? as u32;
        let arena_radius = self.checked_arena_radius(robots)?;
        let schedule = self.checked_schedule(steps)?;
        let readings = self.checked_readings()?;
        let adaptive = self.checked_adaptive()?;
        let energy = self.checked_energy()?;
        Ok(Config {
            robots,
            pucks,
            steps,
            agents,
            model,
            queue_len,
            seed,
            schedule,
            deadline_ms,
            arena_radius,
            readings,
            adaptive,
            energy,
        })
    }

    /// The agent processes: one per robot by default, at most one per robot.
    fn checked_agents(&self, robots: u32) -> Result<u32, ScenarioError> {
        match self.agents {
            None => Ok(robots),
            Some(a) if a < 1 || a > robots as i64 => Err(field(
                "agents",
                format!("{a} is out of range 1..={robots} (at most one process per robot)"),
            )),
            Some(a) => Ok(a as u32),
        }
    }

    /// The model by name (History2 by default).
    fn checked_model(&self) -> Result<Model, ScenarioError> {
        match &self.model {
            None => Ok(Model::History2),
            Some(m) => Model::parse(m)
                .ok_or_else(|| field("model", format!("'{m}' is not one of {}", Model::names()))),
        }
    }

    /// The arena's radius (the paper's by default), checked to keep the pucks off the wall
    /// and to leave room for `robots`.
    fn checked_arena_radius(&self, robots: u32) -> Result<f64, ScenarioError> {
        let arena_radius = self.arena_radius.unwrap_or(PAPER_ARENA_RADIUS);
        if !arena_radius.is_finite() || arena_radius <= crate::consts::PUCK_WALL_MARGIN + 0.5 {
            return Err(field(
                "arena_radius",
                format!("{arena_radius} m is too small: pucks keep 1 m from the wall"),
            ));
        }
        // Random non-overlapping placement needs room: robots may cover at most a quarter of
        // the arena.
        let robot_area = std::f64::consts::PI * crate::consts::ROBOT_RADIUS.powi(2);
        let free_radius = arena_radius - crate::consts::ROBOT_RADIUS;
        let fit = (0.25 * std::f64::consts::PI * free_radius * free_radius / robot_area) as u64;
        if robots as u64 > fit {
            return Err(field(
                "robots",
                format!(
                    "{robots} robots do not fit in an arena of radius {arena_radius} m \
                     (at most {fit}; raise arena_radius)"
                ),
            ));
        }
        Ok(arena_radius)
    }

    /// The puck-colour schedule (the paper's by default), checked, with the phases of a run
    /// of `steps` ticks only.
    fn checked_schedule(&self, steps: u64) -> Result<Schedule, ScenarioError> {
        let schedule_text = self.schedule.as_deref().unwrap_or(PAPER_SCHEDULE);
        let mut schedule = Schedule::parse(schedule_text).map_err(|m| field("schedule", m))?;
        validate_schedule(&schedule)?;
        // Phases that start after the last tick never happen: a short run of the paper's
        // scenario simply stays in its first phases.
        schedule.0.retain(|p| p.start < steps);
        Ok(schedule)
    }

    /// The readings of what the paper leaves open, each its default when unset.
    fn checked_readings(&self) -> Result<Readings, ScenarioError> {
        fn reading<T: Default>(
            key: &'static str,
            v: &Option<String>,
            parse: fn(&str) -> Result<T, String>,
        ) -> Result<T, ScenarioError> {
            v.as_deref()
                .map_or(Ok(T::default()), parse)
                .map_err(|m| field(key, m))
        }
        Ok(Readings {
            ratio_own: reading(RatioOwn::KEY, &self.ratio_own, RatioOwn::parse)?,
            ratio_rule: reading(RatioRule::KEY, &self.ratio_rule, RatioRule::parse)?,
            shot_push: reading(ShotPush::KEY, &self.shot_push, ShotPush::parse)?,
            queue_fill: reading(QueueFill::KEY, &self.queue_fill, QueueFill::parse)?,
            thresholds: reading(Thresholds::KEY, &self.thresholds, Thresholds::parse)?,
        })
    }

    /// The adaptive model's parameters, defaults for those unset, checked.
    fn checked_adaptive(&self) -> Result<AdaptiveParams, ScenarioError> {
        let d = AdaptiveParams::default();
        let adaptive = AdaptiveParams {
            xi: self.xi.unwrap_or(d.xi),
            phi: self.phi.unwrap_or(d.phi),
            theta_min: self.theta_min.unwrap_or(d.theta_min),
            theta_max: self.theta_max.unwrap_or(d.theta_max),
        };
        adaptive.check().map_err(|(key, m)| field(key, m))?;
        Ok(adaptive)
    }

    /// The energy account's coefficients, defaults for those unset, checked.
    fn checked_energy(&self) -> Result<EnergyCoefficients, ScenarioError> {
        let e = EnergyCoefficients::default();
        let energy = EnergyCoefficients {
            e_move: self.e_move.unwrap_or(e.e_move),
            e_shot: self.e_shot.unwrap_or(e.e_shot),
            e_grasp: self.e_grasp.unwrap_or(e.e_grasp),
            e_switch: self.e_switch.unwrap_or(e.e_switch),
        };
        energy.check().map_err(|(key, m)| field(key, m))?;
        Ok(energy)
    }
}

/// A count field: `default` when unset, else checked to lie in `min..=max`.
fn count(
    name: &'static str,
    v: Option<i64>,
    default: i64,
    min: i64,
    max: i64,
) -> Result<i64, ScenarioError> {
    let v = v.unwrap_or(default);
    if v < min || v > max {
        return Err(field(name, format!("{v} is out of range {min}..={max}")));
    }
    Ok(v)
}

/// Checks the schedule: some phase, the first at tick 0, red shares in 0..=1, starts in
/// increasing order.
fn validate_schedule(schedule: &Schedule) -> Result<(), ScenarioError> {
    let phases = schedule.phases();
    if phases.is_empty() {
        return Err(field("schedule", "no phase given"));
    }
    if phases[0].start != 0 {
        return Err(field(
            "schedule",
            format!("the first phase starts at {}, not at 0", phases[0].start),
        ));
    }
    for (i, p) in phases.iter().enumerate() {
        if !(0.0..=1.0).contains(&p.red_share) {
            return Err(field(
                "schedule",
                format!(
                    "red share {} at tick {} is outside 0..=1",
                    p.red_share, p.start
                ),
            ));
        }
        if i > 0 && p.start <= phases[i - 1].start {
            return Err(field(
                "schedule",
                format!(
                    "phases out of order: {} does not come after {}",
                    p.start,
                    phases[i - 1].start
                ),
            ));
        }
    }
    Ok(())
}

//! `rejection`: why the world refused a robot's command. The codes travel in trace events
//! and the names in summaries, so the world, the recorder and the analysis share this one
//! list.

/// Why a command was refused. The robot then gets a null command for the tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Rejection {
    /// The command is for another tick.
    WrongTick = 0,
    /// The command names another robot than its slot.
    WrongRobot = 1,
    /// Turn or speed is NaN or infinite.
    NotFinite = 2,
    /// Speed outside [−0.25, 0.25] m per step.
    SpeedOutOfRange = 3,
    /// Turn outside [−π, π].
    TurnOutOfRange = 4,
    /// The colour byte is neither red nor green.
    UnknownColor = 5,
    /// No puck with that id near the robot.
    NoSuchPuck = 6,
    /// The puck is 0.5 m away or more.
    PuckTooFar = 7,
    /// The puck is not of the robot's colour.
    PuckWrongColor = 8,
    /// The robot's IR sensors see an obstacle this tick: it is avoiding, not grasping.
    GraspWhileAvoiding = 9,
}

impl Rejection {
    /// Every reason, in a fixed order (for per-reason counters).
    pub const ALL: [Rejection; 10] = [
        Rejection::WrongTick,
        Rejection::WrongRobot,
        Rejection::NotFinite,
        Rejection::SpeedOutOfRange,
        Rejection::TurnOutOfRange,
        Rejection::UnknownColor,
        Rejection::NoSuchPuck,
        Rejection::PuckTooFar,
        Rejection::PuckWrongColor,
        Rejection::GraspWhileAvoiding,
    ];

    /// Snake-case name, as in summaries and traces.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::WrongTick => "wrong_tick",
            Rejection::WrongRobot => "wrong_robot",
            Rejection::NotFinite => "not_finite",
            Rejection::SpeedOutOfRange => "speed_out_of_range",
            Rejection::TurnOutOfRange => "turn_out_of_range",
            Rejection::UnknownColor => "unknown_color",
            Rejection::NoSuchPuck => "no_such_puck",
            Rejection::PuckTooFar => "puck_too_far",
            Rejection::PuckWrongColor => "puck_wrong_color",
            Rejection::GraspWhileAvoiding => "grasp_while_avoiding",
        }
    }

    /// The code of the reason in trace events (`TraceEvent::a` of a `rejected` event): its
    /// index in [`Rejection::ALL`].
    pub fn code(self) -> u32 {
        self as u32
    }

    /// The reason of a trace code, if the code is known.
    pub fn from_code(code: u32) -> Option<Rejection> {
        Rejection::ALL.get(code as usize).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::Rejection;

    #[test]
    fn codes_are_indices_of_all_and_round_trip() {
        for (i, r) in Rejection::ALL.iter().enumerate() {
            assert_eq!(r.code(), i as u32);
            assert_eq!(Rejection::from_code(r.code()), Some(*r));
        }
        assert_eq!(Rejection::from_code(Rejection::ALL.len() as u32), None);
    }
}

//! Puck and robot colours, and their raw form on the wire.

use serde::{Deserialize, Serialize};

/// The two puck colours; a robot forages the colour it is assigned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Color {
    /// Red pucks (index 0).
    Red = 0,
    /// Green pucks (index 1).
    Green = 1,
}

impl Color {
    /// Both colours, in index order.
    pub const ALL: [Color; 2] = [Color::Red, Color::Green];

    /// Index used in per-colour arrays (`[red, green]`).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The colour whose index is `i` (0 red, anything else green).
    pub fn from_index(i: usize) -> Color {
        if i == 0 {
            Color::Red
        } else {
            Color::Green
        }
    }

    /// The other colour.
    pub fn other(self) -> Color {
        match self {
            Color::Red => Color::Green,
            Color::Green => Color::Red,
        }
    }

    /// The byte this colour has in messages.
    pub fn to_wire(self) -> u8 {
        self as u8
    }

    /// Decodes a colour byte from a message; `None` for any other value.
    pub fn from_wire(b: u8) -> Option<Color> {
        match b {
            0 => Some(Color::Red),
            1 => Some(Color::Green),
            _ => None,
        }
    }

    /// Lower-case name, as in summaries and traces.
    pub fn name(self) -> &'static str {
        match self {
            Color::Red => "red",
            Color::Green => "green",
        }
    }
}

impl std::fmt::Display for Color {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The colour robot `robot` starts with: the first half of the robots red, the rest green.
pub fn initial_color(robot: u32, robots: u32) -> Color {
    if robot < robots / 2 {
        Color::Red
    } else {
        Color::Green
    }
}

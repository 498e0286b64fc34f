//! What the two formats of `swarm export` share: the events table's columns and the rows
//! written per table. The CSV writer ([`super::export`]) and the Parquet writer
//! ([`super::export_parquet`]) both take them from here, so neither imports the other's file
//! for them.

/// The columns of the events table (`events.csv`, `events.parquet`): `tick`, `kind`, then
/// every field any kind has.
pub const EVENT_FIELDS: [&str; 17] = [
    "robot",
    "puck",
    "color",
    "replacement",
    "x",
    "y",
    "from",
    "to",
    "red_share",
    "recolored",
    "old",
    "new",
    "reason",
    "agent",
    "first_robot",
    "last_robot",
    "code",
];

/// Rows written per table, in either format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Exported {
    /// Rows of the robots table.
    pub robots: u64,
    /// Rows of the pucks table.
    pub pucks: u64,
    /// Rows of the events table.
    pub events: u64,
}

//! `swarm export TRACE --format csv|parquet --out DIR`: one table per topic, for pandas and
//! spreadsheets. `robots` has one row per robot per tick with every field of `/robots`
//! (positions in metres, headings in radians, as the analysis reads them), `pucks` one
//! row per puck of every `/pucks` message (the set at the first tick and at every tick it
//! changed), `events` one row per event with the fields of its kind (the others empty). The
//! Parquet tables have the same columns, typed ([`super::export_parquet`]).

pub use super::export_table::{Exported, EVENT_FIELDS};
use anyhow::Context;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use swarmlab_analysis::{read_trace, Trace};

/// The table formats `swarm export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// Apache Parquet, zstd-compressed, typed columns.
    Parquet,
}

impl Format {
    /// The file name extension of its tables.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }
}

/// Flags of `swarm export`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExportArgs {
    /// The trace (MCAP) to export.
    #[arg(value_name = "TRACE")]
    pub file: PathBuf,
    /// Table format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Folder for the robots, pucks and events tables (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The columns of `robots.csv`.
pub const ROBOT_COLUMNS: &str = "tick,id,x_m,y_m,heading_rad,odometry_m,color,behaviour,online,blocked,foraged_red,foraged_green,changes_to_red,changes_to_green,rejected,missed,shares_red,shares_green,scores_red,scores_green,thresholds_red,thresholds_green,shots";
/// The columns of `pucks.csv`.
pub const PUCK_COLUMNS: &str = "tick,id,color,x_m,y_m";
/// Runs `swarm export`; the files written and the rows of each.
pub fn run(args: &ExportArgs) -> anyhow::Result<(Vec<PathBuf>, Exported)> {
    let trace = read_trace(&args.file)?;
    trace.config()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let paths: Vec<PathBuf> = ["robots", "pucks", "events"]
        .iter()
        .map(|n| args.out.join(format!("{n}.{}", args.format.extension())))
        .collect();
    if args.format == Format::Parquet {
        let done = super::export_parquet::write(&trace, &args.out)?;
        return Ok((paths, done));
    }
    let mut done = Exported::default();
    write_table(&paths[0], |w| {
        done.robots = robots(&trace, w)?;
        Ok(())
    })?;
    write_table(&paths[1], |w| {
        done.pucks = pucks(&trace, w)?;
        Ok(())
    })?;
    write_table(&paths[2], |w| {
        done.events = events(&trace, w)?;
        Ok(())
    })?;
    Ok((paths, done))
}

fn write_table(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = BufWriter::new(f);
    body(&mut w)
        .and_then(|()| w.flush())
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes robots.csv's header and rows; the rows written.
pub fn robots(trace: &Trace, w: &mut dyn Write) -> std::io::Result<u64> {
    writeln!(w, "{ROBOT_COLUMNS}")?;
    let mut n = 0;
    for m in &trace.robots {
        for r in &m.robots {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                m.tick.0,
                r.id,
                r.x,
                r.y,
                r.heading,
                r.odometry,
                r.color.name(),
                r.behaviour.name(),
                r.online,
                r.blocked,
                r.foraged[0],
                r.foraged[1],
                r.changes_to[0],
                r.changes_to[1],
                r.rejected,
                r.missed,
                r.shares[0],
                r.shares[1],
                r.scores[0],
                r.scores[1],
                r.thresholds[0],
                r.thresholds[1],
                r.shots
            )?;
            n += 1;
        }
    }
    Ok(n)
}

/// Writes pucks.csv's header and rows; the rows written.
pub fn pucks(trace: &Trace, w: &mut dyn Write) -> std::io::Result<u64> {
    writeln!(w, "{PUCK_COLUMNS}")?;
    let mut n = 0;
    for m in &trace.pucks {
        for p in &m.pucks {
            writeln!(
                w,
                "{},{},{},{},{}",
                m.tick.0,
                p.id,
                p.color.name(),
                p.x,
                p.y
            )?;
            n += 1;
        }
    }
    Ok(n)
}

/// A CSV cell: a JSON scalar as text, quoted when it holds a comma or a quote.
fn cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => String::new(),
        Some(serde_json::Value::String(s)) if s.contains([',', '"', '\n']) => {
            format!("\"{}\"", s.replace('"', "\"\""))
        }
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
    }
}

/// Writes events.csv's header and rows; the rows written.
pub fn events(trace: &Trace, w: &mut dyn Write) -> std::io::Result<u64> {
    let mut header = vec!["tick", "kind"];
    header.extend(EVENT_FIELDS.iter().map(|f| match *f {
        "x" => "x_m",
        "y" => "y_m",
        f => f,
    }));
    writeln!(w, "{}", header.join(","))?;
    let mut n = 0;
    for m in &trace.events {
        for e in &m.events {
            // The row form's own field names, through its serde form (tagged by `kind`).
            let v = serde_json::to_value(e).map_err(std::io::Error::other)?;
            let mut row = vec![m.tick.0.to_string(), cell(v.get("kind"))];
            row.extend(EVENT_FIELDS.iter().map(|f| cell(v.get(*f))));
            writeln!(w, "{}", row.join(","))?;
            n += 1;
        }
    }
    Ok(n)
}

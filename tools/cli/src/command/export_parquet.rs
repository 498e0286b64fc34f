//! `swarm export --format parquet`: the same three tables as the CSV export, with the same
//! column names, as Parquet files (zstd, typed columns: counts as unsigned 32-bit integers,
//! positions and model values as 32-bit floats, colours and behaviours as strings, event
//! fields a kind does not have as nulls). Written with the `parquet` crate's column writer
//! alone (no Arrow: it would double the crate's build), a row group per
//! [`ROWS_PER_GROUP`] rows so a large run never builds one table in memory twice.

use super::export_table::{Exported, EVENT_FIELDS};
use anyhow::Context;
use parquet::basic::{Compression, ZstdLevel};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, FloatType, Int32Type, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;
use swarmlab_analysis::Trace;

/// Rows per row group (a reader's unit of work; about 5 MB of robots before compression).
pub const ROWS_PER_GROUP: usize = 64 * 1024;

/// `robots.parquet`'s schema: the columns of `robots.csv`, typed.
const ROBOTS_SCHEMA: &str = "message robots {
  REQUIRED INT64 tick;
  REQUIRED INT32 id (INTEGER(32,false));
  REQUIRED FLOAT x_m;
  REQUIRED FLOAT y_m;
  REQUIRED FLOAT heading_rad;
  REQUIRED FLOAT odometry_m;
  REQUIRED BYTE_ARRAY color (STRING);
  REQUIRED BYTE_ARRAY behaviour (STRING);
  REQUIRED BOOLEAN online;
  REQUIRED BOOLEAN blocked;
  REQUIRED INT32 foraged_red (INTEGER(32,false));
  REQUIRED INT32 foraged_green (INTEGER(32,false));
  REQUIRED INT32 changes_to_red (INTEGER(32,false));
  REQUIRED INT32 changes_to_green (INTEGER(32,false));
  REQUIRED INT32 rejected (INTEGER(32,false));
  REQUIRED INT32 missed (INTEGER(32,false));
  REQUIRED FLOAT shares_red;
  REQUIRED FLOAT shares_green;
  REQUIRED FLOAT scores_red;
  REQUIRED FLOAT scores_green;
  REQUIRED FLOAT thresholds_red;
  REQUIRED FLOAT thresholds_green;
  REQUIRED INT32 shots (INTEGER(32,false));
}";

/// `pucks.parquet`'s schema.
const PUCKS_SCHEMA: &str = "message pucks {
  REQUIRED INT64 tick;
  REQUIRED INT32 id (INTEGER(32,false));
  REQUIRED BYTE_ARRAY color (STRING);
  REQUIRED FLOAT x_m;
  REQUIRED FLOAT y_m;
}";

/// The type of each of [`EVENT_FIELDS`] in `events.parquet` (every one nullable: a kind
/// has only some of them).
const EVENT_TYPES: [Kind; 17] = [
    Kind::U32, // robot
    Kind::U32, // puck
    Kind::Str, // color
    Kind::U32, // replacement
    Kind::F32, // x
    Kind::F32, // y
    Kind::Str, // from
    Kind::Str, // to
    Kind::F32, // red_share
    Kind::U32, // recolored
    Kind::U32, // old
    Kind::U32, // new
    Kind::Str, // reason
    Kind::U32, // agent
    Kind::U32, // first_robot
    Kind::U32, // last_robot
    Kind::U32, // code
];

/// A column's physical kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    I64,
    U32,
    F32,
    Bool,
    Str,
}

/// The values of one column of a row group; `defined` holds a definition level per row
/// for a nullable column (1: present, 0: null), the values only the present ones.
#[derive(Debug)]
struct Column {
    values: Values,
    defined: Option<Vec<i16>>,
}

#[derive(Debug)]
enum Values {
    I64(Vec<i64>),
    /// Unsigned 32-bit values, stored as Parquet's INT32 with the unsigned annotation.
    U32(Vec<i32>),
    F32(Vec<f32>),
    Bool(Vec<bool>),
    Str(Vec<ByteArray>),
}

impl Column {
    fn new(kind: Kind, nullable: bool) -> Column {
        let values = match kind {
            Kind::I64 => Values::I64(Vec::new()),
            Kind::U32 => Values::U32(Vec::new()),
            Kind::F32 => Values::F32(Vec::new()),
            Kind::Bool => Values::Bool(Vec::new()),
            Kind::Str => Values::Str(Vec::new()),
        };
        Column {
            values,
            defined: nullable.then(Vec::new),
        }
    }

    fn i64(&mut self, v: i64) {
        if let Values::I64(c) = &mut self.values {
            c.push(v);
        }
    }

    fn u32(&mut self, v: u32) {
        if let Values::U32(c) = &mut self.values {
            // The bits as they are: the column is annotated unsigned.
            c.push(v as i32);
        }
    }

    fn f32(&mut self, v: f32) {
        if let Values::F32(c) = &mut self.values {
            c.push(v);
        }
    }

    fn bool(&mut self, v: bool) {
        if let Values::Bool(c) = &mut self.values {
            c.push(v);
        }
    }

    fn str(&mut self, v: &str) {
        if let Values::Str(c) = &mut self.values {
            c.push(ByteArray::from(v));
        }
    }

    /// A nullable cell from a JSON value (`None`/null: a null).
    fn json(&mut self, v: Option<&serde_json::Value>) -> anyhow::Result<()> {
        let defined = self.defined.as_mut().expect("event columns are nullable");
        let v = match v {
            None | Some(serde_json::Value::Null) => {
                defined.push(0);
                return Ok(());
            }
            Some(v) => v,
        };
        defined.push(1);
        match (&mut self.values, v) {
            (Values::U32(c), serde_json::Value::Number(n)) => {
                let n = n
                    .as_u64()
                    .and_then(|n| u32::try_from(n).ok())
                    .with_context(|| format!("{n} is not an unsigned 32-bit count"))?;
                c.push(n as i32);
            }
            (Values::F32(c), serde_json::Value::Number(n)) => {
                c.push(n.as_f64().context("a number that is not a float")? as f32)
            }
            (Values::Str(c), serde_json::Value::String(s)) => c.push(ByteArray::from(s.as_str())),
            (_, other) => anyhow::bail!("an event field of an unexpected type: {other}"),
        }
        Ok(())
    }

    fn clear(&mut self) {
        match &mut self.values {
            Values::I64(c) => c.clear(),
            Values::U32(c) => c.clear(),
            Values::F32(c) => c.clear(),
            Values::Bool(c) => c.clear(),
            Values::Str(c) => c.clear(),
        }
        if let Some(d) = &mut self.defined {
            d.clear();
        }
    }
}

/// One Parquet file being written, a row group at a time.
struct Table {
    writer: SerializedFileWriter<File>,
    columns: Vec<Column>,
    rows: usize,
}

impl Table {
    fn create(path: &Path, schema: &str, columns: Vec<Column>) -> anyhow::Result<Table> {
        let schema = Arc::new(parse_message_type(schema).context("the table's schema")?);
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
            .set_created_by(concat!("swarmlab ", env!("CARGO_PKG_VERSION")).into())
            .build();
        let f = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Table {
            writer: SerializedFileWriter::new(f, schema, Arc::new(props))?,
            columns,
            rows: 0,
        })
    }

    /// One row done: writes the row group when it is full.
    fn row_done(&mut self) -> anyhow::Result<()> {
        self.rows += 1;
        if self.rows >= ROWS_PER_GROUP {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        if self.rows == 0 {
            return Ok(());
        }
        let mut group = self.writer.next_row_group()?;
        for c in &mut self.columns {
            let mut w = group
                .next_column()?
                .context("the schema has fewer columns than the table")?;
            let defined = c.defined.as_deref();
            match &c.values {
                Values::I64(v) => w.typed::<Int64Type>().write_batch(v, defined, None)?,
                Values::U32(v) => w.typed::<Int32Type>().write_batch(v, defined, None)?,
                Values::F32(v) => w.typed::<FloatType>().write_batch(v, defined, None)?,
                Values::Bool(v) => w.typed::<BoolType>().write_batch(v, defined, None)?,
                Values::Str(v) => w.typed::<ByteArrayType>().write_batch(v, defined, None)?,
            };
            w.close()?;
            c.clear();
        }
        group.close()?;
        self.rows = 0;
        Ok(())
    }

    fn finish(mut self, path: &Path) -> anyhow::Result<()> {
        self.flush()?;
        self.writer
            .close()
            .with_context(|| format!("finishing {}", path.display()))?;
        Ok(())
    }
}

/// Writes `robots.parquet`, `pucks.parquet` and `events.parquet` into `dir`.
pub fn write(trace: &Trace, dir: &Path) -> anyhow::Result<Exported> {
    let mut done = Exported::default();
    let path = dir.join("robots.parquet");
    done.robots = robots(trace, &path).with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join("pucks.parquet");
    done.pucks = pucks(trace, &path).with_context(|| format!("writing {}", path.display()))?;
    let path = dir.join("events.parquet");
    done.events = events(trace, &path).with_context(|| format!("writing {}", path.display()))?;
    Ok(done)
}

fn robots(trace: &Trace, path: &Path) -> anyhow::Result<u64> {
    use Kind::*;
    let kinds = [
        I64, U32, F32, F32, F32, F32, Str, Str, Bool, Bool, U32, U32, U32, U32, U32, U32, F32, F32,
        F32, F32, F32, F32, U32,
    ];
    let columns = kinds.iter().map(|k| Column::new(*k, false)).collect();
    let mut t = Table::create(path, ROBOTS_SCHEMA, columns)?;
    let mut n = 0;
    for m in &trace.robots {
        for r in &m.robots {
            let c = &mut t.columns;
            c[0].i64(m.tick.0 as i64);
            c[1].u32(r.id);
            c[2].f32(r.x);
            c[3].f32(r.y);
            c[4].f32(r.heading);
            c[5].f32(r.odometry);
            c[6].str(r.color.name());
            c[7].str(r.behaviour.name());
            c[8].bool(r.online);
            c[9].bool(r.blocked);
            c[10].u32(r.foraged[0]);
            c[11].u32(r.foraged[1]);
            c[12].u32(r.changes_to[0]);
            c[13].u32(r.changes_to[1]);
            c[14].u32(r.rejected);
            c[15].u32(r.missed);
            c[16].f32(r.shares[0]);
            c[17].f32(r.shares[1]);
            c[18].f32(r.scores[0]);
            c[19].f32(r.scores[1]);
            c[20].f32(r.thresholds[0]);
            c[21].f32(r.thresholds[1]);
            c[22].u32(r.shots);
            t.row_done()?;
            n += 1;
        }
    }
    t.finish(path)?;
    Ok(n)
}

fn pucks(trace: &Trace, path: &Path) -> anyhow::Result<u64> {
    use Kind::*;
    let columns = [I64, U32, Str, F32, F32]
        .iter()
        .map(|k| Column::new(*k, false))
        .collect();
    let mut t = Table::create(path, PUCKS_SCHEMA, columns)?;
    let mut n = 0;
    for m in &trace.pucks {
        for p in &m.pucks {
            let c = &mut t.columns;
            c[0].i64(m.tick.0 as i64);
            c[1].u32(p.id);
            c[2].str(p.color.name());
            c[3].f32(p.x);
            c[4].f32(p.y);
            t.row_done()?;
            n += 1;
        }
    }
    t.finish(path)?;
    Ok(n)
}

/// `events.parquet`'s schema: `tick`, `kind`, then every field any kind has (positions
/// named in metres, as in `events.csv`).
fn events_schema() -> String {
    let mut s = String::from(
        "message events {\n  REQUIRED INT64 tick;\n  REQUIRED BYTE_ARRAY kind (STRING);\n",
    );
    for (f, k) in EVENT_FIELDS.iter().zip(EVENT_TYPES) {
        let name = match *f {
            "x" => "x_m",
            "y" => "y_m",
            f => f,
        };
        let ty = match k {
            Kind::U32 => "INT32",
            Kind::F32 => "FLOAT",
            Kind::Str => "BYTE_ARRAY",
            Kind::I64 => "INT64",
            Kind::Bool => "BOOLEAN",
        };
        let note = match k {
            Kind::U32 => " (INTEGER(32,false))",
            Kind::Str => " (STRING)",
            _ => "",
        };
        s.push_str(&format!("  OPTIONAL {ty} {name}{note};\n"));
    }
    s.push('}');
    s
}

fn events(trace: &Trace, path: &Path) -> anyhow::Result<u64> {
    let mut columns = vec![Column::new(Kind::I64, false), Column::new(Kind::Str, false)];
    columns.extend(EVENT_TYPES.iter().map(|k| Column::new(*k, true)));
    let mut t = Table::create(path, &events_schema(), columns)?;
    let mut n = 0;
    for m in &trace.events {
        for e in &m.events {
            // The row form's own field names, through its serde form (tagged by `kind`).
            let v = serde_json::to_value(e)?;
            let kind = v.get("kind").and_then(|k| k.as_str()).unwrap_or("unknown");
            t.columns[0].i64(m.tick.0 as i64);
            t.columns[1].str(kind);
            for (i, f) in EVENT_FIELDS.iter().enumerate() {
                t.columns[2 + i]
                    .json(v.get(*f))
                    .with_context(|| format!("event {kind} at tick {}, field {f}", m.tick.0))?;
            }
            t.row_done()?;
            n += 1;
        }
    }
    t.finish(path)?;
    Ok(n)
}

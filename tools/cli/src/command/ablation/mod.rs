//! `swarm experiment --ablation KEY=V1,V2`: the paper's protocol for every value of one or
//! more readings (the cross product when several keys are given), and the statistics that
//! tell the readings apart: task changes relative to the ratio model with bootstrap
//! intervals, and the measures that set each reading against what the paper says of the
//! ratio model (response, overshoot, phase error, the minor colour, specialisation).
//!
//! A run is identified by its model, its seed and its readings normalised to the keys the
//! model reads ([`Readings::normalized_for`]): the ratio-model keys do not touch History1,
//! so its runs are done once and shared by every ratio-model variant.

use swarmlab_protocol::readings::KEYS;
use swarmlab_protocol::Readings;

mod markdown;
mod stats;
#[cfg(test)]
mod tests;
mod verdict;

pub use markdown::*;
pub use stats::*;
pub use verdict::*;

/// One ablated key and the values to run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Axis {
    /// The reading's key (underscores).
    pub key: &'static str,
    /// Its values, as named.
    pub values: Vec<String>,
}

/// Parses `KEY=V1,V2[,...]` (dashes or underscores in the key); every value is checked.
pub fn parse_axis(spec: &str) -> Result<Axis, String> {
    let (key, values) = spec.split_once('=').ok_or_else(|| {
        format!("--ablation {spec}: expected KEY=V1,V2 (e.g. ratio-own=queue,once,none)")
    })?;
    let wanted = key.trim().replace('-', "_");
    let key = KEYS.iter().copied().find(|k| *k == wanted).ok_or_else(|| {
        format!(
            "--ablation {spec}: '{wanted}' is not a reading (one of {})",
            KEYS.join(", ")
        )
    })?;
    let mut out = Vec::new();
    for v in values.split(',').map(str::trim).filter(|v| !v.is_empty()) {
        Readings::default()
            .set(key, v)
            .map_err(|m| format!("--ablation {spec}: {key}: {m}"))?;
        if !out.iter().any(|o: &String| o == v) {
            out.push(v.to_string());
        }
    }
    if out.is_empty() {
        return Err(format!("--ablation {spec}: no value given"));
    }
    Ok(Axis { key, values: out })
}

/// Every combination of the axes' values (the first axis varies slowest), each over the
/// default readings.
pub fn variants(axes: &[Axis]) -> Vec<Readings> {
    let mut out = vec![Readings::default()];
    for axis in axes {
        out = out
            .iter()
            .flat_map(|base| {
                axis.values.iter().map(move |v| {
                    let mut r = *base;
                    r.set(axis.key, v).expect("values were checked");
                    r
                })
            })
            .collect();
    }
    out
}

/// The label of a variant: the ablated keys' values.
pub fn label(r: &Readings, axes: &[Axis]) -> String {
    axes.iter()
        .map(|a| format!("{}={}", a.key, r.get(a.key).unwrap_or("?")))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A file-name part for normalised readings: the keys off their default, or `default`.
pub fn slug(r: &Readings) -> String {
    let d = Readings::default();
    let parts: Vec<String> = KEYS
        .iter()
        .filter(|k| r.get(k) != d.get(k))
        .map(|k| format!("{}-{}", k.replace('_', ""), r.get(k).unwrap_or("?")))
        .collect();
    if parts.is_empty() {
        "default".into()
    } else {
        parts.join("_")
    }
}

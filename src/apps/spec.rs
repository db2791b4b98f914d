//! What sweep and design files share: their dotted scene keys (`mesh.braid_angle_deg`),
//! reading a spec file and its base scene, the `[metrics]` table, and the plateau
//! metrics of one scene through the one pipeline.

use crate::error::{Error, Result};
use crate::run::metrics::{PlateauMetrics, DEFAULT_FRACTION};
use crate::run::{RunOptions, Simulation};
use crate::scene::Scene;
use serde::Deserialize;
use std::path::Path;

/// Remove a dotted key from a TOML table; error if it is not there.
pub(crate) fn unset_key(table: &mut toml::Table, key: &str) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        t = t
            .get_mut(*p)
            .and_then(|v| v.as_table_mut())
            .ok_or_else(|| {
                Error::field(format!("unset \"{key}\""), "is not a key of the base scene")
            })?;
    }
    t.remove(parts[parts.len() - 1])
        .map(|_| ())
        .ok_or_else(|| Error::field(format!("unset \"{key}\""), "is not a key of the base scene"))
}

/// `[metrics]` of a sweep or design file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Plateau threshold: tangent stiffness below this fraction of the initial one, in
    /// (0, 1) (default 0.1).
    #[serde(default = "default_fraction")]
    pub plateau_fraction: f64,
}
fn default_fraction() -> f64 {
    DEFAULT_FRACTION
}
impl Default for MetricsSpec {
    fn default() -> Self {
        MetricsSpec {
            plateau_fraction: DEFAULT_FRACTION,
        }
    }
}

/// Set a dotted key (`mesh.braid_angle_deg`) in a TOML table, creating sub-tables.
pub(crate) fn set_key(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(Error::field(
            format!("grid.\"{key}\""),
            "is not a dotted scene key",
        ));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry.as_table_mut().ok_or_else(|| {
            Error::field(
                format!("grid.\"{key}\""),
                format!("`{p}` is not a table in the scene"),
            )
        })?;
    }
    t.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Parse a TOML file into `T`; errors name the file.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<(T, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let value = toml::from_str(&text).map_err(|e| Error::SceneParse {
        path: path.display().to_string(),
        message: e.message().to_string(),
    })?;
    Ok((value, text))
}

/// The base scene of a sweep or design as a TOML table, with the `unset` keys removed.
/// The file itself must be a valid scene.
pub(crate) fn load_base(base_path: &Path, unset: &[String]) -> Result<toml::Table> {
    let (mut base, text): (toml::Table, String) = read_toml(base_path)?;
    Scene::from_toml(&text, &base_path.display().to_string())?.resolve()?;
    for k in unset {
        unset_key(&mut base, k)?;
    }
    Ok(base)
}

/// A TOML integer or float as f64.
pub(crate) fn toml_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The value at a dotted key of a TOML table.
pub(crate) fn get_key<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut t = table;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        t = t.get(*p)?.as_table()?;
    }
    t.get(parts[parts.len() - 1])
}

/// The plateau metrics of a scene's whole path (no profiles, no output files), the number
/// of levels solved, and the failure that stopped the path early, if any: one call of the
/// pipeline ([`Simulation::run_with`]).
pub(crate) fn plateau_of(
    scene: &Scene,
    fraction: f64,
) -> Result<(PlateauMetrics, usize, Option<String>)> {
    let r = run_for_metrics(scene, fraction)?;
    let (m, failure) = metrics_of(&r)?;
    Ok((m, r.rows.len(), failure))
}

/// The run of [`plateau_of`]: the pipeline without profiles, with the plateau metrics at
/// threshold `fraction`.
pub(crate) fn run_for_metrics(scene: &Scene, fraction: f64) -> Result<crate::run::RunResult> {
    let sim = Simulation::new(&scene.resolve()?)?;
    let options = RunOptions {
        profiles: false,
        plateau_fraction: Some(fraction),
        ..RunOptions::default()
    };
    Ok(sim.run_with(&options, |_| {}))
}

/// The metrics of a run and its failure message; an error if it has no metrics.
pub(crate) fn metrics_of(r: &crate::run::RunResult) -> Result<(PlateauMetrics, Option<String>)> {
    let m = r.metrics.clone().ok_or_else(|| Error::NotConverged {
        level: 0,
        reason: r
            .failure
            .as_ref()
            .map_or("no level solved".into(), |f| f.message.clone()),
    })?;
    Ok((m, r.failure.as_ref().map(|f| f.message.clone())))
}

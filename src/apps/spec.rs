//! What sweep and design files share: setting their dotted scene keys ([`Param`]),
//! reading a spec file and its base scene, the `[metrics]` table, and the plateau
//! metrics of one scene through the one pipeline.

use crate::error::{Error, Result};
use crate::model::registry::Registry;
use crate::run::metrics::{PlateauMetrics, DEFAULT_FRACTION};
use crate::run::{RunOptions, Simulation};
use crate::scene::{Param, Scene};
use serde::Deserialize;
use std::path::Path;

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

/// Set the value of axis key `key` in a scene table (the errors name `grid."<key>"`).
pub(crate) fn set_key(table: &mut toml::Table, key: &Param, value: toml::Value) -> Result<()> {
    key.set(table, value)
        .map_err(|e| Error::field(format!("grid.\"{key}\""), e))
}

/// Parse a TOML file into `T`; errors name the file.
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<(T, String)> {
    let text = crate::scene::read_input(path)?;
    let value = toml::from_str(&text).map_err(|e| Error::SceneParse {
        path: path.display().to_string(),
        message: e.message().to_string(),
    })?;
    Ok((value, text))
}

/// The base scene of a sweep or design as a TOML table, with the `unset` keys removed.
/// The file itself must be a valid scene (its density one of `registry`'s).
pub(crate) fn load_base(
    base_path: &Path,
    unset: &[String],
    registry: &Registry,
) -> Result<toml::Table> {
    let (mut base, text): (toml::Table, String) = read_toml(base_path)?;
    Scene::from_toml(&text, &base_path.display().to_string())?.resolve_with(registry)?;
    for k in unset {
        let field = format!("unset \"{k}\"");
        let key: Param = k.parse().map_err(|e: String| Error::field(&field, e))?;
        match key.remove(&mut base) {
            Ok(Some(_)) => {}
            Ok(None) => return Err(Error::field(field, "is not a key of the base scene")),
            Err(e) => return Err(Error::field(field, e)),
        }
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

/// The plateau metrics of a scene's whole path (no profiles, no output files), the number
/// of levels solved, and the failure that stopped the path early, if any: one call of the
/// pipeline ([`Simulation::run_with`]), the scene resolved with `registry`.
pub(crate) fn plateau_of(
    scene: &Scene,
    registry: &Registry,
    fraction: f64,
) -> Result<(PlateauMetrics, usize, Option<String>)> {
    let r = run_for_metrics(scene, registry, fraction)?;
    let (m, failure) = metrics_of(&r)?;
    Ok((m, r.rows.len(), failure))
}

/// The run of [`plateau_of`]: the pipeline without profiles, with the plateau metrics at
/// threshold `fraction`, the scene resolved with `registry`.
pub(crate) fn run_for_metrics(
    scene: &Scene,
    registry: &Registry,
    fraction: f64,
) -> Result<crate::run::RunResult> {
    let sim = Simulation::new(&scene.resolve_with(registry)?)?;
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

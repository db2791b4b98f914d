//! Design search: find mesh parameters whose plateau has a target force and width.
//!
//! A design file names a base scene, the target, and the scene keys allowed to change with
//! their bounds:
//!
//! ```toml
//! name = "plateau-1N-25mm"
//! base = "../paper_cases/paper-darboux-clamped.toml"
//! unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]   # defaults follow θ0
//!
//! [target]
//! plateau_force_n = 1.0
//! plateau_width_mm = 25.0
//!
//! [vary]
//! "mesh.braid_angle_deg" = { min = 62.0, max = 78.0 }          # start: the base value
//! "fiber.diameter_mm" = { min = 0.2, max = 0.35, start = 0.3 }
//!
//! [search]
//! max_evaluations = 150
//! tolerance = 1e-4        # stop when the misfit is below this
//! ```
//!
//! The misfit is $J = \left(\frac{\bar F - F_\star}{F_\star}\right)^2 +
//! \left(\frac{w - w_\star}{w_\star}\right)^2$ with the plateau metrics of
//! [`crate::run::metrics`]; a design without a plateau scores $J = 10 + (k_{min}/k_0)^2$, which
//! still points toward softer designs. The plateau metrics are not smooth in the
//! parameters (thresholds on the tangent stiffness over discrete levels), so the default
//! search is derivative-free: argmin's Nelder–Mead on the parameters scaled to [0, 1]
//! (outside the box a quadratic penalty applies and the point is clamped). With
//! `[search] method = "gradient"` it is a projected Levenberg–Marquardt iteration with the
//! Jacobian of the metrics from the exact force sensitivities ([`Method::Gradient`]).

use super::spec::{load_base, metrics_of, read_toml, run_for_metrics, toml_number, MetricsSpec};
use crate::error::{Error, Result};
use crate::model::registry::{Registry, BUILTIN_NAMES};
use crate::run::metrics::plateau_derivatives;
use crate::run::metrics::PlateauMetrics;
use crate::scene::keys::{builtin_key, builtin_names};
use crate::scene::Param;
use crate::scene::Scene;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use nalgebra::DMatrix;
use nalgebra::DVector;
use serde::Deserialize;
use std::path::Path;
use std::sync::Mutex;

/// The design file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// Design name (also the name of every evaluated scene).
    pub name: String,
    /// Base scene file, relative to the design file.
    pub base: String,
    /// Dotted keys removed from the base scene so that their defaults apply (e.g.
    /// `mesh.theta_min_deg`, whose default 90° − θ0 follows a varied braid angle); default
    /// none.
    #[serde(default)]
    pub unset: Vec<String>,
    /// `[target]`: the plateau sought.
    pub target: Target,
    /// `[vary]`: the dotted scene keys allowed to change, each `{ min, max }` with an
    /// optional `start` (default: the base value, else the midpoint); at least one.
    pub vary: toml::Table,
    /// `[search]`: budget and stopping tolerance (defaulted, see [`Search`]).
    #[serde(default)]
    pub search: Search,
    /// `[metrics]`: the plateau threshold `plateau_fraction` (default 0.1,
    /// [`crate::run::metrics::DEFAULT_FRACTION`]).
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// `[target]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// Target mean plateau force F⋆ (N), > 0.
    pub plateau_force_n: f64,
    /// Target plateau width w⋆ in mm, > 0.
    pub plateau_width_mm: f64,
}

/// `[search]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Search {
    /// Largest number of designs evaluated (default 150).
    #[serde(default = "default_evals")]
    pub max_evaluations: u64,
    /// The search stops once the misfit J is below this (default 1e-4).
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// The method (default [`Method::NelderMead`]).
    #[serde(default)]
    pub method: Method,
}

/// The gradient search stops once a step moves no parameter by more than this fraction of
/// its range: the plateau width jumps where the lock onset moves from level to level, and
/// steps this small only probe that jump.
pub(crate) const MIN_STEP: f64 = 1e-6;

/// `[search] method`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// `"nelder_mead"` (default): derivative-free, argmin's Nelder–Mead, restarted once.
    #[default]
    NelderMead,
    /// `"gradient"`: a projected Levenberg–Marquardt (damped Gauss–Newton) iteration on the
    /// two residuals of the misfit, with their Jacobian from the exact force sensitivities
    /// of each evaluated path ([`crate::run::metrics::plateau_derivatives`]): one path
    /// solve per step tried. Every `[vary]` key needs exact sensitivities
    /// ([`crate::scene::keys::SENSITIVITY_KEYS`], or the own parameter
    /// `model.<name>.<key>` of a registered density that gives them).
    Gradient,
}
fn default_evals() -> u64 {
    150
}
fn default_tol() -> f64 {
    1e-4
}
impl Default for Search {
    fn default() -> Self {
        Search {
            max_evaluations: default_evals(),
            tolerance: default_tol(),
            method: Method::NelderMead,
        }
    }
}

/// A parameter allowed to change.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The dotted scene key (e.g. `mesh.braid_angle_deg`); integer keys are rounded.
    pub key: Param,
    /// Lower bound, in the scene file's units.
    pub min: f64,
    /// Upper bound, in the scene file's units.
    pub max: f64,
    /// Starting value, between `min` and `max`: `start` if given (an error outside the
    /// bounds), else the base scene's value (clamped into the bounds), else the midpoint.
    pub start: f64,
    /// Whether the key takes integers (e.g. `mesh.fibers`): its trial values are rounded,
    /// and recorded as used.
    pub integer: bool,
}

/// One evaluated design.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Parameter values, in the order of [`Design::parameters`] (scene file units).
    pub values: Vec<f64>,
    /// Misfit J (0 = target met), including the penalties: 10 + (k_min/k0)² without a
    /// plateau, +10 if the path failed, 1e3 for an invalid scene, and (in the search's log)
    /// +10 × the squared distance outside the scaled box.
    pub misfit: f64,
    /// Plateau metrics of the path (`None` if the scene was invalid).
    pub metrics: Option<PlateauMetrics>,
    /// Why the path stopped early or the scene was invalid; empty otherwise.
    pub message: String,
}

/// Whether the scene key `key` takes integers: its value in `base` is one, or (absent
/// there) a scene refuses a real number for it and takes an integer.
fn takes_integers(base: &toml::Table, key: &Param) -> bool {
    match key.get(base) {
        Some(v) => matches!(v, toml::Value::Integer(_)),
        None => {
            let parses = |v: toml::Value| {
                let mut t = base.clone();
                key.set(&mut t, v).is_ok()
                    && toml::to_string(&t)
                        .ok()
                        .is_some_and(|text| Scene::from_toml(&text, "probe").is_ok())
            };
            !parses(toml::Value::Float(1.5)) && parses(toml::Value::Integer(1))
        }
    }
}

/// A loaded design problem.
#[derive(Debug)]
pub struct Design {
    /// The parsed design file.
    pub spec: DesignSpec,
    /// The base scene as a TOML table, with the `unset` keys removed.
    pub base: toml::Table,
    /// The parameters allowed to change, in the order of `[vary]`.
    pub parameters: Vec<Parameter>,
    /// Every evaluation, in order.
    pub log: Mutex<Vec<Evaluation>>,
    /// The densities the design's scenes may name ([`Scene::resolve_with`]).
    pub registry: Registry,
}

impl Design {
    /// Read a design file and its base scene (built-in densities only).
    pub fn from_file(path: &Path) -> Result<Design> {
        Design::from_file_with(path, Registry::new())
    }

    /// Read a design file and its base scene, whose density may be one of `registry`'s.
    pub fn from_file_with(path: &Path, registry: Registry) -> Result<Design> {
        let (spec, _): (DesignSpec, String) = read_toml(path)?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
        let base = load_base(&base_path, &spec.unset, &registry)?;
        let t = spec.target;
        if !(t.plateau_force_n.is_finite() && t.plateau_force_n > 0.0) {
            return Err(Error::field("target.plateau_force_n", "must be > 0"));
        }
        if !(t.plateau_width_mm.is_finite() && t.plateau_width_mm > 0.0) {
            return Err(Error::field("target.plateau_width_mm", "must be > 0"));
        }
        if spec.vary.is_empty() {
            return Err(Error::field("vary", "needs at least one parameter"));
        }
        let mut parameters = Vec::new();
        for (text, v) in &spec.vary {
            let field = format!("vary.\"{text}\"");
            let key: Param = text.parse().map_err(|e: String| Error::field(&field, e))?;
            let tab = v.as_table().ok_or_else(|| {
                Error::field(&field, "must be { min, max } (and optionally start)")
            })?;
            let num = |n: &str| tab.get(n).and_then(toml_number);
            for k in tab.keys() {
                if !["min", "max", "start"].contains(&k.as_str()) {
                    return Err(Error::field(
                        format!("{field}.{k}"),
                        "unknown: allowed are min, max, start",
                    ));
                }
            }
            let min = num("min")
                .ok_or_else(|| Error::field(format!("{field}.min"), "missing or not a number"))?;
            let max = num("max")
                .ok_or_else(|| Error::field(format!("{field}.max"), "missing or not a number"))?;
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(Error::field(
                    &field,
                    format!("needs finite min < max, got {min}, {max}"),
                ));
            }
            let integer = takes_integers(&base, &key);
            if let Some(st) = num("start") {
                if !(st >= min && st <= max) {
                    return Err(Error::field(
                        format!("{field}.start"),
                        format!("{st} is outside the bounds [{min}, {max}]"),
                    ));
                }
            }
            let start = num("start")
                .or_else(|| key.get(&base).and_then(toml_number))
                .unwrap_or(0.5 * (min + max))
                .clamp(min, max);
            let start = if integer { start.round() } else { start };
            if integer && min.ceil() > max.floor() {
                return Err(Error::field(
                    &field,
                    format!("takes integers, and there is none in [{min}, {max}]"),
                ));
            }
            parameters.push(Parameter {
                key,
                min,
                max,
                start,
                integer,
            });
        }
        if spec.search.max_evaluations == 0 {
            return Err(Error::field(
                "search.max_evaluations",
                "must be at least 1 (the number of designs evaluated)",
            ));
        }
        if spec.search.method == Method::Gradient {
            // A registered density's own parameters (`model.<name>.<key>`) are checked by
            // the scene rules of `[output] sensitivities` when the start is resolved below.
            let registered = |k: &Param| {
                let t = k.tables();
                t.len() >= 2 && t[0] == "model" && !BUILTIN_NAMES.contains(&t[1].as_str())
            };
            if let Some(p) = parameters
                .iter()
                .find(|p| builtin_key(&p.key).is_none() && !registered(&p.key))
            {
                return Err(Error::field(
                    "search.method",
                    format!(
                        "\"gradient\" needs exact sensitivities of every [vary] key; \"{}\" has none (keys with them: {})",
                        p.key,
                        builtin_names().join(", ")
                    ),
                ));
            }
        }
        let d = Design {
            spec,
            base,
            parameters,
            log: Mutex::new(Vec::new()),
            registry,
        };
        d.evaluated_scene(&d.parameters.iter().map(|p| p.start).collect::<Vec<_>>())?
            .resolve_with(&d.registry)?;
        Ok(d)
    }

    /// The values as a scene uses them: those of integer keys rounded.
    pub fn as_used(&self, values: &[f64]) -> Vec<f64> {
        self.parameters
            .iter()
            .zip(values)
            .map(|(p, &v)| if p.integer { v.round() } else { v })
            .collect()
    }

    /// The scene with parameter values `values` (those of integer keys rounded).
    pub fn scene(&self, values: &[f64]) -> Result<Scene> {
        let mut t = self.base.clone();
        for (p, v) in self.parameters.iter().zip(values) {
            let val = if p.integer {
                toml::Value::Integer(v.round() as i64)
            } else {
                toml::Value::Float(*v)
            };
            p.key
                .set(&mut t, val)
                .map_err(|e| Error::field(format!("vary.\"{}\"", p.key), e))?;
        }
        t.insert("name".into(), toml::Value::String(self.spec.name.clone()));
        let text = toml::to_string(&t).map_err(|e| Error::field("vary", e.to_string()))?;
        Scene::from_toml(&text, "design point")
    }

    /// The scene the search evaluates at `values`: [`Design::scene`], with the
    /// sensitivities to the `[vary]` keys asked for under `method = "gradient"`.
    fn evaluated_scene(&self, values: &[f64]) -> Result<Scene> {
        let mut scene = self.scene(values)?;
        if self.spec.search.method == Method::Gradient {
            scene.output.sensitivities =
                self.parameters.iter().map(|p| p.key.to_string()).collect();
        }
        Ok(scene)
    }

    /// Misfit of one design (and its metrics).
    pub fn evaluate(&self, values: &[f64]) -> Evaluation {
        self.evaluate_with_jacobian(values).0
    }

    /// [`Design::evaluate`] and, under `method = "gradient"` for a complete path with a
    /// plateau, the Jacobian $(d\bar F/dp_j, dw/dp_j)$ per parameter (scene units).
    pub fn evaluate_with_jacobian(&self, values: &[f64]) -> (Evaluation, Option<Vec<[f64; 2]>>) {
        let values = &self.as_used(values);
        let fraction = self.spec.metrics.plateau_fraction;
        let mut jacobian = None;
        type Outcome = (PlateauMetrics, Option<String>, Option<Vec<[f64; 2]>>);
        let run = || -> Result<Outcome> {
            let r = run_for_metrics(&self.evaluated_scene(values)?, &self.registry, fraction)?;
            let (m, failure) = metrics_of(&r)?;
            let jac = if failure.is_none() && !r.sensitivity_keys.is_empty() {
                r.sensitivity_keys
                    .iter()
                    .map(|k| {
                        let col = r.column(&k.column())?;
                        let (df, dw) = plateau_derivatives(&r.rows, &col, fraction)?;
                        Some([df, dw])
                    })
                    .collect::<Option<Vec<_>>>()
            } else {
                None
            };
            Ok((m, failure, jac))
        };
        let outcome = run().map(|(m, failure, jac)| {
            jacobian = jac;
            (m, failure)
        });
        (self.evaluation(values, outcome), jacobian)
    }

    /// The evaluation of a design from its metrics (or why there are none).
    fn evaluation(
        &self,
        values: &[f64],
        outcome: Result<(PlateauMetrics, Option<String>)>,
    ) -> Evaluation {
        let t = self.spec.target;
        match outcome {
            Ok((m, failure)) => {
                let misfit = match (m.plateau_mean_force_n, m.plateau_width_mm) {
                    (Some(f), Some(w)) => {
                        ((f - t.plateau_force_n) / t.plateau_force_n).powi(2)
                            + ((w - t.plateau_width_mm) / t.plateau_width_mm).powi(2)
                    }
                    _ => 10.0 + (m.min_stiffness_n_per_mm / m.initial_stiffness_n_per_mm).powi(2),
                };
                let misfit = if failure.is_some() {
                    misfit + 10.0
                } else {
                    misfit
                };
                Evaluation {
                    values: values.to_vec(),
                    misfit,
                    metrics: Some(m),
                    message: failure.unwrap_or_default(),
                }
            }
            Err(e) => Evaluation {
                values: values.to_vec(),
                misfit: 1e3,
                metrics: None,
                message: e.to_string(),
            },
        }
    }

    fn to_values(&self, u: &[f64]) -> (Vec<f64>, f64) {
        let mut pen = 0.0;
        let v = self
            .parameters
            .iter()
            .zip(u)
            .map(|(p, &ui)| {
                let c = ui.clamp(0.0, 1.0);
                pen += (ui - c) * (ui - c);
                p.min + c * (p.max - p.min)
            })
            .collect();
        (v, pen)
    }

    /// Run the search with `[search] method`; returns the best evaluation.
    pub fn search(&self) -> Result<Evaluation> {
        match self.spec.search.method {
            Method::NelderMead => self.search_nelder_mead(),
            Method::Gradient => self.search_gradient(),
        }
    }

    fn log_evaluation(&self, e: Evaluation) {
        self.log.lock().unwrap_or_else(|e| e.into_inner()).push(e);
    }

    fn evaluations(&self) -> u64 {
        self.log.lock().map(|l| l.len() as u64).unwrap_or(0)
    }

    fn best(&self) -> Result<Evaluation> {
        self.log
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
            .min_by(|a, b| a.misfit.total_cmp(&b.misfit))
            .cloned()
            .ok_or_else(|| Error::NotConverged {
                level: 0,
                reason: "no design evaluated".into(),
            })
    }

    /// `method = "gradient"`: projected Levenberg–Marquardt on the scaled parameters
    /// $u \in [0, 1]^m$ with the residuals $r = ((\bar F - F_\star)/F_\star, (w - w_\star)/w_\star)$
    /// (the misfit is $|r|^2$) and their exact-sensitivity Jacobian $J$: the step solves
    /// $(J^\top J + \mu\,\mathrm{diag}(J^\top J))\,\Delta u = -J^\top r$ and is clipped to the box; an
    /// accepted step (lower misfit) divides μ by 3, a rejected one multiplies it by 4. It
    /// stops at the tolerance, the budget, a point without a plateau (no Jacobian), or
    /// once μ exceeds 1e8 or the step is below [`MIN_STEP`] of every parameter's range.
    fn search_gradient(&self) -> Result<Evaluation> {
        let m = self.parameters.len();
        let t = self.spec.target;
        let spans: Vec<f64> = self.parameters.iter().map(|p| p.max - p.min).collect();
        let mut u: Vec<f64> = self
            .parameters
            .iter()
            .map(|p| (p.start - p.min) / (p.max - p.min))
            .collect();
        let (e, mut jac) = self.evaluate_with_jacobian(&self.to_values(&u).0);
        let mut current = e.clone();
        self.log_evaluation(e);
        let mut mu = 1e-3;
        while current.misfit > self.spec.search.tolerance
            && self.evaluations() < self.spec.search.max_evaluations
            && mu < 1e8
        {
            let (Some(j), Some(metrics)) = (&jac, &current.metrics) else {
                break;
            };
            let (Some(f), Some(w)) = (metrics.plateau_mean_force_n, metrics.plateau_width_mm)
            else {
                break;
            };
            let r = [
                (f - t.plateau_force_n) / t.plateau_force_n,
                (w - t.plateau_width_mm) / t.plateau_width_mm,
            ];
            // J in the scaled parameters: dr_i/du_j
            let jr = DMatrix::from_fn(2, m, |i, k| {
                j[k][i] * spans[k]
                    / if i == 0 {
                        t.plateau_force_n
                    } else {
                        t.plateau_width_mm
                    }
            });
            let jtj = jr.transpose() * &jr;
            let mut a = jtj.clone();
            for k in 0..m {
                a[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let g = jr.transpose() * DVector::from_row_slice(&r);
            let Some(step) = a.lu().solve(&(-g)) else {
                mu *= 4.0;
                continue;
            };
            let trial: Vec<f64> = u
                .iter()
                .zip(step.iter())
                .map(|(ui, si)| (ui + si).clamp(0.0, 1.0))
                .collect();
            if u.iter().zip(&trial).all(|(a, b)| (a - b).abs() < MIN_STEP) {
                // The step is below MIN_STEP of every range (or clipped away at the box).
                break;
            }
            let (e, tj) = self.evaluate_with_jacobian(&self.to_values(&trial).0);
            let better = e.misfit < current.misfit;
            self.log_evaluation(e.clone());
            if better {
                u = trial;
                current = e;
                jac = tj;
                mu /= 3.0;
            } else {
                mu *= 4.0;
            }
        }
        self.best()
    }

    /// `method = "nelder_mead"`.
    fn search_nelder_mead(&self) -> Result<Evaluation> {
        let m = self.parameters.len();
        let u0: Vec<f64> = self
            .parameters
            .iter()
            .map(|p| (p.start - p.min) / (p.max - p.min))
            .collect();
        let best = |log: &Mutex<Vec<Evaluation>>| {
            log.lock()
                .unwrap_or_else(|e| e.into_inner())
                .iter()
                .min_by(|a, b| a.misfit.total_cmp(&b.misfit))
                .cloned()
        };
        // Nelder–Mead, restarted once (smaller simplex) from the best point if the target
        // is not met: the metrics are piecewise smooth and a simplex can stall on a kink.
        let mut start = u0;
        let mut size = 0.25;
        for _round in 0..2 {
            let mut simplex = vec![DVector::from_vec(start.clone())];
            for i in 0..m {
                let mut u = start.clone();
                u[i] = if u[i] + size <= 1.0 {
                    u[i] + size
                } else {
                    u[i] - size
                };
                simplex.push(DVector::from_vec(u));
            }
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(self.spec.search.tolerance * 1e-3)
                .map_err(|e| Error::field("search.tolerance", e.to_string()))?;
            let used = self.log.lock().map(|l| l.len() as u64).unwrap_or(0);
            let max_iters = self.spec.search.max_evaluations.saturating_sub(used);
            if max_iters == 0 {
                break;
            }
            let target_cost = self.spec.search.tolerance;
            match Executor::new(Objective { design: self }, solver)
                .configure(|s| s.max_iters(max_iters).target_cost(target_cost))
                .run()
            {
                Ok(_) => {
                    let used = self.log.lock().map(|l| l.len() as u64).unwrap_or(0);
                    if used >= self.spec.search.max_evaluations {
                        break; // the budget ran out: a normal end of the search
                    }
                }
                Err(e) => {
                    return Err(Error::NotConverged {
                        level: 0,
                        reason: format!("design search: {e}"),
                    })
                }
            }
            match best(&self.log) {
                Some(b) if b.misfit > target_cost => {
                    start = self
                        .parameters
                        .iter()
                        .zip(&b.values)
                        .map(|(p, v)| (v - p.min) / (p.max - p.min))
                        .collect();
                    size = 0.05;
                }
                _ => break,
            }
        }
        best(&self.log).ok_or_else(|| Error::NotConverged {
            level: 0,
            reason: "no design evaluated".into(),
        })
    }
}

struct Objective<'a> {
    design: &'a Design,
}

impl CostFunction for Objective<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        let used = self.design.log.lock().map(|l| l.len() as u64).unwrap_or(0);
        if used >= self.design.spec.search.max_evaluations {
            // Past the budget every point costs the most, without a run: argmin's
            // Nelder–Mead unwraps the cost inside a shrink step, so an error here would
            // panic. The search ends at its iteration limit; nothing more is logged.
            return Ok(f64::MAX);
        }
        let (values, pen) = self.design.to_values(u.as_slice());
        let mut e = self.design.evaluate(&values);
        e.misfit += 10.0 * pen;
        let j = e.misfit;
        self.design
            .log
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(e);
        Ok(j)
    }
}

/// One row of `evaluations.csv`.
#[derive(serde::Serialize)]
struct EvaluationRow<'a> {
    evaluation: usize,
    /// The parameter values, one column per parameter.
    values: &'a [f64],
    misfit: f64,
    plateau_mean_force_n: Option<f64>,
    plateau_width_mm: Option<f64>,
    plateau_start_mm: Option<f64>,
    plateau_end_mm: Option<f64>,
    lock_onset_mm: Option<f64>,
    message: &'a str,
}

/// CSV of the evaluation log (`evaluations.csv`).
pub fn log_csv(design: &Design) -> Result<String> {
    let mut cols: Vec<String> = vec!["evaluation".into()];
    cols.extend(design.parameters.iter().map(|p| p.key.to_string()));
    cols.extend(
        [
            "misfit",
            "plateau_mean_force_n",
            "plateau_width_mm",
            "plateau_start_mm",
            "plateau_end_mm",
            "lock_onset_mm",
            "message",
        ]
        .map(String::from),
    );
    let mut s = crate::output::csv_header(&cols)?;
    s.push('\n');
    let log = design.log.lock().unwrap_or_else(|e| e.into_inner());
    for (i, e) in log.iter().enumerate() {
        let m = e.metrics.as_ref();
        let row = EvaluationRow {
            evaluation: i,
            values: &e.values,
            misfit: e.misfit,
            plateau_mean_force_n: m.and_then(|m| m.plateau_mean_force_n),
            plateau_width_mm: m.and_then(|m| m.plateau_width_mm),
            plateau_start_mm: m.and_then(|m| m.plateau_start_mm),
            plateau_end_mm: m.and_then(|m| m.plateau_end_mm),
            lock_onset_mm: m.and_then(|m| m.lock_onset_mm),
            message: &e.message,
        };
        s.push_str(&crate::output::csv_row(&row)?);
        s.push('\n');
    }
    Ok(s)
}

/// The contents of `design.toml`: the search's outcome.
#[derive(Clone, Debug, serde::Serialize)]
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) struct DesignSummary {
    /// The design's name.
    pub design: String,
    /// Designs evaluated.
    pub evaluations: usize,
    /// Misfit of the best design.
    pub misfit: f64,
    /// Target plateau force, in N.
    pub target_plateau_force_n: f64,
    /// Target plateau width, in mm.
    pub target_plateau_width_mm: f64,
    /// Mean plateau force of the best design, in N (absent if it has no plateau).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plateau_mean_force_n: Option<f64>,
    /// Plateau width of the best design, in mm (absent if it has no plateau).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plateau_width_mm: Option<f64>,
    /// The best parameter values by scene key.
    pub parameters: toml::Table,
}

#[cfg_attr(not(feature = "cli"), allow(dead_code))] // written by the command line only
impl DesignSummary {
    /// The summary of a finished search with best evaluation `best`.
    pub(crate) fn new(design: &Design, best: &Evaluation) -> Self {
        let t = design.spec.target;
        let evaluations = design.log.lock().map(|l| l.len()).unwrap_or(0);
        DesignSummary {
            design: design.spec.name.clone(),
            evaluations,
            misfit: best.misfit,
            target_plateau_force_n: t.plateau_force_n,
            target_plateau_width_mm: t.plateau_width_mm,
            plateau_mean_force_n: best.metrics.as_ref().and_then(|m| m.plateau_mean_force_n),
            plateau_width_mm: best.metrics.as_ref().and_then(|m| m.plateau_width_mm),
            parameters: design
                .parameters
                .iter()
                .zip(&best.values)
                .map(|(p, v)| {
                    let v = if p.integer {
                        toml::Value::Integer(v.round() as i64)
                    } else {
                        toml::Value::Float(*v)
                    };
                    (p.key.to_string(), v)
                })
                .collect(),
        }
    }
}

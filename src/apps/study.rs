//! `braidmesh study accuracy`: what accuracy costs in time.
//!
//! Runs the scene's whole load path for a set of discretizations and solver tolerances and
//! compares each run with the finest one at the same displacement levels (every run uses
//! the scene's levels). Reported per run: the largest relative force error before locking
//! and in the locked regime (separately: the locked regime converges more slowly), the
//! largest relative energy error, the largest locked-length error, the wall time of the
//! whole path, and the Newton iterations.
//!
//! Design (the full 6 × 4 × 4 product is not needed to see the effects):
//! * the n × tolerance grid at q = 3 (the default quadrature),
//! * the q sweep at n = 43 and at n = 341 with the finest tolerance,
//! * the scene's own settings (the defaults unless the scene overrides them).
//!
//! The finest run (largest n, largest q, smallest tolerance) is the reference. The height
//! tolerance is tied to the gradient tolerance as `height = gradient / 10` (relative to H0),
//! the ratio of the defaults (1e-9, 1e-10).

use crate::error::{Error, Result};
use crate::io::scene::Resolved;
use crate::path::fronts::LockFront;
use crate::run::{RunOptions, Simulation};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// One setting of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    /// Coefficients per field.
    pub n: usize,
    /// Gauss points per span.
    pub q: usize,
    /// Gradient tolerance (scaled units); the height tolerance is a tenth of it.
    pub tol: f64,
    /// The lock-front formulation (`discretization.lock_front`).
    pub lock_front: LockFront,
}

/// The grid of a study: which n, q and tolerances, and the default point.
#[derive(Clone, Debug)]
pub struct Design {
    /// B-spline coefficients per field n of the n × tolerance grid (default 11, 21, 43,
    /// 85, 171, 341); the largest is the reference's.
    pub ns: Vec<usize>,
    /// Gauss points per span q of the q sweeps (default 2, 3, 4, 5); the largest is the
    /// reference's.
    pub qs: Vec<usize>,
    /// Gradient tolerances of the grid, scaled units (default 1e-4, 1e-6, 1e-8, 1e-10); the
    /// smallest is the reference's and that of the q sweeps.
    pub tols: Vec<f64>,
    /// q of the n × tolerance grid.
    pub grid_q: usize,
    /// n values of the q sweeps (at the smallest tolerance).
    pub q_sweep_ns: Vec<usize>,
    /// Timing: repeat a run until this much time was spent (at most `max_repeats`), take the
    /// fastest.
    pub min_timing_seconds: f64,
    /// Largest number of repeats of one run for timing (default 40; at least one run).
    pub max_repeats: usize,
    /// The lock-front formulations compared, each on the whole grid (default fitted and
    /// coefficient bounds); the first one's finest run is the reference.
    pub lock_fronts: Vec<LockFront>,
}

impl Default for Design {
    fn default() -> Self {
        Design {
            ns: vec![11, 21, 43, 85, 171, 341],
            qs: vec![2, 3, 4, 5],
            tols: vec![1e-4, 1e-6, 1e-8, 1e-10],
            grid_q: 3,
            q_sweep_ns: vec![43, 341],
            min_timing_seconds: 1.0,
            max_repeats: 40,
            lock_fronts: vec![LockFront::Fitted, LockFront::CoefficientBounds],
        }
    }
}

impl Design {
    /// The settings run, the reference (finest) first, without duplicates.
    pub fn settings(&self, scene_default: Setting) -> Vec<Setting> {
        let nmax = *self.ns.iter().max().unwrap_or(&43);
        let qmax = *self.qs.iter().max().unwrap_or(&3);
        let tmin = self.tols.iter().cloned().fold(f64::INFINITY, f64::min);
        let fronts = if self.lock_fronts.is_empty() {
            vec![scene_default.lock_front]
        } else {
            self.lock_fronts.clone()
        };
        let mut out = vec![Setting {
            n: nmax,
            q: qmax,
            tol: tmin,
            lock_front: fronts[0],
        }];
        let mut push = |s: Setting| {
            if !out.contains(&s) {
                out.push(s);
            }
        };
        for &lock_front in &fronts {
            for &n in &self.ns {
                for &tol in &self.tols {
                    push(Setting {
                        n,
                        q: self.grid_q,
                        tol,
                        lock_front,
                    });
                }
            }
            for &n in &self.q_sweep_ns {
                for &q in &self.qs {
                    push(Setting {
                        n,
                        q,
                        tol: tmin,
                        lock_front,
                    });
                }
            }
            push(Setting {
                n: nmax,
                q: qmax,
                tol: tmin,
                lock_front,
            });
        }
        push(scene_default);
        out
    }

    /// A one-line statement of the design (written into the outputs).
    pub fn describe(&self) -> String {
        format!(
            "lock fronts {:?}, each on the n × tolerance grid n ∈ {:?}, tol ∈ {:?} at q = {}; q sweep q ∈ {:?} at n ∈ {:?} with tol = {:e}; plus the scene's own setting. Reference: the finest run of the first formulation. Height tolerance = tol/10 (relative to H0). Wall time: fastest of up to {} repeats (stopping once {} s are spent), one thread.",
            self.lock_fronts
                .iter()
                .map(|l| l.as_str())
                .collect::<Vec<_>>(),
            self.ns,
            self.tols,
            self.grid_q,
            self.qs,
            self.q_sweep_ns,
            self.tols.iter().cloned().fold(f64::INFINITY, f64::min),
            self.max_repeats,
            self.min_timing_seconds
        )
    }
}

/// The SI results of one run, per level.
#[derive(Clone, Debug)]
pub struct SettingRun {
    /// The setting run.
    pub setting: Setting,
    /// Whether this is the scene's own setting.
    pub is_scene_default: bool,
    /// Displacement of each level (mm).
    pub displacement: Vec<f64>,
    /// Per level: force (N), energy (J), locked length (mm).
    pub force: Vec<f64>,
    /// Energy per level (J).
    pub energy: Vec<f64>,
    /// Locked length per level, in mm.
    pub locked: Vec<f64>,
    /// Wall time of the whole path (s), fastest of the repeats.
    pub seconds: f64,
    /// Newton iterations of the whole path.
    pub newton: u64,
    /// Why the path stopped early, if it did (then the per-level vectors are shorter).
    pub failure: Option<String>,
    /// Fitted runs: the levels that stand with the coefficient bounds although they hold a
    /// contact ([`crate::RunResult::unfitted_levels`]).
    pub unfitted: Vec<usize>,
}

/// Errors of a run against the reference.
#[derive(Clone, Copy, Debug, Default)]
pub struct Errors {
    /// Largest relative force error over the levels before locking (reference locked
    /// length 0; the unloaded level, F = 0, is skipped).
    pub force_free: f64,
    /// Largest relative force error over the locked levels (unloaded level skipped).
    pub force_locked: f64,
    /// Largest relative energy error (unloaded level skipped).
    pub energy: f64,
    /// Largest locked-length error (mm).
    pub locked_mm: f64,
}

impl Errors {
    /// The force error over the whole path.
    pub fn force(&self) -> f64 {
        self.force_free.max(self.force_locked)
    }
}

/// Run one setting of a scene: path, SI results, fastest wall time of the repeats.
pub fn run_setting(
    base: &Resolved,
    s: Setting,
    is_scene_default: bool,
    d: &Design,
) -> Result<SettingRun> {
    let mut r = base.clone();
    r.coefficients = s.n;
    r.quadrature_points = s.q;
    r.gradient_tolerance = s.tol;
    r.height_tolerance = s.tol / 10.0;
    r.lock_front = s.lock_front;
    let sim = Simulation::new(&r)?;
    let options = RunOptions {
        profiles: false,
        plateau_fraction: None,
        ..RunOptions::default()
    };
    let mut best = f64::INFINITY;
    let mut spent = 0.0;
    let mut outcome = None;
    for _ in 0..d.max_repeats.max(1) {
        let out = sim.run_with(&options, |_| {});
        let t = out.solve_seconds;
        best = best.min(t);
        spent += t;
        let failed = out.failure.is_some();
        outcome = Some(out);
        if spent >= d.min_timing_seconds || failed {
            break;
        }
    }
    let Some(out) = outcome else {
        return Err(Error::Inadmissible("the study ran no repeat".into()));
    };
    Ok(SettingRun {
        setting: s,
        is_scene_default,
        displacement: out.rows.iter().map(|r| r.displacement_mm).collect(),
        force: out.rows.iter().map(|r| r.force_n).collect(),
        energy: out.rows.iter().map(|r| r.energy_j).collect(),
        locked: out.rows.iter().map(|r| r.locked_length_mm).collect(),
        seconds: best,
        newton: out.newton_iterations,
        failure: out.failure.map(|e| e.message),
        unfitted: out.unfitted_levels,
    })
}

/// Errors of `run` against `reference` at the common levels.
pub fn errors(run: &SettingRun, reference: &SettingRun) -> Errors {
    let mut e = Errors::default();
    let fscale = reference.force.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let escale = reference.energy.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let levels = run.force.len().min(reference.force.len());
    for k in 0..levels {
        let fr = reference.force[k];
        // The unloaded level (k = 0) carries no force by physics; its reported multiplier
        // is 0 or a round-off value depending on whether every θ coefficient sits exactly
        // on θmax, which would make its relative error meaningless (1 for every run).
        if k > 0 && fr.abs() > 1e-9 * fscale {
            let rel = (run.force[k] - fr).abs() / fr.abs();
            if reference.locked[k] > 0.0 {
                e.force_locked = e.force_locked.max(rel);
            } else {
                e.force_free = e.force_free.max(rel);
            }
        }
        let er = reference.energy[k];
        if er.abs() > 1e-9 * escale {
            e.energy = e.energy.max((run.energy[k] - er).abs() / er.abs());
        }
        e.locked_mm = e.locked_mm.max((run.locked[k] - reference.locked[k]).abs());
    }
    if levels < reference.force.len() {
        // an incomplete path has no error bound
        e.force_free = f64::INFINITY;
        e.force_locked = f64::INFINITY;
    }
    e
}

/// Wall time of one Newton step at `n` coefficients and `q` points per span: the model
/// (value, gradient, banded Hessian) at a realistic state (the middle level of the path,
/// solved first), the trust-region step (banded LDLᵀ) and the trial value; fastest of
/// repeats filling `min_seconds`. `None` if the path fails before the middle level.
pub fn newton_step_seconds(
    base: &Resolved,
    n: usize,
    q: usize,
    min_seconds: f64,
) -> Result<Option<f64>> {
    use crate::solver::augmented_lagrangian::Augmented;
    use crate::solver::trust_region::{trust_region_step, BoundedObjective};
    use crate::solver::ConstrainedProblem;
    let mut r = base.clone();
    r.coefficients = n;
    r.quadrature_points = q;
    let sim = Simulation::new(&r)?;
    let loads = sim.loads();
    let k = loads.len() / 2;
    let out =
        crate::path::continuation::follow(sim.problem(), &loads[..=k], sim.settings(), |_| {});
    let Some(pt) = out.points.get(k) else {
        return Ok(None);
    };
    let p = sim.problem();
    let obj = Augmented::one(p, -pt.force, sim.settings().penalty, pt.height);
    // start a little away from the solution so that the step is not zero
    let x: Vec<f64> = pt.x.iter().map(|v| v * (1.0 - 1e-4)).collect();
    let (lo, hi) = p.bounds();
    let mut best = f64::INFINITY;
    let mut spent = 0.0;
    let mut reps = 0;
    while (spent < min_seconds || reps < 5) && reps < 100_000 {
        let t0 = Instant::now();
        let Some(m) = obj.model(&x) else {
            return Ok(None);
        };
        let st = trust_region_step(&m.h, &m.g, sim.settings().radius);
        let trial: Vec<f64> = (0..x.len())
            .map(|i| (x[i] + st[i]).clamp(lo[i], hi[i]))
            .collect();
        std::hint::black_box(obj.value(&trial));
        let t = t0.elapsed().as_secs_f64();
        best = best.min(t);
        spent += t;
        reps += 1;
    }
    Ok(Some(best))
}

/// Least-squares slope of log y against log x.
pub fn loglog_slope(pts: &[(f64, f64)]) -> f64 {
    let m = pts.len() as f64;
    let lx: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
    let ly: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
    let mx = lx.iter().sum::<f64>() / m;
    let my = ly.iter().sum::<f64>() / m;
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Indices of the Pareto-optimal runs (no other run is both faster and more accurate),
/// sorted by time.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    let mut out = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            out.push(i);
        }
    }
    out
}

/// The whole study: runs, errors, the exponent of time per Newton step.
#[derive(Clone, Debug)]
pub struct Study {
    /// Name of the scene studied.
    pub scene: String,
    /// The grid of settings.
    pub design: Design,
    /// The runs, the reference (finest) first.
    pub runs: Vec<SettingRun>,
    /// Errors of each run against the reference, same order as `runs` (zero for the
    /// reference itself).
    pub errors: Vec<Errors>,
    /// (n, seconds) of one Newton step (assembly, trust-region step, trial value) at the
    /// grid's q, measured on its own (fastest of many repeats).
    pub newton_step: Vec<(f64, f64)>,
}

impl Study {
    /// Run a study of `base` (a resolved scene); `progress` is called before each run.
    pub fn run(
        base: &Resolved,
        design: Design,
        mut progress: impl FnMut(usize, usize, &Setting),
    ) -> Result<Study> {
        let scene_default = Setting {
            n: base.coefficients,
            q: base.quadrature_points,
            tol: base.gradient_tolerance,
            lock_front: base.lock_front,
        };
        let settings = design.settings(scene_default);
        let mut runs = Vec::with_capacity(settings.len());
        for (i, s) in settings.iter().enumerate() {
            progress(i, settings.len(), s);
            runs.push(run_setting(base, *s, *s == scene_default, &design)?);
        }
        if let Some(f) = &runs[0].failure {
            return Err(Error::Inadmissible(format!(
                "the reference run (n = {}, q = {}, tol = {:e}) failed: {f}",
                runs[0].setting.n, runs[0].setting.q, runs[0].setting.tol
            )));
        }
        let errors = runs.iter().map(|r| errors(r, &runs[0])).collect();
        let mut newton_step = Vec::new();
        for &n in &design.ns {
            if let Some(t) = newton_step_seconds(base, n, design.grid_q, 0.05)? {
                newton_step.push((n as f64, t));
            }
        }
        Ok(Study {
            scene: base.name.clone(),
            design,
            runs,
            errors,
            newton_step,
        })
    }

    /// (n, time per Newton step in s) at the grid's q and the given tolerance.
    pub fn step_times(&self, tol: f64) -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = self
            .runs
            .iter()
            .filter(|r| {
                r.setting.q == self.design.grid_q
                    && r.setting.tol == tol
                    && r.failure.is_none()
                    && r.newton > 0
            })
            .map(|r| (r.setting.n as f64, r.seconds / r.newton as f64))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }

    /// Exponent p of time per Newton step ∝ n^p, fitted over n ≥ `from_n`, at the smallest
    /// tolerance of the grid.
    pub fn step_exponent(&self, from_n: usize) -> Option<f64> {
        let tol = self
            .design
            .tols
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let pts: Vec<(f64, f64)> = self
            .step_times(tol)
            .into_iter()
            .filter(|p| p.0 >= from_n as f64)
            .collect();
        (pts.len() >= 2).then(|| loglog_slope(&pts))
    }

    /// The cheapest run whose force error over the whole path is at most `target`.
    pub fn cheapest_for(&self, target: f64) -> Option<usize> {
        self.cheapest_by(target, |e| e.force())
    }

    /// The cheapest run whose error `metric` is at most `target`.
    pub fn cheapest_by(&self, target: f64, metric: impl Fn(&Errors) -> f64) -> Option<usize> {
        (0..self.runs.len())
            .filter(|&i| i > 0 && self.runs[i].failure.is_none())
            .filter(|&i| metric(&self.errors[i]) <= target)
            .min_by(|&a, &b| self.runs[a].seconds.total_cmp(&self.runs[b].seconds))
    }

    /// The Markdown report: design, table, recommendations, cost exponent.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Accuracy and cost: `{}`\n", self.scene);
        let _ = writeln!(s, "Design: {}\n", self.design.describe());
        let r0 = &self.runs[0].setting;
        let _ = writeln!(
            s,
            "Errors are against the reference run ({}) n = {}, q = {}, tol = {:e}, at the same {} displacement levels. \
             Force errors are the largest relative error over the levels before locking and over the locked levels; \
             energy: largest relative error; locked length: largest absolute error. `*` marks the scene's own \
             setting, `P` the Pareto front (force error over the whole path against time).\n",
            r0.lock_front.as_str(),
            r0.n,
            r0.q,
            r0.tol,
            self.runs[0].force.len()
        );
        let pts: Vec<(f64, f64)> = self
            .runs
            .iter()
            .zip(&self.errors)
            .enumerate()
            .map(|(i, (r, e))| {
                if i == 0 {
                    (f64::NAN, f64::NAN)
                } else {
                    (r.seconds, e.force())
                }
            })
            .collect();
        let front = pareto(&pts);
        let _ = writeln!(
            s,
            "| lock front | n | q | tol | force error (before locking) | force error (locked) | energy error | locked length error [mm] | time [ms] | Newton iterations | ms per Newton step | |"
        );
        let _ = writeln!(
            s,
            "|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|"
        );
        let mut order: Vec<usize> = (0..self.runs.len()).collect();
        order.sort_by_key(|&i| {
            let st = &self.runs[i].setting;
            (
                st.lock_front != self.runs[0].setting.lock_front,
                st.q,
                st.n,
                (-st.tol.log10() * 100.0) as i64,
            )
        });
        for i in order {
            let r = &self.runs[i];
            let e = &self.errors[i];
            let mut mark = String::new();
            if i == 0 {
                mark.push_str("reference ");
            }
            if r.is_scene_default {
                mark.push('*');
            }
            if front.contains(&i) {
                mark.push('P');
            }
            if let Some(f) = &r.failure {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:e} | failed: {} | | | | {:.2} | {} | | {} |",
                    r.setting.lock_front.as_str(),
                    r.setting.n,
                    r.setting.q,
                    r.setting.tol,
                    f.replace('|', "/"),
                    r.seconds * 1e3,
                    r.newton,
                    mark
                );
                continue;
            }
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:e} | {} | {} | {} | {} | {:.2} | {} | {:.4} | {} |",
                r.setting.lock_front.as_str(),
                r.setting.n,
                r.setting.q,
                r.setting.tol,
                sci(e.force_free),
                sci(e.force_locked),
                sci(e.energy),
                sci(e.locked_mm),
                r.seconds * 1e3,
                r.newton,
                r.seconds * 1e3 / r.newton.max(1) as f64,
                mark.trim()
            );
        }
        let _ = writeln!(s);
        for target in [1e-3, 1e-6] {
            for (what, metric) in [
                ("whole path", (|e: &Errors| e.force()) as fn(&Errors) -> f64),
                ("before locking", |e: &Errors| e.force_free),
            ] {
                let floor = self
                    .reference_error()
                    .iter()
                    .filter(|r| what == "whole path" || r.0 == "before locking")
                    .map(|r| (r.4, r.3, r.0))
                    .max_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((e_ref, p, regime)) = floor.filter(|f| f.0 > target) {
                    let nref = self.runs[0].setting.n as f64;
                    let _ = writeln!(
                        s,
                        "- Force accuracy {target:e} ({what}): not resolved by this grid: the reference itself is only about {} accurate in the {regime} (order {p:.1} in n), so about n ≈ {:.0} coefficients would be needed.",
                        sci(e_ref),
                        nref * (e_ref / target).powf(1.0 / p)
                    );
                    continue;
                }
                match self.cheapest_by(target, metric) {
                    Some(i) => {
                        let r = &self.runs[i];
                        let _ = writeln!(
                            s,
                            "- Force accuracy {target:e} ({what}): cheapest run {} n = {}, q = {}, tol = {:e}: {:.2} ms, {} Newton iterations (measured error {}).",
                            r.setting.lock_front.as_str(),
                            r.setting.n,
                            r.setting.q,
                            r.setting.tol,
                            r.seconds * 1e3,
                            r.newton,
                            sci(metric(&self.errors[i]))
                        );
                    }
                    None => {
                        let _ = writeln!(
                            s,
                            "- Force accuracy {target:e} ({what}): no run other than the reference reaches it."
                        );
                    }
                }
            }
        }
        if self.newton_step.len() >= 2 {
            let upper: Vec<(f64, f64)> = self
                .newton_step
                .iter()
                .cloned()
                .filter(|p| p.0 >= 43.0)
                .collect();
            let _ = writeln!(
                s,
                "- Time of one Newton step (assembly + trust-region step + trial value, measured alone) at q = {}: {}. Exponent p of t ∝ n^p: {:.2} over all n, {:.2} over n ≥ 43 (banded LDLᵀ: linear growth expected).",
                self.design.grid_q,
                self.newton_step
                    .iter()
                    .map(|(n, t)| format!("n = {n}: {:.1} µs", t * 1e6))
                    .collect::<Vec<_>>()
                    .join(", "),
                loglog_slope(&self.newton_step),
                if upper.len() >= 2 { loglog_slope(&upper) } else { f64::NAN }
            );
        }
        if let (Some(all), Some(upper)) = (self.step_exponent(0), self.step_exponent(43)) {
            let _ = writeln!(
                s,
                "- From the whole paths (time / Newton iterations, includes the per-level work) at q = {}: p = {all:.2} over all n, {upper:.2} over n ≥ 43.",
                self.design.grid_q
            );
        }
        s.push_str(&self.unfitted_note());
        s.push_str(&self.reference_error_note());
        s
    }

    /// Whether the fitted runs followed every locked level, as a Markdown bullet: the
    /// reference's own levels that stand with the coefficient bounds are named (the errors
    /// of every run at those levels are against a coefficient-bound reference state).
    pub fn unfitted_note(&self) -> String {
        let r0 = &self.runs[0];
        let mm: Vec<String> = r0
            .unfitted
            .iter()
            .map(|k| {
                format!(
                    "{:.2}",
                    r0.displacement.get(*k).copied().unwrap_or(f64::NAN)
                )
            })
            .collect();
        let fitted_runs: Vec<&SettingRun> = self
            .runs
            .iter()
            .filter(|r| r.setting.lock_front == LockFront::Fitted)
            .collect();
        if fitted_runs.is_empty() {
            return String::new();
        }
        let mut out = String::new();
        if self.runs[0].setting.lock_front == LockFront::Fitted {
            if mm.is_empty() {
                let _ = writeln!(
                    out,
                    "- The reference followed every level that holds a contact with fitted fronts (none stands with the coefficient bounds)."
                );
            } else {
                let _ = writeln!(
                    out,
                    "- **The reference did not fit the fronts at {} level(s)** (δ = {} mm): they stand with the coefficient bounds, so the errors there are against a coefficient-bound state.",
                    mm.len(),
                    mm.join(", ")
                );
            }
        }
        let others: Vec<String> = fitted_runs
            .iter()
            .skip(usize::from(
                self.runs[0].setting.lock_front == LockFront::Fitted,
            ))
            .filter(|r| !r.unfitted.is_empty())
            .map(|r| {
                format!(
                    "n = {}, q = {}, tol = {:e}: {}",
                    r.setting.n,
                    r.setting.q,
                    r.setting.tol,
                    r.unfitted.len()
                )
            })
            .collect();
        if others.is_empty() {
            let _ = writeln!(
                out,
                "- Every other fitted run fitted the fronts at every level that holds a contact."
            );
        } else {
            let _ = writeln!(
                out,
                "- Fitted runs with levels that stand with the coefficient bounds (their number): {}.",
                others.join("; ")
            );
        }
        out
    }

    /// Estimates of the reference's own force error, before locking and in the locked
    /// regime, from the observed convergence in n (the two finest n of the grid below the
    /// reference's n, at the finest tolerance): with e ∝ n^(−p),
    /// e(n_ref) ≈ e(n_b)/((n_ref/n_b)^p − 1). Returns (regime, n_a, n_b, p, estimate).
    pub fn reference_error(&self) -> Vec<(&'static str, usize, usize, f64, f64)> {
        self.observed_order(self.runs[0].setting.lock_front)
    }

    /// [`Study::reference_error`] from the grid runs of formulation `lock_front`: its
    /// observed order, and what the error of its own run at the reference's n would be.
    pub fn observed_order(
        &self,
        lock_front: LockFront,
    ) -> Vec<(&'static str, usize, usize, f64, f64)> {
        let tol = self
            .design
            .tols
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let mut grid: Vec<(usize, Errors)> = self
            .runs
            .iter()
            .zip(&self.errors)
            .filter(|(r, _)| {
                r.setting.q == self.design.grid_q
                    && r.setting.tol == tol
                    && r.setting.lock_front == lock_front
                    && r.failure.is_none()
            })
            .map(|(r, e)| (r.setting.n, *e))
            .collect();
        grid.sort_by_key(|g| g.0);
        let nref = self.runs[0].setting.n;
        grid.retain(|g| g.0 < nref);
        if grid.len() < 2 {
            return Vec::new();
        }
        let (a, b) = (&grid[grid.len() - 2], &grid[grid.len() - 1]);
        let mut out = Vec::new();
        for (name, ea, eb) in [
            ("before locking", a.1.force_free, b.1.force_free),
            ("locked regime", a.1.force_locked, b.1.force_locked),
        ] {
            let p = (ea / eb).ln() / (b.0 as f64 / a.0 as f64).ln();
            let e = eb / ((nref as f64 / b.0 as f64).powf(p) - 1.0);
            // A stalled error (order below 1/2) gives no estimate.
            if p.is_finite() && p >= 0.5 && e.is_finite() {
                out.push((name, a.0, b.0, p, e));
            }
        }
        out
    }

    /// The reference-error estimates as Markdown bullets.
    pub fn reference_error_note(&self) -> String {
        let mut out = String::new();
        let r0 = self.runs[0].setting.lock_front;
        for (name, na, nb, p, e) in self.reference_error() {
            let _ = writeln!(
                out,
                "- Observed order of convergence in n of the force ({name}, {}), from n = {na} and {nb}: {p:.1}; the reference's own force error ({name}) is then about {} (smaller errors against it are not resolved).",
                r0.as_str(),
                sci(e)
            );
        }
        for lf in self.design.lock_fronts.iter().filter(|l| **l != r0) {
            for (name, na, nb, p, _) in self.observed_order(*lf) {
                let _ = writeln!(
                    out,
                    "- Observed order of convergence in n of the force ({name}, {}), from n = {na} and {nb}: {p:.1}.",
                    lf.as_str()
                );
            }
            // Cross-check: the other formulation's finest run against the reference.
            if let Some(i) = (1..self.runs.len()).find(|&i| {
                let st = &self.runs[i].setting;
                st.lock_front == *lf
                    && st.n == self.runs[0].setting.n
                    && st.q == self.runs[0].setting.q
                    && st.tol == self.runs[0].setting.tol
                    && self.runs[i].failure.is_none()
            }) {
                let e = &self.errors[i];
                let _ = writeln!(
                    out,
                    "- Cross-check: the {} run at the reference's n, q and tol differs from the reference by {} (force, before locking), {} (force, locked) and {} mm (locked length).",
                    lf.as_str(),
                    sci(e.force_free),
                    sci(e.force_locked),
                    sci(e.locked_mm)
                );
            }
        }
        out
    }

    /// The runs as CSV.
    pub fn csv(&self) -> Result<String> {
        /// One row of `accuracy.csv`.
        #[derive(serde::Serialize)]
        struct Row<'a> {
            n: usize,
            q: usize,
            tol: f64,
            force_error_free: f64,
            force_error_locked: f64,
            energy_error: f64,
            locked_length_error_mm: f64,
            seconds: f64,
            newton_iterations: u64,
            scene_default: bool,
            failure: &'a str,
            lock_front: &'static str,
            unfitted_levels: usize,
        }
        let rows: Vec<Row> = self
            .runs
            .iter()
            .zip(&self.errors)
            .map(|(r, e)| Row {
                n: r.setting.n,
                q: r.setting.q,
                tol: r.setting.tol,
                force_error_free: e.force_free,
                force_error_locked: e.force_locked,
                energy_error: e.energy,
                locked_length_error_mm: e.locked_mm,
                seconds: r.seconds,
                newton_iterations: r.newton,
                scene_default: r.is_scene_default,
                failure: r.failure.as_deref().unwrap_or(""),
                lock_front: r.setting.lock_front.as_str(),
                unfitted_levels: r.unfitted.len(),
            })
            .collect();
        crate::io::output::csv_text(
            "n,q,tol,force_error_free,force_error_locked,energy_error,locked_length_error_mm,seconds,newton_iterations,scene_default,failure,lock_front,unfitted_levels",
            &rows,
        )
    }

    /// The log–log plot of force error against wall time, Pareto front marked, in the
    /// style of [`crate::plot`]: the SVG text (`path` names it in errors).
    #[cfg(feature = "plots")]
    pub fn svg(&self, path: &Path) -> Result<String> {
        // The legend goes below the axes (it has up to 10 entries): one row each.
        let rows = self.design.tols.len() + self.design.lock_fronts.len().max(1) + 3;
        let legend_px = crate::plot::legend_rows_px(rows);
        crate::plot::svg_canvas(path, (crate::plot::COLUMN_PX, 600 + legend_px), |root| {
            self.draw_plot(root)
        })
    }

    #[cfg(feature = "plots")]
    fn draw_plot<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        use crate::plot::{
            draw_legend, tick_log, Corner, Entry, Marker, AXIS_PX, BLUE, FAMILY, GREY, INK,
            NOTE_PX, ORANGE, SKY, TICK_PX, TITLE_PX, VERMILLION,
        };
        use plotters::prelude::*;
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        // Errors below round-off are drawn at a floor so that the log axis stays finite.
        const FLOOR: f64 = 1e-13;
        let pts: Vec<(f64, f64, usize)> = self
            .runs
            .iter()
            .zip(&self.errors)
            .enumerate()
            .skip(1)
            .filter(|(_, (r, e))| r.failure.is_none() && e.force().is_finite())
            .map(|(i, (r, e))| (r.seconds * 1e3, e.force().max(FLOOR), i))
            .collect();
        root.fill(&WHITE).map_err(e)?;
        if pts.is_empty() {
            return Ok(());
        }
        let (_, full_h) = root.dim_in_pixel();
        let (axes, below) = root.split_vertically(600.min(full_h));
        let (mut tmin, mut tmax, mut emin, mut emax) =
            (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
        for p in &pts {
            tmin = tmin.min(p.0);
            tmax = tmax.max(p.0);
            emin = emin.min(p.1);
            emax = emax.max(p.1);
        }
        let (t0, t1, e0, e1) = (tmin / 1.5, tmax * 3.0, emin / 3.0, emax * 5.0);
        let mut chart = ChartBuilder::on(&axes)
            .caption(
                format!("{}: force error against run time", self.scene),
                (FAMILY, TITLE_PX),
            )
            .margin(14)
            .margin_right(22)
            .x_label_area_size(62)
            .y_label_area_size(82)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("wall time of the whole path [ms] (one thread)")
            .y_desc("max relative force error")
            .y_label_formatter(&|v| tick_log(*v))
            .x_label_formatter(&|v| tick_log(*v))
            .label_style((FAMILY, TICK_PX))
            .axis_desc_style((FAMILY, AXIS_PX))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(e)?;
        let palette = [BLUE, ORANGE, SKY, VERMILLION];
        let tmin_grid = self
            .design
            .tols
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let mut entries = Vec::new();
        // The lock-front formulations in the order of the design: the first is drawn with
        // filled markers and a solid Pareto front, the second with open markers and a dashed
        // front, so that the two are told apart in colour, in greyscale and in the labels.
        let mut fronts_drawn: Vec<LockFront> = Vec::new();
        for r in &self.runs {
            if !fronts_drawn.contains(&r.setting.lock_front) {
                fronts_drawn.push(r.setting.lock_front);
            }
        }
        let filled = |lf: LockFront| fronts_drawn.first() == Some(&lf);
        let two = fronts_drawn.len() > 1;
        let tag = |lf: LockFront| {
            if two {
                format!(", {}", lock_front_short(lf))
            } else {
                String::new()
            }
        };
        // n × tol grid at grid_q: one colour per tolerance, one marker fill per formulation.
        for (k, tol) in self.design.tols.iter().enumerate() {
            let c = palette[k % palette.len()];
            for &lf in &fronts_drawn {
                let series: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|p| {
                        let s = &self.runs[p.2].setting;
                        s.tol == *tol && s.q == self.design.grid_q && s.lock_front == lf
                    })
                    .map(|p| (p.0, p.1))
                    .collect();
                let style = if filled(lf) {
                    c.filled()
                } else {
                    c.stroke_width(2)
                };
                chart
                    .draw_series(series.iter().map(|p| Circle::new(*p, 5, style)))
                    .map_err(e)?;
            }
            entries.push(Entry {
                label: format!("q = {}, tol = {tol:.0e}, n = 11…341", self.design.grid_q),
                color: c,
                line: None,
                marker: Marker::Dot,
                width: 2,
            });
        }
        let qsweep: Vec<(f64, f64, bool)> = pts
            .iter()
            .filter(|p| {
                let s = &self.runs[p.2].setting;
                s.q != self.design.grid_q && s.tol == tmin_grid
            })
            .map(|p| (p.0, p.1, filled(self.runs[p.2].setting.lock_front)))
            .collect();
        chart
            .draw_series(qsweep.iter().map(|p| {
                let style = if p.2 {
                    INK.filled()
                } else {
                    INK.stroke_width(2)
                };
                TriangleMarker::new((p.0, p.1), 7, style)
            }))
            .map_err(e)?;
        entries.push(Entry {
            label: format!(
                "q sweep at n ∈ {:?}, tol = {tmin_grid:.0e}",
                self.design.q_sweep_ns
            ),
            color: INK,
            line: None,
            marker: Marker::Triangle,
            width: 2,
        });
        // One Pareto front per formulation.
        let mut front: Vec<(f64, f64)> = Vec::new();
        for &lf in &fronts_drawn {
            let pp: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| self.runs[p.2].setting.lock_front == lf)
                .map(|p| (p.0, p.1))
                .collect();
            let f: Vec<(f64, f64)> = pareto(&pp).into_iter().map(|i| pp[i]).collect();
            let line = VERMILLION.stroke_width(crate::plot::THIN_PX);
            if filled(lf) {
                chart
                    .draw_series(LineSeries::new(f.clone(), line))
                    .map_err(e)?;
            } else {
                let (on, off) = crate::plot::dash(crate::plot::THIN_PX);
                chart
                    .draw_series(DashedLineSeries::new(f.clone(), on, off, line))
                    .map_err(e)?;
            }
            chart
                .draw_series(
                    f.iter()
                        .map(|p| Circle::new(*p, 8, VERMILLION.stroke_width(2))),
                )
                .map_err(e)?;
            entries.push(Entry {
                label: if two {
                    format!(
                        "Pareto front, {}{}",
                        lock_front_long(lf),
                        if filled(lf) {
                            " (filled markers)"
                        } else {
                            " (open markers)"
                        }
                    )
                } else {
                    "Pareto front".into()
                },
                color: VERMILLION,
                line: Some(!filled(lf)),
                marker: Marker::Ring,
                width: crate::plot::THIN_PX,
            });
            front.extend(f);
        }
        if let Some(p) = pts.iter().find(|p| self.runs[p.2].is_scene_default) {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (p.0, p.1),
                    9,
                    INK.stroke_width(2),
                )))
                .map_err(e)?;
            entries.push(Entry {
                label: "the scene's own setting".into(),
                color: INK,
                line: None,
                marker: Marker::Cross,
                width: 2,
            });
        }
        if let Some(floor) = self
            .reference_error()
            .iter()
            .map(|r| r.4)
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e))))
        {
            if floor > e0 && floor < e1 {
                chart
                    .draw_series(LineSeries::new(
                        vec![(t0, floor), (t1, floor)],
                        GREY.stroke_width(crate::plot::THIN_PX),
                    ))
                    .map_err(e)?;
                entries.push(Entry {
                    label: "error of the reference itself".into(),
                    color: GREY,
                    line: Some(false),
                    marker: Marker::None,
                    width: crate::plot::THIN_PX,
                });
            }
        }
        // Labels of the Pareto runs and the default run, in pixels: each goes right, left,
        // below or above its marker, wherever it overlaps no marker, no other label and
        // not the legend; a label with no free place is left out (the table has them all).
        let (px, py) = chart.plotting_area().get_pixel_range();
        let mut taken: Vec<(i32, i32, i32, i32)> = Vec::new();
        let marks: Vec<(i32, i32)> = pts
            .iter()
            .map(|p| chart.backend_coord(&(p.0, p.1)))
            .collect();
        for m in &marks {
            taken.push((m.0 - 8, m.1 - 8, m.0 + 8, m.1 + 8));
        }
        let overlaps = |a: &(i32, i32, i32, i32), b: &(i32, i32, i32, i32)| {
            a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
        };
        let font: TextStyle = (FAMILY, NOTE_PX - 3).into();
        let mut order: Vec<&(f64, f64, usize)> = pts.iter().collect();
        order.sort_by_key(|p| !self.runs[p.2].is_scene_default);
        let mut labels = Vec::new();
        for p in order {
            let s = &self.runs[p.2].setting;
            let is_default = self.runs[p.2].is_scene_default;
            if !(front.contains(&(p.0, p.1)) || is_default) {
                continue;
            }
            let text = format!("n={} q={} tol={:.0e}{}", s.n, s.q, s.tol, tag(s.lock_front));
            let (w, h) = root
                .estimate_text_size(&text, &font)
                .map(|(w, h)| (w as i32, h as i32))
                .unwrap_or((8 * text.len() as i32, 14));
            let m = chart.backend_coord(&(p.0, p.1));
            let candidates = [
                (m.0 + 11, m.1 - h / 2),
                (m.0 - 11 - w, m.1 - h / 2),
                (m.0 - w / 2, m.1 + 11),
                (m.0 - w / 2, m.1 - 11 - h),
            ];
            let fits = |b: &(i32, i32, i32, i32)| {
                b.0 >= px.start && b.2 <= px.end && b.1 >= py.start && b.3 <= py.end
            };
            if let Some(b) = candidates
                .iter()
                .map(|c| (c.0, c.1, c.0 + w, c.1 + h))
                .find(|b| fits(b) && !taken.iter().any(|t| overlaps(t, b)))
            {
                taken.push(b);
                labels.push((text, (b.0, b.1)));
            }
        }
        for (text, at) in labels {
            root.draw(&Text::new(
                text,
                at,
                font.clone().pos(Pos::new(HPos::Left, VPos::Top)),
            ))
            .map_err(e)?;
        }
        draw_legend(&below, &entries, Corner::Outside, (px.start, 4), 1)?;
        root.present().map_err(e)?;
        Ok(())
    }
}

/// The formulation's short name in plot labels.
#[cfg(feature = "plots")]
fn lock_front_short(lf: LockFront) -> &'static str {
    match lf {
        LockFront::Fitted => "fitted",
        LockFront::CoefficientBounds => "bounds",
    }
}

/// The formulation's scene value, as the legend names it.
#[cfg(feature = "plots")]
fn lock_front_long(lf: LockFront) -> String {
    format!("lock_front = {}", lf.as_str())
}

/// `1.23e-4`, or `0` for an exact zero.
fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() {
        format!("{v:.2e}")
    } else {
        "—".into()
    }
}

impl Study {
    /// Write `accuracy.md`, `accuracy.csv` and (with the `plots` feature) the plot
    /// `accuracy.svg`, with `accuracy.png` and `accuracy.pdf` rendered from it, into `out`
    /// (created).
    pub fn write(&self, out: &Path) -> Result<()> {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        crate::io::output::write_atomic(out, "accuracy.md", &self.markdown())?;
        crate::io::output::write_atomic(out, "accuracy.csv", &self.csv()?)?;
        #[cfg(feature = "plots")]
        crate::plot::write_figure(out, "accuracy", &self.svg(&out.join("accuracy.svg"))?)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::scene::Scene;

    #[test]
    fn pareto_front_and_slope() {
        let pts = [(1.0, 1e-2), (2.0, 1e-3), (3.0, 2e-3), (4.0, 1e-5)];
        assert_eq!(pareto(&pts), vec![0, 1, 3]);
        let lin: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0].iter().map(|&n| (n, 3.0 * n)).collect();
        assert!((loglog_slope(&lin) - 1.0).abs() < 1e-12);
    }

    /// The study runs end to end on a tiny grid (short path, small n).
    #[test]
    fn tiny_study_runs() {
        let text = include_str!("../../paper_cases/paper-darboux-clamped.toml")
            .replace("levels = 41", "levels = 5")
            .replace(
                "final_displacement_mm = 50.0",
                "final_displacement_mm = 10.0",
            );
        let scene = Scene::from_toml(&text, "tiny").unwrap();
        let base = scene.resolve().unwrap();
        let design = Design {
            ns: vec![11, 21],
            qs: vec![2, 3],
            tols: vec![1e-6, 1e-8],
            grid_q: 3,
            q_sweep_ns: vec![21],
            min_timing_seconds: 0.0,
            max_repeats: 1,
            lock_fronts: vec![LockFront::Fitted, LockFront::CoefficientBounds],
        };
        let dir = std::env::temp_dir().join(format!("braidmesh-study-{}", std::process::id()));
        let study = Study::run(&base, design, |_, _, _| {}).unwrap();
        study.write(&dir).unwrap();
        assert!(study.runs.iter().all(|r| r.failure.is_none()));
        // the reference is the finest setting
        let s0 = study.runs[0].setting;
        assert_eq!((s0.n, s0.q, s0.tol), (21, 3, 1e-8));
        // the error of the coarsest run, recomputed here from the two runs' forces: the
        // largest relative difference over the loaded levels (none locks by 10 mm)
        let coarse = study
            .runs
            .iter()
            .position(|r| r.setting.n == 11 && r.setting.q == 3 && r.setting.tol == 1e-8)
            .unwrap();
        let (c, r) = (&study.runs[coarse], &study.runs[0]);
        assert_eq!(c.force.len(), 5);
        assert!(r.locked.iter().all(|&l| l == 0.0));
        let want = (1..5)
            .map(|k| ((c.force[k] - r.force[k]) / r.force[k]).abs())
            .fold(0.0, f64::max);
        let got = study.errors[coarse];
        assert!(want > 1e-9, "n = 11 differs from n = 21: {want}");
        assert!(
            (got.force_free - want).abs() <= 1e-12 * want && got.force_locked == 0.0,
            "{got:?} vs {want}"
        );
        // n = 11 is further from the reference than n = 21 at q = 2
        let finer = study
            .runs
            .iter()
            .position(|r| r.setting.n == 21 && r.setting.q == 2 && r.setting.tol == 1e-8)
            .unwrap();
        assert!(
            study.errors[finer].force() < got.force(),
            "{:?}",
            study.errors[finer]
        );
        #[cfg(feature = "plots")]
        for f in [
            "accuracy.md",
            "accuracy.csv",
            "accuracy.svg",
            "accuracy.png",
            "accuracy.pdf",
        ] {
            assert!(dir.join(f).exists(), "{f} missing");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! Load paths: a sequence of equilibria, each warm-started from the previous ones.
//!
//! Displacement control prescribes the height $h_\star = H_0 - \delta$ (Eq. 30) and reports
//! the compressive force $F = -\lambda_h = dE^*/d\delta$; force control minimizes
//! $E + F\\,(h - H_0)$ (Eq. 29, compression positive) and reports $\delta = H_0 - h$.
//! The predictor is a quadratic through the last three solutions on smooth stretches, a
//! secant through the last two where the active set just changed (projected onto the
//! bounds).

use crate::assembly::BraidProblem;
use crate::error::Error;
use crate::model::energy::EnergyDensity;
use crate::solver::{
    active_set, solve_constrained_observed, solve_fixed_multiplier_observed, ConstrainedProblem,
    Memo, Settings, Solution, Status, TrObservers,
};
use std::time::Instant;

/// What continuation asks of a problem beyond the solver's [`ConstrainedProblem`]: the
/// constraint $c$ is the height, the multiplier of $c = h_\star$ the negative force.
pub trait PathProblem: ConstrainedProblem {
    /// The unloaded reference state the path starts from.
    fn start_state(&self) -> Vec<f64>;
    /// The reference height $H_0$ (displacement $\delta = H_0 - h$).
    fn reference_height(&self) -> f64;
    /// Whether a predicted point may start a solve (by default: it is in the domain of
    /// [`ConstrainedProblem::eval`]).
    fn admissible(&self, x: &[f64]) -> bool {
        self.eval(x).is_some()
    }
    /// The multiplier to report for a solved state of displacement control (by default
    /// `lambda` itself; a problem whose fully locked states admit an interval of
    /// multipliers reports one of them, see [`crate::path::locking`]).
    fn reported_multiplier(&self, _x: &[f64], lambda: f64) -> f64 {
        lambda
    }
}

impl<W: EnergyDensity> PathProblem for BraidProblem<W> {
    fn start_state(&self) -> Vec<f64> {
        self.disc.uniform_state(self.reference.theta0)
    }
    fn reference_height(&self) -> f64 {
        self.disc.basis.length()
    }
    fn reported_multiplier(&self, x: &[f64], lambda: f64) -> f64 {
        crate::path::locking::reported_multiplier(self, x, lambda)
    }
}

impl<P: PathProblem + ?Sized> PathProblem for &P {
    fn start_state(&self) -> Vec<f64> {
        (**self).start_state()
    }
    fn reference_height(&self) -> f64 {
        (**self).reference_height()
    }
    fn admissible(&self, x: &[f64]) -> bool {
        (**self).admissible(x)
    }
    fn reported_multiplier(&self, x: &[f64], lambda: f64) -> f64 {
        (**self).reported_multiplier(x, lambda)
    }
}

/// A memoized problem follows a path like the problem it wraps. Admissibility is the
/// default (the memoized [`ConstrainedProblem::eval`]), so that the solve started from an
/// admissible prediction finds its value in the memo.
impl<P: PathProblem> PathProblem for Memo<P> {
    fn start_state(&self) -> Vec<f64> {
        self.inner().start_state()
    }
    fn reference_height(&self) -> f64 {
        self.inner().reference_height()
    }
    fn reported_multiplier(&self, x: &[f64], lambda: f64) -> f64 {
        self.inner().reported_multiplier(x, lambda)
    }
}

/// A solver status worded for a load path: the constraint is the height.
pub(crate) fn describe(status: &Status) -> String {
    match status {
        Status::ConstraintNotMet { violation, .. } => {
            format!("height constraint violated by {violation:.3e} after all multiplier updates")
        }
        Status::InfeasibleStart => "starting point outside the admissible set".into(),
        other => other.to_string(),
    }
}

/// One solved level, in scaled units.
#[derive(Clone, Debug)]
pub struct PathPoint {
    /// Index of the level among the prescribed loads.
    pub level: usize,
    /// Shortening δ = H0 − h (scaled by R0).
    pub displacement: f64,
    /// Compressive force (scaled by N_f B_ref / R0²).
    pub force: f64,
    /// The unknowns of the equilibrium.
    pub x: Vec<f64>,
    /// Scaled energy.
    pub energy: f64,
    /// Scaled height h.
    pub height: f64,
    /// Newton iterations spent on the level (hidden sub-steps included).
    pub newton_iterations: u64,
    /// Wall time of the level, in seconds.
    pub seconds: f64,
}

/// The levels solved, and the failure that stopped the path, if any.
#[derive(Debug)]
pub struct PathOutcome {
    /// The levels solved, in order.
    pub points: Vec<PathPoint>,
    /// Why the path stopped early, if it did.
    pub failure: Option<Error>,
}

/// Control of a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Load {
    /// Prescribed shortening (scaled).
    Displacement(f64),
    /// Prescribed compressive force (scaled).
    Force(f64),
}

impl Load {
    fn value(&self) -> f64 {
        match self {
            Load::Displacement(v) | Load::Force(v) => *v,
        }
    }
}

/// Polynomial predictor through the last points, projected on the bounds: quadratic
/// through the last three when they share the same number of active bounds (a smooth
/// stretch of the path), else the secant through the last two; falls back to the last
/// point if the prediction is not admissible.
fn predict<P: PathProblem>(p: &P, pts: &[PathPoint], loads: &[f64], next: f64) -> (Vec<f64>, f64) {
    let n = pts.len();
    let last = &pts[n - 1];
    if n < 2 {
        return (last.x.clone(), -last.force);
    }
    let (lo, hi) = p.bounds();
    let k = if n >= 3
        && (0..3)
            .map(|j| active_set::count(&pts[n - 1 - j].x, lo, hi))
            .collect::<Vec<_>>()
            .windows(2)
            .all(|w| w[0] == w[1])
    {
        3
    } else {
        2
    };
    let nodes: Vec<f64> = (0..k).map(|j| loads[n - k + j]).collect();
    for a in 0..k {
        for b in 0..a {
            if (nodes[a] - nodes[b]).abs() < f64::EPSILON {
                return (last.x.clone(), -last.force);
            }
        }
    }
    // Lagrange weights of the nodes at `next`.
    let w: Vec<f64> = (0..k)
        .map(|a| {
            (0..k)
                .filter(|&b| b != a)
                .map(|b| (next - nodes[b]) / (nodes[a] - nodes[b]))
                .product()
        })
        .collect();
    let used = &pts[n - k..];
    let x: Vec<f64> = (0..last.x.len())
        .map(|i| {
            let v: f64 = used.iter().zip(&w).map(|(pt, wa)| wa * pt.x[i]).sum();
            v.clamp(lo[i], hi[i])
        })
        .collect();
    let lambda = -used
        .iter()
        .zip(&w)
        .map(|(pt, wa)| wa * pt.force)
        .sum::<f64>();
    if p.admissible(&x) {
        (x, lambda)
    } else {
        (last.x.clone(), -last.force)
    }
}

/// Follow a path of prescribed loads from the stress-free reference state
/// ([`PathProblem::start_state`]).
///
/// `on_level` is called after each solved level (for progress output).
pub fn follow<P: PathProblem>(
    p: &P,
    loads: &[Load],
    settings: &Settings,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    follow_checked(p, loads, settings, |_, _| None, on_level)
}

/// [`follow`] with a check of each solved level before it is accepted: `check` sees the
/// levels accepted so far and the new one, and may stop the path with an error (e.g. a
/// snap-through under force control). A level with a non-finite result always stops it.
pub fn follow_checked<P: PathProblem>(
    p: &P,
    loads: &[Load],
    settings: &Settings,
    check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    follow_observed(p, loads, settings, &TrObservers::new(), check, on_level)
}

/// [`follow_checked`] with `observers` attached to every trust-region solve (e.g.
/// [`crate::solver::StderrTrace`] for a per-iteration trace).
///
/// The problem is wrapped in a [`Memo`] for the whole path.
pub fn follow_observed<P: PathProblem>(
    p: &P,
    loads: &[Load],
    settings: &Settings,
    observers: &TrObservers,
    mut check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    mut on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let p = &Memo::new(p);
    let h0 = p.reference_height();
    let mut pts: Vec<PathPoint> = Vec::with_capacity(loads.len());
    // Every equilibrium found, including hidden sub-steps: the predictor's history.
    let mut hist: Vec<PathPoint> = Vec::new();
    let mut hist_loads: Vec<f64> = Vec::new();
    for (level, load) in loads.iter().enumerate() {
        let start = Instant::now();
        let solved = solve_level(
            p,
            &mut hist,
            &mut hist_loads,
            *load,
            settings,
            observers,
            MAX_HALVINGS,
        );
        let sol = match solved {
            Ok(s) => s,
            Err(e) => {
                return PathOutcome {
                    points: pts,
                    failure: Some(Error::NotConverged {
                        level,
                        reason: format!(
                            "{} (also with the load step halved {MAX_HALVINGS} times)",
                            describe(&e)
                        ),
                    }),
                }
            }
        };
        // The unloaded level is the reference state: its shortening is 0, not the
        // round-off of the height's quadrature (−1e-13).
        let unloaded = matches!(load, Load::Displacement(d) | Load::Force(d) if *d == 0.0);
        let pt = PathPoint {
            level,
            displacement: if unloaded { 0.0 } else { h0 - sol.c },
            force: match load {
                // A fully locked state holds under a range of forces: report the least.
                Load::Displacement(_) => 0.0 - p.reported_multiplier(&sol.x, sol.lambda),
                Load::Force(_) => -sol.lambda,
            },
            energy: sol.f,
            height: if unloaded { h0 } else { sol.c },
            x: sol.x,
            newton_iterations: sol.newton_iterations,
            seconds: start.elapsed().as_secs_f64(),
        };
        let finite = pt.displacement.is_finite()
            && pt.force.is_finite()
            && pt.energy.is_finite()
            && pt.x.iter().all(|v| v.is_finite());
        let rejected = if finite {
            check(&pts, &pt)
        } else {
            Some(Error::NotConverged {
                level,
                reason: "the solver returned a non-finite result".into(),
            })
        };
        if let Some(e) = rejected {
            return PathOutcome {
                points: pts,
                failure: Some(e),
            };
        }
        on_level(&pt);
        hist.push(pt.clone());
        hist_loads.push(load.value());
        pts.push(pt);
    }
    PathOutcome {
        points: pts,
        failure: None,
    }
}

/// How many times a load step may be halved (hidden sub-steps) before a level fails.
pub const MAX_HALVINGS: u32 = 6;

/// Solve one load from the history's last equilibrium (or the reference state); if the
/// solve fails, reach the load through a hidden intermediate load first (step halving).
/// Hidden sub-steps join the history (for the predictor) but are not reported as levels.
fn solve_level<P: PathProblem>(
    p: &P,
    hist: &mut Vec<PathPoint>,
    hist_loads: &mut Vec<f64>,
    load: Load,
    settings: &Settings,
    observers: &TrObservers,
    halvings: u32,
) -> Result<Solution, Status> {
    let h0 = p.reference_height();
    let (x0, lambda0) = if hist.is_empty() {
        (p.start_state(), 0.0)
    } else {
        predict(p, hist, hist_loads, load.value())
    };
    let sol = match load {
        Load::Displacement(d) => {
            solve_constrained_observed(p, &x0, lambda0, h0 - d, settings, observers)
        }
        Load::Force(f) => solve_fixed_multiplier_observed(p, &x0, -f, settings, observers),
    };
    let err = match sol {
        Ok(s) => return Ok(s),
        Err(e) => e,
    };
    let from = hist_loads.last().copied().unwrap_or(0.0);
    if halvings == 0 || (load.value() - from).abs() <= 1e-12 * (1.0 + from.abs()) {
        return Err(err);
    }
    let mid_value = 0.5 * (from + load.value());
    let mid = match load {
        Load::Displacement(_) => Load::Displacement(mid_value),
        Load::Force(_) => Load::Force(mid_value),
    };
    let m = solve_level(p, hist, hist_loads, mid, settings, observers, halvings - 1)?;
    hist.push(PathPoint {
        level: usize::MAX,
        displacement: h0 - m.c,
        force: -m.lambda,
        energy: m.f,
        height: m.c,
        x: m.x.clone(),
        newton_iterations: m.newton_iterations,
        seconds: 0.0,
    });
    hist_loads.push(mid_value);
    let mut s = solve_level(p, hist, hist_loads, load, settings, observers, halvings - 1)?;
    s.newton_iterations += m.newton_iterations;
    Ok(s)
}

/// `levels` equally spaced loads from 0 to `last` (inclusive).
pub fn ramp(last: f64, levels: usize) -> Vec<f64> {
    (0..levels)
        .map(|k| last * k as f64 / (levels.max(2) - 1) as f64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::linalg::SymBanded;
    use crate::solver::Parts;

    /// Two independent springs: f = ½k Σ(x_i − ½)², "height" c = Σ x_i, H0 = 1.
    struct Springs {
        k: f64,
        lo: Vec<f64>,
        hi: Vec<f64>,
    }

    impl ConstrainedProblem for Springs {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
            let f = x.iter().map(|v| 0.5 * self.k * (v - 0.5).powi(2)).sum();
            Some((f, x.iter().sum()))
        }
        fn parts(&self, x: &[f64]) -> Option<Parts> {
            let (f, c) = self.eval(x)?;
            let mut hess_f = SymBanded::zeros(2, 1);
            hess_f.add_diagonal(self.k);
            Some(Parts {
                f,
                c,
                grad_f: x.iter().map(|v| self.k * (v - 0.5)).collect(),
                grad_c: vec![1.0; 2],
                hess_f,
                hess_c: SymBanded::zeros(2, 1),
            })
        }
    }

    impl PathProblem for Springs {
        fn start_state(&self) -> Vec<f64> {
            vec![0.5; 2]
        }
        fn reference_height(&self) -> f64 {
            1.0
        }
    }

    #[test]
    fn continuation_follows_any_path_problem() {
        let p = Springs {
            k: 3.0,
            lo: vec![0.0; 2],
            hi: vec![1.0; 2],
        };
        let loads: Vec<Load> = ramp(0.4, 5).into_iter().map(Load::Displacement).collect();
        let out = follow(&p, &loads, &Settings::default(), |_| {});
        assert!(out.failure.is_none(), "{:?}", out.failure);
        assert_eq!(out.points.len(), 5);
        for pt in &out.points {
            let d = 0.1 * pt.level as f64;
            assert!((pt.displacement - d).abs() < 1e-9);
            assert!((pt.force - 0.5 * p.k * d).abs() < 1e-8, "{pt:?}");
        }
        // force control reaches the same states
        let forces: Vec<Load> = out.points.iter().map(|pt| Load::Force(pt.force)).collect();
        let back = follow(&p, &forces, &Settings::default(), |_| {});
        for (a, b) in out.points.iter().zip(&back.points) {
            assert!((a.displacement - b.displacement).abs() < 1e-8);
        }
        // a target beyond the bounds fails with the height wording
        let far = [Load::Displacement(1.5)];
        let e = follow(&p, &far, &Settings::default(), |_| {})
            .failure
            .unwrap();
        assert!(e.to_string().contains("height constraint violated"), "{e}");
    }
}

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
    solve_constrained, solve_fixed_multiplier, ConstrainedProblem, Settings, Solution,
};
use std::time::Instant;

/// One solved level, in scaled units.
#[derive(Clone, Debug)]
pub struct PathPoint {
    pub level: usize,
    /// Shortening δ = H0 − h (scaled by R0).
    pub displacement: f64,
    /// Compressive force (scaled by N_f B_ref / R0²).
    pub force: f64,
    pub x: Vec<f64>,
    pub energy: f64,
    pub height: f64,
    pub newton_iterations: u64,
    pub seconds: f64,
}

/// The levels solved, and the failure that stopped the path, if any.
#[derive(Debug)]
pub struct PathOutcome {
    pub points: Vec<PathPoint>,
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

/// Number of unknowns at a bound (to tell whether the active set changed).
fn active_count(lo: &[f64], hi: &[f64], x: &[f64]) -> usize {
    x.iter()
        .zip(lo.iter().zip(hi))
        .filter(|(x, (l, h))| **x <= **l || **x >= **h)
        .count()
}

/// Polynomial predictor through the last points, projected on the bounds: quadratic
/// through the last three when they share the same number of active bounds (a smooth
/// stretch of the path), else the secant through the last two; falls back to the last
/// point if the prediction is not admissible.
fn predict<W: EnergyDensity>(
    p: &BraidProblem<W>,
    pts: &[PathPoint],
    loads: &[f64],
    next: f64,
) -> (Vec<f64>, f64) {
    let n = pts.len();
    let last = &pts[n - 1];
    if n < 2 {
        return (last.x.clone(), -last.force);
    }
    let (lo, hi) = p.bounds();
    let k = if n >= 3
        && (0..3)
            .map(|j| active_count(lo, hi, &pts[n - 1 - j].x))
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
    if p.eval(&x).is_some() {
        (x, lambda)
    } else {
        (last.x.clone(), -last.force)
    }
}

/// Follow a path of prescribed loads from the stress-free reference state.
///
/// `on_level` is called after each solved level (for progress output).
pub fn follow<W: EnergyDensity>(
    p: &BraidProblem<W>,
    loads: &[Load],
    settings: &Settings,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    follow_checked(p, loads, settings, |_, _| None, on_level)
}

/// [`follow`] with a check of each solved level before it is accepted: `check` sees the
/// levels accepted so far and the new one, and may stop the path with an error (e.g. a
/// snap-through under force control). A level with a non-finite result always stops it.
pub fn follow_checked<W: EnergyDensity>(
    p: &BraidProblem<W>,
    loads: &[Load],
    settings: &Settings,
    mut check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    mut on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let h0 = p.disc.basis.length();
    let mut pts: Vec<PathPoint> = Vec::with_capacity(loads.len());
    // Every equilibrium found, including hidden sub-steps: the predictor's history.
    let mut hist: Vec<PathPoint> = Vec::new();
    let mut hist_loads: Vec<f64> = Vec::new();
    for (level, load) in loads.iter().enumerate() {
        let start = Instant::now();
        let sol = match solve_level(p, &mut hist, &mut hist_loads, *load, settings, MAX_HALVINGS) {
            Ok(s) => s,
            Err(e) => {
                return PathOutcome {
                    points: pts,
                    failure: Some(Error::NotConverged {
                        level,
                        reason: format!(
                            "{e} (also with the load step halved {MAX_HALVINGS} times)"
                        ),
                    }),
                }
            }
        };
        let pt = PathPoint {
            level,
            displacement: h0 - sol.c,
            force: match load {
                // A fully locked state holds under a range of forces: report the least.
                Load::Displacement(_) => {
                    0.0 - crate::path::locking::reported_multiplier(p, &sol.x, sol.lambda)
                }
                Load::Force(_) => -sol.lambda,
            },
            energy: sol.f,
            height: sol.c,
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
fn solve_level<W: EnergyDensity>(
    p: &BraidProblem<W>,
    hist: &mut Vec<PathPoint>,
    hist_loads: &mut Vec<f64>,
    load: Load,
    settings: &Settings,
    halvings: u32,
) -> Result<Solution, crate::solver::Failure> {
    let h0 = p.disc.basis.length();
    let (x0, lambda0) = if hist.is_empty() {
        (p.disc.uniform_state(p.reference.theta0), 0.0)
    } else {
        predict(p, hist, hist_loads, load.value())
    };
    let sol = match load {
        Load::Displacement(d) => solve_constrained(p, &x0, lambda0, h0 - d, settings),
        Load::Force(f) => solve_fixed_multiplier(p, &x0, -f, settings),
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
    let m = solve_level(p, hist, hist_loads, mid, settings, halvings - 1)?;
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
    let mut s = solve_level(p, hist, hist_loads, load, settings, halvings - 1)?;
    s.newton_iterations += m.newton_iterations;
    Ok(s)
}

/// `levels` equally spaced loads from 0 to `last` (inclusive).
pub fn ramp(last: f64, levels: usize) -> Vec<f64> {
    (0..levels)
        .map(|k| last * k as f64 / (levels.max(2) - 1) as f64)
        .collect()
}

//! Load paths: a sequence of equilibria, each warm-started from the previous ones.
//!
//! Displacement control prescribes the height $h_\star = H_0 - \delta$ (Eq. 30) and reports
//! the compressive force $F = -\lambda_h = dE^*/d\delta$; force control minimizes
//! $E + F\,(h - H_0)$ (Eq. 29, compression positive) and reports $\delta = H_0 - h$.
//! The predictor is a quadratic through the last three solutions on smooth stretches, a
//! secant through the last two where the active set just changed (projected onto the
//! bounds).

use crate::assembly::BraidProblem;
use crate::energy::EnergyDensity;
use crate::error::Error;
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
    mut on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let h0 = p.disc.basis.length();
    let x_ref = p.disc.uniform_state(p.reference.theta0);
    let mut pts: Vec<PathPoint> = Vec::with_capacity(loads.len());
    let mut values: Vec<f64> = Vec::with_capacity(loads.len());
    for (level, load) in loads.iter().enumerate() {
        let start = Instant::now();
        let (x0, lambda0) = if pts.is_empty() {
            (x_ref.clone(), 0.0)
        } else {
            predict(p, &pts, &values, load.value())
        };
        let sol: Result<Solution, _> = match load {
            Load::Displacement(d) => solve_constrained(p, &x0, lambda0, h0 - d, settings),
            Load::Force(f) => solve_fixed_multiplier(p, &x0, -f, settings),
        };
        let sol = match sol {
            Ok(s) => s,
            Err(e) => {
                return PathOutcome {
                    points: pts,
                    failure: Some(Error::NotConverged {
                        level,
                        reason: e.to_string(),
                    }),
                }
            }
        };
        let pt = PathPoint {
            level,
            displacement: h0 - sol.c,
            force: -sol.lambda,
            energy: sol.f,
            height: sol.c,
            x: sol.x,
            newton_iterations: sol.newton_iterations,
            seconds: start.elapsed().as_secs_f64(),
        };
        on_level(&pt);
        values.push(load.value());
        pts.push(pt);
    }
    PathOutcome {
        points: pts,
        failure: None,
    }
}

/// `levels` equally spaced loads from 0 to `last` (inclusive).
pub fn ramp(last: f64, levels: usize) -> Vec<f64> {
    (0..levels)
        .map(|k| last * k as f64 / (levels.max(2) - 1) as f64)
        .collect()
}

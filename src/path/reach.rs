//! The range of heights a scene can reach: the extremes of $h$ over the admissible set
//! (θ coefficients inside their bounds, end conditions, embeddability $|\theta_{,v}| <
//! 1/(R_0\tan\theta_0)$).
//!
//! The admissible set is convex in the unknowns (bounds and $|\theta_{,v}| < a$ are convex
//! constraints on coefficients that enter linearly), so $h$ takes every value between its
//! extremes: a prescribed height inside the range has admissible states, one outside has
//! none and is reported as unreachable before any solving.
//!
//! Each extreme is found by the projected trust-region Newton solver on $\pm h$ over the θ
//! unknowns (φ does not change $h$), started from θ at the bound where the end conditions
//! allow it (pulled toward θ0 just enough to be embeddable). With free or periodic ends the
//! extremes are the uniform helices at the bounds. With clamped or pinned ends the lowest
//! height is approached with $z_{,v} \to 0$ in the end layers, on the boundary of the
//! admissible set: the solver then stops at the best admissible point found, and the range
//! is marked as not attained on that side (the true extreme lies slightly beyond it).

use crate::assembly::BraidProblem;
use crate::discretization::chain::LocalChain;
use crate::model::energy::EnergyDensity;
use crate::solver::linalg::SymBanded;
use crate::solver::trust_region::{
    BoundedObjective, Model, ModelHessian, ProjectedTrustRegion, TrState,
};
use argmin::core::{Executor, State, TerminationReason};

/// Reachable heights of a scene, in scaled units (lengths / R0).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightRange {
    /// Lowest height found.
    pub min: f64,
    /// Tallest height found.
    pub max: f64,
    /// Whether the lowest height is a converged (KKT) minimum of h; if false, it is the best
    /// admissible point before the embeddability boundary, and the true infimum is lower.
    pub min_attained: bool,
    /// Whether the tallest height is a converged maximum of h.
    pub max_attained: bool,
    /// Unknowns of the lowest state (φ = 0).
    pub x_min: Vec<f64>,
    /// Unknowns of the tallest state (φ = 0).
    pub x_max: Vec<f64>,
}

/// ±h over the θ unknowns.
struct HeightObjective<'a, W> {
    p: &'a BraidProblem<W>,
    sign: f64,
    /// Unknown index of each θ unknown.
    theta: Vec<usize>,
    /// Position among the θ unknowns of each unknown (None for φ).
    pos: Vec<Option<usize>>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    bandwidth: usize,
    /// Weight μ of the barrier −μ Σ w_q log(1 − R0² tan²θ0 θ_v²) on embeddability.
    barrier: f64,
}

impl<'a, W: EnergyDensity> HeightObjective<'a, W> {
    fn new(p: &'a BraidProblem<W>, sign: f64) -> Self {
        let is_theta = p.disc.is_theta_dof();
        let theta: Vec<usize> = (0..p.disc.ndof).filter(|&i| is_theta[i]).collect();
        let mut pos = vec![None; p.disc.ndof];
        for (k, &i) in theta.iter().enumerate() {
            pos[i] = Some(k);
        }
        let m = theta.len();
        let (tmin, tmax) = p.theta_bounds;
        let mut o = HeightObjective {
            p,
            sign,
            theta,
            pos,
            lo: vec![tmin; m],
            hi: vec![tmax; m],
            bandwidth: 0,
            barrier: 0.0,
        };
        o.bandwidth = p
            .disc
            .quad
            .iter()
            .map(|q| {
                let ks: Vec<usize> = o.local(&q.basis).iter().flatten().copied().collect();
                let lo = ks.iter().copied().min().unwrap_or(0);
                let hi = ks.iter().copied().max().unwrap_or(0);
                hi - lo
            })
            .max()
            .unwrap_or(0);
        o
    }
    fn local(&self, b: &crate::discretization::bspline::LocalBasis) -> [Option<usize>; 4] {
        let mut out = [None; 4];
        for k in 0..4 {
            out[k] = self.p.disc.theta.dof[b.index[k]].and_then(|i| self.pos[i]);
        }
        out
    }
    fn full(&self, y: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.p.disc.ndof];
        for (k, &i) in self.theta.iter().enumerate() {
            x[i] = y[k];
        }
        x
    }
    fn height(&self, y: &[f64]) -> Option<f64> {
        let x = self.full(y);
        let mut h = 0.0;
        for (q, f) in self.p.disc.quad.iter().zip(self.p.fields_at_quadrature(&x)) {
            h += q.weight * self.p.reference.z_v(f[0], f[1])?;
        }
        Some(h)
    }
}

impl<W: EnergyDensity> BoundedObjective for HeightObjective<'_, W> {
    fn dim(&self) -> usize {
        self.theta.len()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lo, &self.hi)
    }
    fn value(&self, y: &[f64]) -> Option<f64> {
        let x = self.full(y);
        let mut v = 0.0;
        for (q, f) in self.p.disc.quad.iter().zip(self.p.fields_at_quadrature(&x)) {
            v += q.weight * self.sign * self.p.reference.z_v(f[0], f[1])?;
            if self.barrier > 0.0 {
                v -= q.weight * self.barrier * self.p.reference.embed_margin(f[1]).ln();
            }
        }
        Some(v)
    }
    fn model(&self, y: &[f64]) -> Option<Model> {
        let m = self.theta.len();
        let x = self.full(y);
        let mut f = 0.0;
        let mut g = vec![0.0; m];
        let mut h = SymBanded::zeros(m, self.bandwidth);
        for (q, fl) in self.p.disc.quad.iter().zip(self.p.fields_at_quadrature(&x)) {
            let (v, mut gl, mut hl) = self.p.local_height_hessian(&fl)?;
            let w = q.weight * self.sign;
            f += w * v;
            if self.barrier > 0.0 {
                // −μ log m with m = 1 − a² θ_v², in units of the signed weight w.
                let a2 = (self.p.reference.r0 * self.p.reference.tan0).powi(2);
                let tv = fl[1];
                let m = self.p.reference.embed_margin(tv);
                let mu = self.barrier * self.sign; // divided by sign again through w
                f -= q.weight * self.barrier * m.ln();
                gl[1] += mu * 2.0 * a2 * tv / m;
                hl[1][1] += mu * (2.0 * a2 / m + 4.0 * a2 * a2 * tv * tv / (m * m));
            }
            // Chain through the basis, on the θ unknowns' positions.
            let ks = self.local(&q.basis);
            let dofs = [ks[0], ks[1], ks[2], ks[3], None, None, None, None];
            let chain = LocalChain::new(&q.basis, dofs);
            let gl5 = [gl[0], gl[1], 0.0, 0.0, 0.0];
            let mut hl5 = [[0.0; 5]; 5];
            hl5[0][0] = hl[0][0];
            hl5[0][1] = hl[0][1];
            hl5[1][0] = hl[1][0];
            hl5[1][1] = hl[1][1];
            chain.add_gradient::<2>(w, &gl5, &mut g);
            chain.add_hessian::<2>(w, &hl5, &mut h);
        }
        Some(Model {
            f,
            g,
            h: ModelHessian::banded(h),
        })
    }
}

/// Iterations allowed for each extreme.
const MAX_ITERS: u64 = 400;

/// Starting points for one extreme: θ at the bound everywhere the end conditions allow,
/// pulled toward θ0 until embeddable; and ramps from the fixed end values toward the bound
/// at a fraction of the embeddability slope limit (B-spline coefficients on a Lipschitz
/// profile sampled at the Greville abscissae keep |θ_v| within that Lipschitz constant).
fn starts<W: EnergyDensity>(
    p: &BraidProblem<W>,
    o: &HeightObjective<'_, W>,
    target: f64,
) -> Vec<Vec<f64>> {
    let t0 = p.reference.theta0;
    let m = o.theta.len();
    let at = |t: f64| vec![t0 + t * (target - t0); m];
    let mut out = Vec::new();
    // The reference (t = 0) is always admissible; take the largest admissible t ≤ 1.
    if o.height(&at(1.0)).is_some() {
        out.push(at(1.0));
    } else {
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if o.height(&at(mid)).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.push(at(0.99 * lo));
        let n = p.disc.coefficients();
        let length = p.disc.basis.length();
        let spans = (n - 3) as f64;
        let knot = |i: usize| (i.saturating_sub(3).min(n - 3)) as f64 * length / spans;
        let greville: Vec<f64> = (0..n)
            .map(|k| (knot(k + 1) + knot(k + 2) + knot(k + 3)) / 3.0)
            .collect();
        // Ramps start at the last coefficient fixed by the end condition.
        let fixed_left = (0..n)
            .take_while(|&k| p.disc.theta.dof[k].is_none())
            .count();
        let (g_left, g_right) = if fixed_left == 0 {
            (greville[0], greville[n - 1])
        } else {
            (greville[fixed_left - 1], greville[n - fixed_left])
        };
        for frac in [0.95, 0.8, 0.5] {
            let slope = frac * p.reference.max_theta_v();
            let mut y = vec![t0; m];
            for k in 0..n {
                let Some(i) = p.disc.theta.dof[k].and_then(|i| o.pos[i]) else {
                    continue;
                };
                let d = (greville[k] - g_left).min(g_right - greville[k]).max(0.0);
                let reach = slope * d;
                y[i] = if target < t0 {
                    (t0 - reach).max(target)
                } else {
                    (t0 + reach).min(target)
                };
            }
            if o.height(&y).is_some() {
                out.push(y);
            }
        }
    }
    out
}

/// Barrier descent of ±h from `y0`: returns (h, converged, θ unknowns).
fn descend<W: EnergyDensity>(
    p: &BraidProblem<W>,
    sign: f64,
    tol: f64,
    y0: &[f64],
) -> Option<(f64, bool, Vec<f64>)> {
    // Barrier continuation: the lowest height of clamped or pinned ends lies on the
    // embeddability boundary; a vanishing log-barrier approaches it from inside.
    let mut y = y0.to_vec();
    let mut converged = false;
    for mu in BARRIERS {
        let mut o = HeightObjective::new(p, sign);
        o.barrier = mu;
        let mut solver = ProjectedTrustRegion::new(tol, 0.1);
        solver.report = false;
        let Ok(res) = Executor::new(o, solver)
            .configure(|s: TrState| s.param(y.clone()).max_iters(MAX_ITERS))
            .run()
        else {
            converged = false;
            continue;
        };
        converged = matches!(
            res.state.get_termination_reason(),
            Some(TerminationReason::SolverConverged)
        );
        if let Some(yn) = res.state.get_param() {
            if HeightObjective::new(p, sign).height(yn).is_some() {
                y = yn.clone();
            }
        }
    }
    let h = HeightObjective::new(p, sign).height(&y)?;
    Some((h, converged, y))
}

/// One extreme of h: returns (h, attained, unknowns).
fn extreme<W: EnergyDensity>(p: &BraidProblem<W>, sign: f64, tol: f64) -> (f64, bool, Vec<f64>) {
    let o = HeightObjective::new(p, sign);
    let target = if sign > 0.0 {
        p.theta_bounds.0
    } else {
        p.theta_bounds.1
    };
    let x_ref = p.disc.uniform_state(p.reference.theta0);
    let h_ref = p
        .energy_and_height(&x_ref)
        .map_or(p.disc.basis.length(), |v| v.1);
    if o.theta.is_empty() {
        return (h_ref, true, x_ref);
    }
    let mut best: Option<(f64, bool, Vec<f64>)> = None;
    // Descend from the two best starts only (the search costs far more than the solve of
    // a path otherwise).
    let mut ys: Vec<(f64, Vec<f64>)> = starts(p, &o, target)
        .into_iter()
        .filter_map(|y| o.height(&y).map(|h| (sign * h, y)))
        .collect();
    ys.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, y0) in ys.into_iter().take(2) {
        if let Some(r) = descend(p, sign, tol, &y0) {
            if best.as_ref().is_none_or(|b| sign * r.0 < sign * b.0) {
                best = Some(r);
            }
        }
    }
    let Some((h, converged, y)) = best else {
        return (h_ref, false, x_ref);
    };
    let x = o.full(&y);
    let margin = p
        .fields_at_quadrature(&x)
        .iter()
        .map(|f| p.reference.embed_margin(f[1]))
        .fold(f64::INFINITY, f64::min);
    (h, converged && margin > 1e-3, x)
}

/// Barrier weights of the continuation (the last one sets the accuracy of an extreme on
/// the embeddability boundary, about its square root in relative height).
const BARRIERS: [f64; 6] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

/// The reachable height range of a problem (scaled units). `tol` is the projected-gradient
/// tolerance of the two extreme searches.
pub fn height_range<W: EnergyDensity>(p: &BraidProblem<W>, tol: f64) -> HeightRange {
    let (min, min_attained, x_min) = extreme(p, 1.0, tol);
    let (max, max_attained, x_max) = extreme(p, -1.0, tol);
    HeightRange {
        min,
        max,
        min_attained,
        max_attained,
        x_min,
        x_max,
    }
}

/// Heights that are certainly reachable, without any optimization: the lowest and tallest
/// heights of the admissible starting states of [`height_range`]. Every height between
/// them has admissible states (convexity); [`height_range`] extends the interval.
pub fn certain_heights<W: EnergyDensity>(p: &BraidProblem<W>) -> (f64, f64) {
    let x_ref = p.disc.uniform_state(p.reference.theta0);
    let h_ref = p
        .energy_and_height(&x_ref)
        .map_or(p.disc.basis.length(), |v| v.1);
    let (mut lo, mut hi) = (h_ref, h_ref);
    for (sign, target) in [(1.0, p.theta_bounds.0), (-1.0, p.theta_bounds.1)] {
        let o = HeightObjective::new(p, sign);
        if o.theta.is_empty() {
            continue;
        }
        for y in starts(p, &o, target) {
            if let Some(h) = o.height(&y) {
                lo = lo.min(h);
                hi = hi.max(h);
            }
        }
    }
    (lo, hi)
}

//! The range of heights a scene can reach: the extremes of $h$ over the admissible set
//! (θ coefficients inside their bounds, end conditions, embeddability $|\theta_{,v}| <
//! 1/(R_0\tan\theta_0)$ at every quadrature point, the points where the solver tests it).
//!
//! The admissible set is convex in the unknowns (bounds and $|\theta_{,v}| < a$ at the
//! quadrature points are linear constraints on the coefficients), so $h$ takes every value
//! between its extremes: a prescribed height inside the range has admissible states. One
//! below the lowest height found is reported as unreachable before any solving, because
//! that height is the lowest of **smooth end layers**, not the global infimum: zig-zag
//! ("accordion") states with $z_{,v} \to 0$ at many places are admissible below it
//! (paper mesh, n = 43, clamped: 29.44 mm found, accordion states at 21.49 mm;
//! `python/tests/test_reach_independent.py`, docs/hard-cases.md). The equilibrium path of a
//! clamped or pinned mesh ends before either, at its elastic limit, where the end layer
//! folds flat.
//!
//! Each extreme is found by the projected trust-region Newton solver on $\pm h$ over the θ
//! unknowns (φ does not change $h$), started from θ at the bound where the end conditions
//! allow it (pulled toward θ0 just enough to be embeddable) and from ramps away from the
//! fixed end values; every start is descended and the best kept (the search is local: it
//! finds the extremes of smooth end layers, not zig-zag "accordion" states with
//! $z_{,v} \to 0$ at many places). With free or periodic ends the extremes are the uniform
//! helices at the bounds. With clamped or pinned ends the lowest height lies on the boundary
//! of the admissible set, where the end layers reach $z_{,v} = 0$: an infimum, not attained.
//! It is approached by a vanishing log-barrier; the quadrature points the barrier holds at
//! the boundary are then counted with $z_{,v} = 0$, which makes the
//! infimum exact to O(μ²) for the last weight μ. Measured on the paper mesh
//! (`cargo run --profile test --example reach_limit`): it changes by less than 1e-10 mm over
//! the last weight for n = 23 … 323 coefficients, and converges to the continuum closed form
//! at order about 1 (`tests/suite/hard_cases.rs`).

use crate::assembly::BraidProblem;
use crate::discretization::chain::LocalChain;
use crate::linalg::SymBanded;
use crate::model::energy::EnergyDensity;
use crate::solver::trust_region::{
    BoundedObjective, Model, ModelHessian, ProjectedTrustRegion, TrState,
};
use argmin::core::{Executor, State, TerminationReason};

/// Reachable heights of a scene, in scaled units (lengths / R0).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightRange {
    /// Lowest height: the minimum of h, or its infimum on the embeddability boundary
    /// (`min_attained` false).
    pub min: f64,
    /// Tallest height.
    pub max: f64,
    /// Whether the lowest height is attained by an admissible state; if false (clamped or
    /// pinned ends), it is the infimum, where the end layers reach $z_{,v} = 0$.
    pub min_attained: bool,
    /// Whether the tallest height is a converged maximum of h.
    pub max_attained: bool,
    /// Whether both searches converged (their last barrier subproblems met the tolerance);
    /// if not, the extremes are estimates from inside the range.
    pub converged: bool,
    /// Change of the extremes over the last step of the barrier continuation, scaled units
    /// (0 where they are exact by construction): an estimate of their error.
    pub change: f64,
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

/// Iterations of one round of a barrier subproblem.
const MAX_ITERS: u64 = 400;

/// Rounds allowed for each barrier subproblem (the finer the discretization, the more
/// it needs: n = 683 needs about 10 for the first weights).
const ROUNDS: usize = 40;

/// Relative change of a barrier subproblem's cost over a round below which it has
/// stalled at its minimum (round-off of the cost is about 1e-16 relative).
const STALL: f64 = 1e-13;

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
        for frac in [0.999, 0.99, 0.95, 0.8, 0.5] {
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

/// Quadrature points whose embeddability margin is below this lie on the boundary of the
/// admissible set at the end of the barrier continuation (the last weight μ puts them at a
/// margin of about (2μ sinθ0/sinθ)² ≈ 1e-13; every other point keeps a margin of order one
/// or of the barrier weight).
const ON_BOUNDARY: f64 = 1e-9;

/// One barrier descent's result.
struct Descent {
    /// h of the closed admissible set's point the descent approaches (see [`face_height`]).
    h: f64,
    /// Whether the last barrier subproblem converged.
    converged: bool,
    /// Change of `h` over the last barrier weight (an estimate of its error).
    change: f64,
    /// The θ unknowns at the end.
    y: Vec<f64>,
}

/// The height of the point of the closed admissible set that a barrier iterate `y`
/// approaches: the quadrature points on the embeddability boundary (margin below
/// [`ON_BOUNDARY`]) contribute z_v = 0 there. The barrier keeps them at z_v ≈ 2μ sinθ0/sinθ
/// (an O(μ) excess of h), while the rest of the state is within O(μ) of the face along it
/// and within O(μ²) across it, so this height is within O(μ²) of the face's (it is a
/// stationary point of h on the face).
fn face_height<W: EnergyDensity>(o: &HeightObjective<'_, W>, y: &[f64]) -> Option<f64> {
    let x = o.full(y);
    let mut h = 0.0;
    for (q, f) in o.p.disc.quad.iter().zip(o.p.fields_at_quadrature(&x)) {
        if o.p.reference.embed_margin(f[1]) >= ON_BOUNDARY {
            h += q.weight * o.p.reference.z_v(f[0], f[1])?;
        }
    }
    Some(h)
}

/// Barrier descent of ±h from `y0`.
fn descend<W: EnergyDensity>(
    p: &BraidProblem<W>,
    sign: f64,
    tol: f64,
    y0: &[f64],
) -> Option<Descent> {
    // Barrier continuation: the lowest height of clamped or pinned ends lies on the
    // embeddability boundary; a vanishing log-barrier approaches it from inside.
    let mut y = y0.to_vec();
    let plain = HeightObjective::new(p, sign);
    let mut hs = Vec::new();
    let mut converged = true;
    for mu in BARRIERS {
        // Rounds of MAX_ITERS iterations until the subproblem converges or its cost stops
        // changing (near the boundary the gradient test cannot be met in floating point:
        // the barrier's and h's gradients, each ~1/√margin, cancel), at most ROUNDS.
        let mut settled = false;
        let mut last_cost: Option<f64> = None;
        for _ in 0..ROUNDS {
            let mut o = HeightObjective::new(p, sign);
            o.barrier = mu;
            let mut solver = ProjectedTrustRegion::new(tol, 0.1);
            solver.report = false;
            let Ok(res) = Executor::new(o, solver)
                .configure(|s: TrState| s.param(y.clone()).max_iters(MAX_ITERS))
                .run()
            else {
                break;
            };
            let cost = res.state.get_cost();
            if let Some(yn) = res.state.get_param() {
                if plain.height(yn).is_some() {
                    y = yn.clone();
                }
            }
            let done = matches!(
                res.state.get_termination_reason(),
                Some(TerminationReason::SolverConverged)
            );
            let stalled = last_cost.is_some_and(|c| (c - cost).abs() <= STALL * cost.abs());
            last_cost = Some(cost);
            if done || stalled {
                settled = true;
                break;
            }
        }
        converged &= settled;
        hs.push(face_height(&plain, &y)?);
    }
    let h = *hs.last()?;
    let change = match hs.as_slice() {
        [.., a, b] => (a - b).abs(),
        _ => f64::INFINITY,
    };
    Some(Descent {
        h,
        converged,
        change,
        y,
    })
}

/// One extreme of h.
struct Extreme {
    h: f64,
    /// Attained by an admissible state (converged, and no quadrature point on the
    /// embeddability boundary).
    attained: bool,
    /// The search's last barrier subproblem converged.
    converged: bool,
    x: Vec<f64>,
    /// Change of h over the last barrier weight.
    change: f64,
}

/// One extreme of h: the lowest (`sign` = 1) or the tallest (−1).
fn extreme<W: EnergyDensity>(p: &BraidProblem<W>, sign: f64, tol: f64) -> Extreme {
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
        return Extreme {
            h: h_ref,
            attained: true,
            converged: true,
            x: x_ref,
            change: 0.0,
        };
    }
    let mut best: Option<Descent> = None;
    // Descend from every start: h has several local extremes on the admissible set (the
    // ramps of different starts settle into different transitions), and the best is kept.
    let mut ys: Vec<(f64, Vec<f64>)> = starts(p, &o, target)
        .into_iter()
        .filter_map(|y| o.height(&y).map(|h| (sign * h, y)))
        .collect();
    ys.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, y0) in ys {
        if let Some(r) = descend(p, sign, tol, &y0) {
            if best.as_ref().is_none_or(|b| sign * r.h < sign * b.h) {
                best = Some(r);
            }
        }
    }
    let Some(d) = best else {
        return Extreme {
            h: h_ref,
            attained: false,
            converged: false,
            x: x_ref,
            change: 0.0,
        };
    };
    let x = o.full(&d.y);
    let on_boundary = p
        .fields_at_quadrature(&x)
        .iter()
        .any(|f| p.reference.embed_margin(f[1]) < ON_BOUNDARY);
    Extreme {
        h: d.h,
        attained: d.converged && !on_boundary,
        converged: d.converged,
        x,
        change: d.change,
    }
}

/// Barrier weights of the continuation (the last one, μ, keeps the points on the
/// embeddability boundary at z_v ≈ 2μ sinθ0/sinθ; [`face_height`] removes that O(μ) excess,
/// leaving O(μ²)).
const BARRIERS: [f64; 6] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

/// The reachable height range of a problem (scaled units). `tol` is the projected-gradient
/// tolerance of the two extreme searches.
pub(crate) fn height_range<W: EnergyDensity>(p: &BraidProblem<W>, tol: f64) -> HeightRange {
    let lo = extreme(p, 1.0, tol);
    let hi = extreme(p, -1.0, tol);
    HeightRange {
        min: lo.h,
        max: hi.h,
        min_attained: lo.attained,
        max_attained: hi.attained,
        converged: lo.converged && hi.converged,
        change: lo.change.max(hi.change),
        x_min: lo.x,
        x_max: hi.x,
    }
}

/// Heights that are certainly reachable, without any optimization: the lowest and tallest
/// heights of the admissible starting states of [`height_range`]. Every height between
/// them has admissible states (convexity); [`height_range`] extends the interval.
pub(crate) fn certain_heights<W: EnergyDensity>(p: &BraidProblem<W>) -> (f64, f64) {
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

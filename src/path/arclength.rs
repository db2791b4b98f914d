//! Pseudo-arclength continuation in the multiplier of a problem's constraint: paths of
//! prescribed load (force control, $\lambda = -F$) that pass limit points of the load and
//! follow the unstable branch.
//!
//! The equilibria of $f - \lambda c$ on the free unknowns form a curve $g(x, \lambda) =
//! \nabla f - \lambda\nabla c = 0$. From a solved point $(x_k, \lambda_k)$ with unit tangent
//! $t = (\dot x, \dot\lambda)$ ($K\dot x = \dot\lambda\\,a$, $K = \nabla^2 f - \lambda\nabla^2 c$,
//! $a = \nabla c$, oriented along the previous tangent), the predictor is
//! $y_k + \Delta s\\,t$ and Newton's corrector solves
//! $$\begin{bmatrix}K & -a\\\\ \dot x^\top & \dot\lambda\end{bmatrix}
//! \begin{bmatrix}dx\\\\ d\lambda\end{bmatrix} = -\begin{bmatrix}g\\\\ t^\top(y - y_k) - \Delta s\end{bmatrix}$$
//! with two banded LDLᵀ solves ($K$ is indefinite but regular away from the limit point
//! itself; a dense LU of the bordered matrix otherwise). This bordered matrix stays
//! regular at a fold, where $K$ is singular.
//!
//! The active set of the bounds is frozen within a step (the unknowns on a bound stay
//! there) and updated between steps: a step whose result leaves the box is redone with the
//! offending unknowns held on their bound, one whose held unknowns are pulled off their
//! bound is redone with them released. A step that does not converge is halved.

use crate::error::Error;
use crate::path::continuation::{
    follow, ramp, Load, PathOutcome, PathPoint, PathProblem, PressureLoad,
};
use crate::path::stability::{negative_eigenvalues, Event};
use crate::solver::linalg::{dot, norm};
use crate::solver::{
    active_set, ConstrainedProblem, Derivatives, Memo, MultiConstrainedProblem, Parts, Selected,
    Settings,
};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// Newton iterations of one corrector.
const MAX_CORRECTOR: usize = 25;
/// Step halvings before the path fails.
const MAX_HALVINGS: u32 = 12;
/// Largest change of any unknown in one step (the unknowns' units: rad for a braid).
const MAX_CHANGE: f64 = 0.05;
/// Redos of one step for active-set changes (then the step is halved).
const MAX_ACTIVE_SET_UPDATES: usize = 8;

/// An accepted step: the state, its free unknowns and the full tangent it used.
type Step = (State, Vec<usize>, (Vec<f64>, f64));

/// A state on the path: unknowns and multiplier.
#[derive(Clone, Debug)]
struct State {
    x: Vec<f64>,
    lambda: f64,
}

/// Tangent $(\dot x, \dot\lambda)$ of the equilibrium curve at `s` on the free unknowns
/// `free`, unit in the Euclidean norm (orientation left to the caller). `None` where the
/// tangent is not defined.
fn tangent<P: ConstrainedProblem>(p: &P, s: &State, free: &[usize]) -> Option<(Vec<f64>, f64)> {
    let d = p.derivatives(&s.x, s.lambda)?;
    let k = d.hess.restrict(free);
    let a: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
    // K ẋ = λ̇ a: ẋ = λ̇ K⁻¹a where K is regular, else the null vector of [K −a].
    let (mut xd, mut ld) = match k.ldlt() {
        Some(f) => (f.solve(&a), 1.0),
        None => {
            let m = free.len();
            let mut big = DMatrix::<f64>::zeros(m + 1, m + 1);
            for i in 0..m {
                for j in 0..m {
                    big[(i, j)] = k.get(i, j);
                }
                big[(i, m)] = -a[i];
            }
            let svd = big.svd(false, true);
            let vt = svd.v_t?;
            let (imin, _) = svd
                .singular_values
                .iter()
                .enumerate()
                .min_by(|x, y| x.1.total_cmp(y.1))?;
            let row = vt.row(imin);
            ((0..m).map(|i| row[i]).collect(), row[m])
        }
    };
    let nrm = (dot(&xd, &xd) + ld * ld).sqrt();
    if !(nrm.is_finite() && nrm > 0.0) {
        return None;
    }
    for v in xd.iter_mut() {
        *v /= nrm;
    }
    ld /= nrm;
    Some((xd, ld))
}

/// Newton's corrector from the predictor `y` on the hyperplane
/// $t^\top(y - y_k) = \Delta s$ (free unknowns `free`, the others fixed at `y`'s values).
fn correct<P: ConstrainedProblem>(
    p: &P,
    base: &State,
    tan: &(Vec<f64>, f64),
    ds: f64,
    free: &[usize],
    settings: &Settings,
) -> Option<(State, u64)> {
    let mut y = base.clone();
    for (j, &i) in free.iter().enumerate() {
        y.x[i] += ds * tan.0[j];
    }
    y.lambda += ds * tan.1;
    let ftol = settings.gradient_tol;
    for it in 1..=MAX_CORRECTOR as u64 {
        let d = p.derivatives(&y.x, y.lambda)?;
        let g: Vec<f64> = free
            .iter()
            .map(|&i| d.grad_f[i] - y.lambda * d.grad_c[i])
            .collect();
        let rs = free
            .iter()
            .enumerate()
            .map(|(j, &i)| tan.0[j] * (y.x[i] - base.x[i]))
            .sum::<f64>()
            + tan.1 * (y.lambda - base.lambda)
            - ds;
        let gn = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !gn.is_finite() {
            return None;
        }
        if gn <= ftol && rs.abs() <= 1e-9 * ds.abs().max(1e-12) && it > 1 {
            return Some((y, it - 1));
        }
        let k = d.hess.restrict(free);
        let a: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
        let neg_g: Vec<f64> = g.iter().map(|v| -v).collect();
        let (dx, dl) = bordered_step(&k, &a, tan, &neg_g, -rs)?;
        let step = norm(&dx).max(dl.abs());
        if !step.is_finite() || step > 0.5 {
            return None;
        }
        for (j, &i) in free.iter().enumerate() {
            y.x[i] += dx[j];
        }
        y.lambda += dl;
        // Out-of-box results are the caller's (active-set update); the domain must hold.
        p.eval(&y.x)?;
    }
    None
}

/// Solve $[K\ {-a};\ \dot x^\top\ \dot\lambda][dx; d\lambda] = [b; s]$.
fn bordered_step(
    k: &crate::solver::linalg::SymBanded,
    a: &[f64],
    tan: &(Vec<f64>, f64),
    b: &[f64],
    s: f64,
) -> Option<(Vec<f64>, f64)> {
    if let Some(f) = k.ldlt() {
        let u1 = f.solve(b);
        let u2 = f.solve(a);
        let den = dot(&tan.0, &u2) + tan.1;
        if den.is_finite() && den.abs() > 1e-12 * (norm(&u2) + 1.0) {
            let dl = (s - dot(&tan.0, &u1)) / den;
            let dx: Vec<f64> = u1.iter().zip(&u2).map(|(p, q)| p + dl * q).collect();
            if dl.is_finite() && dx.iter().all(|v| v.is_finite()) {
                return Some((dx, dl));
            }
        }
    }
    let m = a.len();
    let mut big = DMatrix::<f64>::zeros(m + 1, m + 1);
    let mut r = DVector::<f64>::zeros(m + 1);
    for i in 0..m {
        for j in 0..m {
            big[(i, j)] = k.get(i, j);
        }
        big[(i, m)] = -a[i];
        big[(m, i)] = tan.0[i];
        r[i] = b[i];
    }
    big[(m, m)] = tan.1;
    r[m] = s;
    let sol = big.lu().solve(&r)?;
    let dx: Vec<f64> = (0..m).map(|i| sol[i]).collect();
    Some((dx, sol[m]))
}

/// The unit tangent at `s` on the free unknowns `free`, oriented along `along` (a full
/// tangent) or, without one, towards loads of the sign `dir`; returned restricted to
/// `free` and in the full unknowns.
#[allow(clippy::type_complexity)]
fn oriented<P: ConstrainedProblem>(
    p: &P,
    s: &State,
    free: &[usize],
    along: Option<&(Vec<f64>, f64)>,
    dir: f64,
) -> Option<((Vec<f64>, f64), (Vec<f64>, f64))> {
    let mut t = tangent(p, s, free)?;
    let mut full = vec![0.0; s.x.len()];
    for (j, &i) in free.iter().enumerate() {
        full[i] = t.0[j];
    }
    let flip = match along {
        Some((px, pl)) => dot(px, &full) + pl * t.1 < 0.0,
        None => t.1 * dir < 0.0,
    };
    if flip {
        t.0.iter_mut().for_each(|v| *v = -*v);
        t.1 = -t.1;
        full.iter_mut().for_each(|v| *v = -*v);
    }
    let l = t.1;
    Some((t, (full, l)))
}

/// Follow the equilibria of $f - \lambda c$ from the start state (λ = 0) by pseudo-arclength
/// until the load $F = -\lambda$ reaches `final_force` (scaled), in steps of arclength that
/// start at the tangent length of one load step `final_force / (levels − 1)` and adapt to
/// the corrector's effort. The last level is solved at exactly `final_force`. Every level
/// reports its stability (on the free unknowns, no constraint: the load is prescribed) and
/// its event: a fold where the load rate $\dot\lambda$ of the tangent changed sign since the
/// previous level, a bifurcation where the inertia changed without one
/// ([`crate::path::stability`]). At most max(4 · `levels`, 64) levels are solved (a coarse
/// path's first steps shrink until the corrector converges).
pub fn follow_arclength<P: PathProblem>(
    p: &P,
    final_force: f64,
    levels: usize,
    settings: &Settings,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    follow_arclength_checked(p, final_force, levels, settings, |_, _| None, on_level)
}

/// [`follow_arclength`] with a `check` of each new level against the levels before it: a
/// `Some` error ends the path before that level is reported (for example a level whose
/// tangent stiffness is undefined).
pub fn follow_arclength_checked<P: PathProblem>(
    p: &P,
    final_force: f64,
    levels: usize,
    settings: &Settings,
    check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let p = &Memo::new(p);
    let h0 = p.reference_height();
    let report = |x: &[f64], lambda: f64, f: f64, c: f64| {
        let pressure = p.pressure();
        let volume = p.volume(x);
        PathPoint {
            level: 0,
            displacement: h0 - c,
            force: -lambda,
            x: x.to_vec(),
            energy: if pressure == 0.0 {
                f
            } else {
                f + pressure * volume
            },
            pressure,
            volume,
            negative_eigenvalues: None,
            event: None,
            height: c,
            newton_iterations: 0,
            seconds: 0.0,
        }
    };
    follow_multiplier(
        p,
        -final_force,
        final_force,
        levels,
        settings,
        &report,
        check,
        on_level,
    )
}

/// How a state of the curve is reported: from the unknowns, the multiplier λ, $f$ and $c$
/// to the [`PathPoint`] (level, stability, event, iterations and time are filled in).
type Report<'a> = dyn Fn(&[f64], f64, f64, f64) -> PathPoint + 'a;

/// The arclength loop: the equilibria of $f - \lambda c$ on the (memoized) problem `p`
/// from its start state at λ = 0 until λ reaches `target` (see [`follow_arclength`]), each
/// state reported by `report`; `final_load` is the target as the caller names it (for the
/// message of a path that does not reach it).
#[allow(clippy::too_many_arguments)]
fn follow_multiplier<P: PathProblem>(
    p: &P,
    target: f64,
    final_load: f64,
    levels: usize,
    settings: &Settings,
    report: &Report<'_>,
    mut check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    mut on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let (lo, hi) = p.bounds();
    let dl_level = target / (levels.max(2) - 1) as f64;
    let mut pts: Vec<PathPoint> = Vec::new();
    let make = |s: &State, level: usize, iters: u64, secs: f64| {
        let (f, c) = p.eval(&s.x).unwrap_or((f64::NAN, f64::NAN));
        PathPoint {
            level,
            negative_eigenvalues: negative_eigenvalues(p, &s.x, s.lambda, false),
            newton_iterations: iters,
            seconds: secs,
            ..report(&s.x, s.lambda, f, c)
        }
    };
    let fail = |pts: Vec<PathPoint>, level: usize, reason: String| PathOutcome {
        points: pts,
        failure: Some(Error::NotConverged { level, reason }),
    };
    let mut cur = State {
        x: p.start_state(),
        lambda: 0.0,
    };
    if p.eval(&cur.x).is_none() {
        return fail(pts, 0, "starting point outside the admissible set".into());
    }
    let first = make(&cur, 0, 0, 0.0);
    on_level(&first);
    pts.push(first);
    if target == 0.0 {
        return PathOutcome {
            points: pts,
            failure: None,
        };
    }
    let dir = target.signum();
    let free0 = active_set::free(&cur.x, lo, hi);
    let Some((_, mut along)) = oriented(p, &cur, &free0, None, dir) else {
        return fail(pts, 1, "the path has no tangent at the start".into());
    };
    let mut rate = along.1;
    let mut ds = (dl_level / rate).abs();
    if !ds.is_finite() {
        return fail(pts, 1, "the path has no initial load tangent".into());
    }
    let max_levels = (4 * levels).max(64);
    for level in 1..max_levels {
        let start = Instant::now();
        let mut iters = 0u64;
        let mut attempt = |ds: f64, land: bool| -> Option<Step> {
            // The active set of this step: the unknowns on a bound are held there.
            let mut base = cur.clone();
            let mut free = active_set::free(&base.x, lo, hi);
            for _ in 0..=MAX_ACTIVE_SET_UPDATES {
                let (t, tf) = if land {
                    // the hyperplane λ = target
                    ((vec![0.0; free.len()], 1.0), (vec![0.0; base.x.len()], 1.0))
                } else {
                    oriented(p, &base, &free, Some(&along), dir)?
                };
                let (y, it) = correct(p, &base, &t, ds, &free, settings)?;
                iters += it;
                let leaving: Vec<usize> = free
                    .iter()
                    .copied()
                    .filter(|&i| y.x[i] < lo[i] || y.x[i] > hi[i])
                    .collect();
                if !leaving.is_empty() {
                    // Hold them on the bound they crossed and redo the step.
                    for &i in &leaving {
                        base.x[i] = if y.x[i] < lo[i] { lo[i] } else { hi[i] };
                    }
                    free.retain(|i| !leaving.contains(i));
                    continue;
                }
                let d = p.derivatives(&y.x, y.lambda)?;
                let released: Vec<usize> = (0..y.x.len())
                    .filter(|i| free.binary_search(i).is_err())
                    .filter(|&i| {
                        let g = d.grad_f[i] - y.lambda * d.grad_c[i];
                        (active_set::on_lower(y.x[i], lo[i]) && g < 0.0)
                            || (active_set::on_upper(y.x[i], hi[i]) && g > 0.0)
                    })
                    .collect();
                if !released.is_empty() {
                    free.extend(released);
                    free.sort_unstable();
                    continue;
                }
                return Some((y, free, tf));
            }
            None
        };
        let mut halvings = 0;
        let (next, free, t_used) = loop {
            if let Some(r) = attempt(ds, false) {
                break r;
            }
            halvings += 1;
            if halvings > MAX_HALVINGS {
                return fail(
                    pts,
                    level,
                    format!(
                        "the arclength corrector did not converge (also with the step halved {MAX_HALVINGS} times)"
                    ),
                );
            }
            ds *= 0.5;
        };
        let passed = (next.lambda - target) * dir >= 0.0;
        if passed {
            // Land on the target load: the corrector on the hyperplane λ = target from the
            // last level (the branch of this step).
            let Some((y, _, _)) = attempt(target - cur.lambda, true) else {
                return fail(
                    pts,
                    level,
                    "the arclength corrector did not converge on the final load".into(),
                );
            };
            let mut pt = make(&y, level, iters, start.elapsed().as_secs_f64());
            pt.event = bifurcation(pts.last(), &pt);
            if let Some(e) = check(&pts, &pt) {
                return PathOutcome {
                    points: pts,
                    failure: Some(e),
                };
            }
            on_level(&pt);
            pts.push(pt);
            return PathOutcome {
                points: pts,
                failure: None,
            };
        }
        // The tangent at the new point, for its load rate and the next step's orientation.
        let Some((_, tn)) = oriented(p, &next, &free, Some(&t_used), dir) else {
            return fail(
                pts,
                level,
                "the tangent of the equilibrium path is not unique".into(),
            );
        };
        let mut pt = make(&next, level, iters, start.elapsed().as_secs_f64());
        pt.event = if tn.1 * rate < 0.0 {
            Some(Event::Fold)
        } else {
            bifurcation(pts.last(), &pt)
        };
        rate = tn.1;
        along = tn;
        if let Some(e) = check(&pts, &pt) {
            return PathOutcome {
                points: pts,
                failure: Some(e),
            };
        }
        on_level(&pt);
        pts.push(pt);
        cur = next;
        let ds_now = ds;
        // Adapt the step: a quick corrector lengthens it, a slow one shortens it, and no
        // unknown may change by more than MAX_CHANGE in one step.
        let change = cur
            .x
            .iter()
            .zip(&pts[pts.len() - 2].x)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if iters <= 3 && halvings == 0 {
            ds *= 1.5;
        } else if iters > 8 {
            ds *= 0.6;
        }
        if change > 0.0 {
            ds = ds.min(ds_now * MAX_CHANGE / change);
        }
    }
    fail(
        pts,
        max_levels,
        format!("the load {final_load:.6e} was not reached within {max_levels} arclength steps"),
    )
}

/// Pseudo-arclength in the pressure with a constant compressive axial force `force`
/// (scaled; 0: free ends, the isotonic test): the equilibria of $E^* + F h - p V$ followed
/// in $p$ from 0 to `final_pressure` (scaled) through limit points of the pressure, like
/// [`follow_arclength`] in the force. The constraint of the curve is the volume $V$, its
/// multiplier the pressure (beyond the problem's own, which `control = "pressure"` does not
/// have), and the height carries the load $-F$ ([`Selected`] on
/// [`PressureLoad::with_volume`]). A force other than 0 is first reached without pressure
/// by a hidden force-controlled ramp of 10 steps. Every level reports its stability under
/// a prescribed pressure and force (no active constraint).
pub fn follow_pressure_arclength<P: PressureLoad>(
    p: &P,
    final_pressure: f64,
    force: f64,
    levels: usize,
    settings: &Settings,
    check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let start = if force == 0.0 {
        p.start_state()
    } else {
        let loads: Vec<Load> = ramp(force, 11).into_iter().map(Load::Force).collect();
        let pre = follow(p, &loads, settings, |_| {});
        match (pre.failure, pre.points.last()) {
            (None, Some(last)) => last.x.clone(),
            (e, _) => {
                return PathOutcome {
                    points: Vec::new(),
                    failure: Some(Error::NotConverged {
                        level: 0,
                        reason: format!(
                            "the held axial force was not reached without pressure: {}",
                            e.map_or("no level".into(), |e| e.to_string())
                        ),
                    }),
                }
            }
        }
    };
    let h0 = p.reference_height();
    let p0 = p.pressure();
    let curve = Memo::new(Isotonic {
        selected: Selected {
            problem: p.with_volume(),
            constraint: 1,
            loads: vec![-force, 0.0],
        },
        start,
        h0,
    });
    let report = |x: &[f64], lambda: f64, f: f64, volume: f64| {
        // The unloaded start is the reference state: its shortening is 0, not the
        // round-off of the height's quadrature.
        let unloaded = force == 0.0 && lambda == 0.0;
        let height = if unloaded {
            h0
        } else {
            p.eval(x).map_or(f64::NAN, |v| v.1)
        };
        PathPoint {
            level: 0,
            displacement: h0 - height,
            force,
            x: x.to_vec(),
            // f = E − p0 V + F h: the elastic energy is f − F h + p0 V.
            energy: f - force * height + p0 * volume,
            pressure: p0 + lambda,
            volume,
            negative_eigenvalues: None,
            event: None,
            height,
            newton_iterations: 0,
            seconds: 0.0,
        }
    };
    follow_multiplier(
        &curve,
        final_pressure - p0,
        final_pressure,
        levels,
        settings,
        &report,
        check,
        on_level,
    )
}

/// The isotonic curve's problem: the volume as the constraint, the axial force as a load,
/// started from `start`.
struct Isotonic<Q> {
    selected: Selected<Q>,
    start: Vec<f64>,
    h0: f64,
}

impl<Q: MultiConstrainedProblem> ConstrainedProblem for Isotonic<Q> {
    fn dim(&self) -> usize {
        self.selected.dim()
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.selected.bounds()
    }
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
        self.selected.eval(x)
    }
    fn parts(&self, x: &[f64]) -> Option<Parts> {
        self.selected.parts(x)
    }
    fn derivatives(&self, x: &[f64], nu: f64) -> Option<Derivatives> {
        self.selected.derivatives(x, nu)
    }
}

impl<Q: MultiConstrainedProblem> PathProblem for Isotonic<Q> {
    fn start_state(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn reference_height(&self) -> f64 {
        self.h0
    }
}

/// A bifurcation: the inertia changed between two levels (without a fold).
fn bifurcation(prev: Option<&PathPoint>, pt: &PathPoint) -> Option<Event> {
    match (
        prev.and_then(|q| q.negative_eigenvalues),
        pt.negative_eigenvalues,
    ) {
        (Some(a), Some(b)) if a != b => Some(Event::Bifurcation),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::linalg::SymBanded;
    use crate::solver::Parts;

    /// f = x₀⁴/4 − x₀²/2 + ½(x₁ − x₀)², c = x₀ + 1: equilibria λ = x₀³ − x₀ with folds at
    /// x₀ = ±1/√3; the Hessian has a negative eigenvalue between them.
    struct Cubic {
        lo: Vec<f64>,
        hi: Vec<f64>,
    }
    impl ConstrainedProblem for Cubic {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
            let f = x[0].powi(4) / 4.0 - x[0].powi(2) / 2.0 + 0.5 * (x[1] - x[0]).powi(2);
            Some((f, x[0] + 1.0))
        }
        fn parts(&self, x: &[f64]) -> Option<Parts> {
            let (f, c) = self.eval(x)?;
            let mut h = SymBanded::zeros(2, 1);
            h.add(0, 0, 3.0 * x[0] * x[0] - 1.0 + 1.0);
            h.add(1, 1, 1.0);
            h.add(1, 0, -1.0);
            Some(Parts {
                f,
                c,
                grad_f: vec![x[0].powi(3) - x[0] - (x[1] - x[0]), x[1] - x[0]],
                grad_c: vec![1.0, 0.0],
                hess_f: h,
                hess_c: SymBanded::zeros(2, 1),
            })
        }
    }
    impl PathProblem for Cubic {
        fn start_state(&self) -> Vec<f64> {
            vec![-1.5, -1.5]
        }
        fn reference_height(&self) -> f64 {
            -0.5
        }
    }

    #[test]
    fn arclength_passes_both_folds_of_an_s_curve() {
        let p0 = Cubic {
            lo: vec![-10.0; 2],
            hi: vec![10.0; 2],
        };
        struct Start(Cubic);
        impl ConstrainedProblem for Start {
            fn dim(&self) -> usize {
                2
            }
            fn bounds(&self) -> (&[f64], &[f64]) {
                self.0.bounds()
            }
            fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
                self.0.eval(x)
            }
            fn parts(&self, x: &[f64]) -> Option<Parts> {
                self.0.parts(x)
            }
        }
        impl PathProblem for Start {
            fn start_state(&self) -> Vec<f64> {
                vec![-1.0, -1.0] // λ = (−1)³ + 1 = 0
            }
            fn reference_height(&self) -> f64 {
                0.0
            }
        }
        let s = Start(p0);
        // F = −λ from 0 to −2: λ rises from 0 to 2, through the folds at λ = ∓0.385.
        let out = follow_arclength(&s, -2.0, 21, &Settings::default(), |_| {});
        assert!(out.failure.is_none(), "{:?}", out.failure);
        let last = out.points.last().unwrap();
        assert!((last.force + 2.0).abs() < 1e-12);
        let x_end = last.x[0];
        assert!((x_end.powi(3) - x_end - 2.0).abs() < 1e-8, "{x_end}");
        let folds = out
            .points
            .iter()
            .filter(|pt| pt.event == Some(crate::path::stability::Event::Fold))
            .count();
        assert_eq!(folds, 2);
        for pt in &out.points {
            let x0 = pt.x[0];
            assert!((x0.powi(3) - x0 + pt.force).abs() < 1e-8);
            let k = 3.0 * x0 * x0 - 1.0;
            if k.abs() > 0.05 {
                assert_eq!(pt.negative_eigenvalues, Some(usize::from(k < 0.0)), "{x0}");
            }
        }
    }

    /// E = x₀⁴/4 − x₀²/2 + ½(x₁ − x₀)², h = x₀ + x₁ + 1, V = 2x₀ + x₁: under a pressure
    /// with free ends (F = 0) the equilibria are p = (x₀³ − x₀)/3, x₁ = x₀ + p, with folds
    /// at x₀ = ±1/√3 and one negative eigenvalue between them.
    struct Balloon {
        lo: Vec<f64>,
        hi: Vec<f64>,
        pressure: f64,
    }
    impl Balloon {
        fn energy(x: &[f64]) -> f64 {
            x[0].powi(4) / 4.0 - x[0].powi(2) / 2.0 + 0.5 * (x[1] - x[0]).powi(2)
        }
        fn energy_parts(x: &[f64]) -> (Vec<f64>, SymBanded) {
            let mut h = SymBanded::zeros(2, 1);
            h.add(0, 0, 3.0 * x[0] * x[0]);
            h.add(1, 1, 1.0);
            h.add(1, 0, -1.0);
            (vec![x[0].powi(3) - x[0] - (x[1] - x[0]), x[1] - x[0]], h)
        }
    }
    impl ConstrainedProblem for Balloon {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
            let v = 2.0 * x[0] + x[1];
            Some((Self::energy(x) - self.pressure * v, x[0] + x[1] + 1.0))
        }
        fn parts(&self, x: &[f64]) -> Option<Parts> {
            let (f, c) = ConstrainedProblem::eval(self, x)?;
            let (mut g, h) = Self::energy_parts(x);
            g[0] -= 2.0 * self.pressure;
            g[1] -= self.pressure;
            Some(Parts {
                f,
                c,
                grad_f: g,
                grad_c: vec![1.0, 1.0],
                hess_f: h,
                hess_c: SymBanded::zeros(2, 1),
            })
        }
    }
    impl PathProblem for Balloon {
        fn start_state(&self) -> Vec<f64> {
            vec![-1.0, -1.0]
        }
        fn reference_height(&self) -> f64 {
            -1.0
        }
        fn volume(&self, x: &[f64]) -> f64 {
            2.0 * x[0] + x[1]
        }
        fn pressure(&self) -> f64 {
            self.pressure
        }
    }
    impl MultiConstrainedProblem for Balloon {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn constraints(&self) -> usize {
            2
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
            Some((Self::energy(x), vec![x[0] + x[1] + 1.0, 2.0 * x[0] + x[1]]))
        }
        fn parts(&self, x: &[f64]) -> Option<crate::solver::MultiParts> {
            let (g, h) = Self::energy_parts(x);
            let c = |c: f64, grad: Vec<f64>| crate::solver::ConstraintParts {
                c,
                grad,
                hess: SymBanded::zeros(2, 1),
            };
            Some(crate::solver::MultiParts {
                f: Self::energy(x),
                grad_f: g,
                hess_f: h,
                constraints: vec![
                    c(x[0] + x[1] + 1.0, vec![1.0, 1.0]),
                    c(2.0 * x[0] + x[1], vec![2.0, 1.0]),
                ],
            })
        }
    }
    impl PressureLoad for Balloon {
        type At<'a> = Balloon;
        fn at_pressure(&self, p: f64) -> Balloon {
            Balloon {
                lo: self.lo.clone(),
                hi: self.hi.clone(),
                pressure: p,
            }
        }
        type Volume<'a> = &'a Balloon;
        fn with_volume(&self) -> &Balloon {
            self
        }
    }

    #[test]
    fn pressure_arclength_passes_both_folds_of_a_pressure_s_curve() {
        let b = Balloon {
            lo: vec![-10.0; 2],
            hi: vec![10.0; 2],
            pressure: 0.0,
        };
        // p from 0 to 2: x₀ from −1 to 2, through the folds at p = ±0.128.
        let out =
            follow_pressure_arclength(&b, 2.0, 0.0, 41, &Settings::default(), |_, _| None, |_| {});
        assert!(out.failure.is_none(), "{:?}", out.failure);
        let last = out.points.last().unwrap();
        assert!((last.pressure - 2.0).abs() < 1e-12);
        assert!((last.x[0] - 2.0).abs() < 1e-8, "{:?}", last.x);
        let folds = out
            .points
            .iter()
            .filter(|pt| pt.event == Some(Event::Fold))
            .count();
        assert_eq!(folds, 2);
        for pt in &out.points {
            let x0 = pt.x[0];
            assert!(((x0.powi(3) - x0) / 3.0 - pt.pressure).abs() < 1e-8);
            assert!((pt.x[1] - x0 - pt.pressure).abs() < 1e-8);
            assert_eq!(pt.force, 0.0);
            assert!((pt.volume - (2.0 * x0 + pt.x[1])).abs() < 1e-12);
            let k = 3.0 * x0 * x0 - 1.0;
            if k.abs() > 0.05 {
                assert_eq!(pt.negative_eigenvalues, Some(usize::from(k < 0.0)), "{x0}");
            }
        }
    }
}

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
//! A path may also hold equality constraints $h_j = h_j^\star$ beside the one it is
//! followed in (the isometric test holds the height while the pressure, the volume's
//! multiplier, is ramped: [`follow_pressure_arclength_held`]): their multipliers $\mu_j$
//! are unknowns of the corrector, whose matrix gains the borders $-\nabla h_j$ and
//! $\nabla h_j^\top$; the arclength stays in $(x, \lambda)$.
//!
//! A step that passes the target load is replaced by the landing on it (the corrector on
//! the hyperplane λ = target from the last level); a landing that does not converge is
//! halved like a step.
//!
//! The active set of the bounds is frozen within a step (the unknowns on a bound stay
//! there) and updated between steps: a step whose result leaves the box is redone with the
//! offending unknowns held on their bound, one whose held unknowns are pulled off their
//! bound is redone with them released. A step that does not converge is halved.

use crate::error::Error;
use crate::linalg::{dot, norm, SymBanded};
use crate::path::continuation::{
    follow, follow_pressure_observed, ramp, Axial, Load, PathOutcome, PathPoint, PathProblem,
    PressureLoad,
};
use crate::path::stability::{negative_eigenvalues, Event};
use crate::solver::kkt::Bordered;
use crate::solver::{
    active_set, ConstrainedProblem, Derivatives, Memo, MultiConstrainedProblem, Parts, Selected,
    Settings, TrObservers,
};
use nalgebra::DMatrix;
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
type Step = (State, Vec<usize>, Tangent);

/// A state on the path: unknowns, the multiplier of the curve's constraint (the load
/// parameter) and those of the held constraints.
#[derive(Clone, Debug)]
struct State {
    x: Vec<f64>,
    lambda: f64,
    mu: Vec<f64>,
}

/// A tangent $(\dot x, \dot\lambda, \dot\mu)$, unit in $(\dot x, \dot\lambda)$ (the held
/// multipliers' rates $\dot\mu$ follow from them and are not part of the arclength).
#[derive(Clone, Debug)]
struct Tangent {
    x: Vec<f64>,
    l: f64,
    m: Vec<f64>,
}

/// The linearization of a curve at a state, in the full unknowns.
struct Lin {
    /// Gradient of the Lagrangian $\nabla f - \lambda\nabla c - \sum_j\mu_j\nabla h_j$.
    g: Vec<f64>,
    /// $\nabla c$ (the curve's constraint, whose multiplier λ is the load parameter).
    a: Vec<f64>,
    /// $\nabla h_j$ of the held constraints.
    held: Vec<Vec<f64>>,
    /// $h_j - h_j^\star$.
    r: Vec<f64>,
    /// Hessian of the Lagrangian.
    k: SymBanded,
}

/// An equilibrium curve: the stationary points of $f - \lambda c - \sum_j \mu_j h_j$ on the
/// free unknowns with the held constraints $h_j = h_j^\star$ met, followed in λ; none held
/// for force control and the isotonic test, the height held for the isometric test.
trait Curve {
    /// Lower and upper bounds of the unknowns.
    fn bounds(&self) -> (&[f64], &[f64]);
    /// Whether `x` is in the domain.
    fn admissible(&self, x: &[f64]) -> bool;
    /// The linearization at `(x, λ, μ)`; `None` outside the domain.
    fn linearize(&self, x: &[f64], lambda: f64, mu: &[f64]) -> Option<Lin>;
}

/// A [`ConstrainedProblem`] as a curve: its constraint's multiplier is the load, nothing
/// is held.
struct Single<'a, P>(&'a P);

impl<P: ConstrainedProblem> Curve for Single<'_, P> {
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.0.bounds()
    }
    fn admissible(&self, x: &[f64]) -> bool {
        self.0.eval(x).is_some()
    }
    fn linearize(&self, x: &[f64], lambda: f64, _mu: &[f64]) -> Option<Lin> {
        let d = self.0.derivatives(x, lambda)?;
        Some(Lin {
            g: d.grad_f
                .iter()
                .zip(&d.grad_c)
                .map(|(f, c)| f - lambda * c)
                .collect(),
            a: d.grad_c,
            held: Vec::new(),
            r: Vec::new(),
            k: d.hess,
        })
    }
}

/// Two constraints of a [`MultiConstrainedProblem`]: constraint `curve`'s multiplier is
/// the load, constraint `held` is held at `target` (its multiplier an unknown).
struct Held<'a, Q> {
    problem: &'a Q,
    curve: usize,
    held: usize,
    target: f64,
}

impl<Q: MultiConstrainedProblem> Curve for Held<'_, Q> {
    fn bounds(&self) -> (&[f64], &[f64]) {
        self.problem.bounds()
    }
    fn admissible(&self, x: &[f64]) -> bool {
        self.problem.eval(x).is_some()
    }
    fn linearize(&self, x: &[f64], lambda: f64, mu: &[f64]) -> Option<Lin> {
        let d = self.problem.parts(x)?;
        let mut nu = vec![0.0; d.constraints.len()];
        nu[self.curve] = lambda;
        nu[self.held] = mu[0];
        let h = d.constraints.get(self.held)?;
        Some(Lin {
            g: d.lagrangian_gradient(&nu),
            a: d.constraints.get(self.curve)?.grad.clone(),
            held: vec![h.grad.clone()],
            r: vec![h.c - self.target],
            k: d.lagrangian_hessian(&nu),
        })
    }
}

/// The components `free` of `v`.
fn pick(v: &[f64], free: &[usize]) -> Vec<f64> {
    free.iter().map(|&i| v[i]).collect()
}

/// Tangent of the equilibrium curve at `s` on the free unknowns `free`: the null vector of
/// $[K\ {-a}\ {-A};\ A^\top\ 0\ 0]$ ($A$ the held constraints' gradients), unit in
/// $(\dot x, \dot\lambda)$ (orientation left to the caller). `None` where the tangent is
/// not defined.
fn tangent<C: Curve>(p: &C, s: &State, free: &[usize]) -> Option<Tangent> {
    let d = p.linearize(&s.x, s.lambda, &s.mu)?;
    let k = d.k.restrict(free);
    let a = pick(&d.a, free);
    let held: Vec<Vec<f64>> = d.held.iter().map(|h| pick(h, free)).collect();
    let nh = held.len();
    let m = free.len();
    // K ẋ = λ̇ a + A μ̇, Aᵀẋ = 0: at λ̇ = 1 the bordered system [K −A; Aᵀ 0] by its
    // Schur complement where K is regular, else the null vector of the whole matrix.
    let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<f64>>();
    let at_unit_load = Bordered::new(
        &k,
        held.iter().map(|h| neg(h)).collect(),
        held.clone(),
        DMatrix::zeros(nh, nh),
    );
    let regular = at_unit_load
        .uses_schur()
        .then(|| at_unit_load.solve(&a, &vec![0.0; nh]))
        .flatten();
    let (mut xd, mut ld, mut md) = match regular {
        Some((xd, md)) => (xd, 1.0, md),
        None => {
            // [K −a −A; Aᵀ 0 0], squared by a zero row so that the SVD has the whole
            // null space.
            let mut columns = vec![neg(&a)];
            columns.extend(held.iter().map(|h| neg(h)));
            let mut rows = held.clone();
            rows.push(vec![0.0; m]);
            let (xd, rest) =
                Bordered::new(&k, columns, rows, DMatrix::zeros(nh + 1, nh + 1)).null_vector()?;
            (xd, rest[0], rest[1..].to_vec())
        }
    };
    let nrm = (dot(&xd, &xd) + ld * ld).sqrt();
    if !(nrm.is_finite() && nrm > 0.0) {
        return None;
    }
    xd.iter_mut().for_each(|v| *v /= nrm);
    ld /= nrm;
    md.iter_mut().for_each(|v| *v /= nrm);
    Some(Tangent {
        x: xd,
        l: ld,
        m: md,
    })
}

/// Newton's corrector from the predictor `base + ds t` on the hyperplane
/// $t^\top(y - y_k) = \Delta s$ (free unknowns `free`, the others fixed at `base`'s values;
/// the held constraints met to `settings.constraint_tol`).
fn correct<C: Curve>(
    p: &C,
    base: &State,
    tan: &Tangent,
    ds: f64,
    free: &[usize],
    settings: &Settings,
) -> Option<(State, u64)> {
    let mut y = base.clone();
    for (j, &i) in free.iter().enumerate() {
        y.x[i] += ds * tan.x[j];
    }
    y.lambda += ds * tan.l;
    for (mj, tj) in y.mu.iter_mut().zip(&tan.m) {
        *mj += ds * tj;
    }
    let ftol = settings.gradient_tol;
    for it in 1..=MAX_CORRECTOR as u64 {
        let d = p.linearize(&y.x, y.lambda, &y.mu)?;
        let g = pick(&d.g, free);
        let rs = free
            .iter()
            .enumerate()
            .map(|(j, &i)| tan.x[j] * (y.x[i] - base.x[i]))
            .sum::<f64>()
            + tan.l * (y.lambda - base.lambda)
            - ds;
        let gn = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let rn = d.r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(gn.is_finite() && rn.is_finite()) {
            return None;
        }
        if gn <= ftol
            && rn <= settings.constraint_tol
            && rs.abs() <= 1e-9 * ds.abs().max(1e-12)
            && it > 1
        {
            return Some((y, it - 1));
        }
        let k = d.k.restrict(free);
        let a = pick(&d.a, free);
        let held: Vec<Vec<f64>> = d.held.iter().map(|h| pick(h, free)).collect();
        let neg_g: Vec<f64> = g.iter().map(|v| -v).collect();
        let neg_r: Vec<f64> = d.r.iter().map(|v| -v).collect();
        let (dx, dl, dm) = bordered_step(&k, &a, &held, tan, &neg_g, &neg_r, -rs)?;
        let step = norm(&dx).max(dl.abs());
        if !step.is_finite() || step > 0.5 || dm.iter().any(|v| !v.is_finite()) {
            return None;
        }
        for (j, &i) in free.iter().enumerate() {
            y.x[i] += dx[j];
        }
        y.lambda += dl;
        for (mj, dj) in y.mu.iter_mut().zip(&dm) {
            *mj += dj;
        }
        // Out-of-box results are the caller's (active-set update); the domain must hold.
        if !p.admissible(&y.x) {
            return None;
        }
    }
    None
}

/// Solve $[K\ {-a}\ {-A};\ \dot x^\top\ \dot\lambda\ 0;\ A^\top\ 0\ 0][dx; d\lambda; d\mu] =
/// [b; s; r]$ with the one bordered solver ([`Bordered`]: borders $(-a, -A)$, rows
/// $(\dot x, A)$, corner $\mathrm{diag}(\dot\lambda, 0)$): two (or more) banded LDLᵀ solves
/// and a small dense system, or a dense LU of the whole matrix where $K$ is singular or
/// the Schur complement nearly is (`schur_tolerance` $10^{-12}$: near a fold).
#[allow(clippy::type_complexity)]
fn bordered_step(
    k: &SymBanded,
    a: &[f64],
    held: &[Vec<f64>],
    tan: &Tangent,
    b: &[f64],
    r: &[f64],
    s: f64,
) -> Option<(Vec<f64>, f64, Vec<f64>)> {
    let nh = held.len();
    let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<f64>>();
    let mut columns = vec![neg(a)];
    columns.extend(held.iter().map(|h| neg(h)));
    let mut rows = vec![tan.x.clone()];
    rows.extend(held.iter().cloned());
    let mut corner = DMatrix::<f64>::zeros(nh + 1, nh + 1);
    corner[(0, 0)] = tan.l;
    let mut rhs = vec![s];
    rhs.extend_from_slice(r);
    let (dx, y) = Bordered::new(k, columns, rows, corner)
        .schur_tolerance(1e-12)
        .solve(b, &rhs)?;
    Some((dx, y[0], y[1..].to_vec()))
}

/// The unit tangent at `s` on the free unknowns `free`, oriented along `along` (a full
/// tangent) or, without one, towards loads of the sign `dir`; returned restricted to
/// `free` and in the full unknowns.
fn oriented<C: Curve>(
    p: &C,
    s: &State,
    free: &[usize],
    along: Option<&Tangent>,
    dir: f64,
) -> Option<(Tangent, Tangent)> {
    let mut t = tangent(p, s, free)?;
    let mut full = vec![0.0; s.x.len()];
    for (j, &i) in free.iter().enumerate() {
        full[i] = t.x[j];
    }
    let flip = match along {
        Some(a) => dot(&a.x, &full) + a.l * t.l < 0.0,
        None => t.l * dir < 0.0,
    };
    if flip {
        t.x.iter_mut().for_each(|v| *v = -*v);
        t.l = -t.l;
        t.m.iter_mut().for_each(|v| *v = -*v);
        full.iter_mut().for_each(|v| *v = -*v);
    }
    let full = Tangent {
        x: full,
        l: t.l,
        m: t.m.clone(),
    };
    Some((t, full))
}

/// Follow the equilibria of $f - \lambda c$ from the start state (λ = 0) by pseudo-arclength
/// until the load $F = -\lambda$ reaches `final_force` (scaled), in steps of arclength that
/// start at the tangent length of one load step `final_force / (levels − 1)` and adapt to
/// the corrector's effort. The last level is solved at exactly `final_force`. Every level
/// reports its stability (on the free unknowns, no constraint: the load is prescribed) and
/// its event: a fold where the load rate $\dot\lambda$ of the tangent changed sign since the
/// previous level, a bifurcation where the inertia changed without one
/// (`crate::path::stability`). At most max(4 · `levels`, 64) levels are solved (a coarse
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
pub(crate) fn follow_arclength_checked<P: PathProblem>(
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
    let start = State {
        x: p.start_state(),
        lambda: 0.0,
        mu: Vec::new(),
    };
    let report_state = |s: &State| {
        let (f, c) = p.eval(&s.x).unwrap_or((f64::NAN, f64::NAN));
        report(&s.x, s.lambda, f, c)
    };
    let stability = |s: &State| negative_eigenvalues(p, &s.x, s.lambda, false);
    follow_multiplier(
        &Single(p),
        start,
        -final_force,
        final_force,
        levels,
        settings,
        &report_state,
        &stability,
        check,
        on_level,
    )
}

/// How a state of the curve is reported: from the state to the [`PathPoint`] (level,
/// stability, event, iterations and time are filled in).
type Report<'a> = dyn Fn(&State) -> PathPoint + 'a;

/// The stability of a state: the negative eigenvalues ([`crate::path::stability`]).
type Stability<'a> = dyn Fn(&State) -> Option<usize> + 'a;

/// The arclength loop: the equilibria of the curve `p` from the solved state `start` until
/// λ reaches `target` (see [`follow_arclength`]), each state reported by `report` with its
/// `stability`; `final_load` is the target as the caller names it (for the message of a
/// path that does not reach it).
#[allow(clippy::too_many_arguments)]
fn follow_multiplier<C: Curve>(
    p: &C,
    start: State,
    target: f64,
    final_load: f64,
    levels: usize,
    settings: &Settings,
    report: &Report<'_>,
    stability: &Stability<'_>,
    mut check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    mut on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let (lo, hi) = p.bounds();
    let dl_level = (target - start.lambda) / (levels.max(2) - 1) as f64;
    let mut pts: Vec<PathPoint> = Vec::new();
    let make = |s: &State, level: usize, iters: u64, secs: f64| PathPoint {
        level,
        negative_eigenvalues: stability(s),
        newton_iterations: iters,
        seconds: secs,
        ..report(s)
    };
    let fail = |pts: Vec<PathPoint>, level: usize, reason: String| PathOutcome {
        points: pts,
        failure: Some(Error::NotConverged { level, reason }),
    };
    let mut cur = start;
    if !p.admissible(&cur.x) {
        return fail(pts, 0, "starting point outside the admissible set".into());
    }
    let first = make(&cur, 0, 0, 0.0);
    on_level(&first);
    pts.push(first);
    if target == cur.lambda {
        return PathOutcome {
            points: pts,
            failure: None,
        };
    }
    let dir = (target - cur.lambda).signum();
    let free0 = active_set::free(&cur.x, lo, hi);
    let Some((_, mut along)) = oriented(p, &cur, &free0, None, dir) else {
        return fail(pts, 1, "the path has no tangent at the start".into());
    };
    let mut rate = along.l;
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
                    let flat = |n: usize| Tangent {
                        x: vec![0.0; n],
                        l: 1.0,
                        m: vec![0.0; base.mu.len()],
                    };
                    (flat(free.len()), flat(base.x.len()))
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
                let d = p.linearize(&y.x, y.lambda, &y.mu)?;
                let released: Vec<usize> = (0..y.x.len())
                    .filter(|i| free.binary_search(i).is_err())
                    .filter(|&i| {
                        let g = d.g[i];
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
        // A step that passes the target load is replaced by the landing on it: the
        // corrector on the hyperplane λ = target from the last level (the branch of this
        // step); a step or a landing that does not converge is halved.
        let mut halvings = 0;
        let stepped = loop {
            match attempt(ds, false) {
                Some(r) if (r.0.lambda - target) * dir < 0.0 => break Ok(r),
                Some(_) => {
                    if let Some((y, _, _)) = attempt(target - cur.lambda, true) {
                        break Err(y);
                    }
                }
                None => {}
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
        let (next, free, t_used) = match stepped {
            Ok(r) => r,
            Err(y) => {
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
        };
        // The tangent at the new point, for its load rate and the next step's orientation.
        let Some((_, tn)) = oriented(p, &next, &free, Some(&t_used), dir) else {
            return fail(
                pts,
                level,
                "the tangent of the equilibrium path is not unique".into(),
            );
        };
        let mut pt = make(&next, level, iters, start.elapsed().as_secs_f64());
        pt.event = if tn.l * rate < 0.0 {
            Some(Event::Fold)
        } else {
            bifurcation(pts.last(), &pt)
        };
        rate = tn.l;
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
pub(crate) fn follow_pressure_arclength<P: PressureLoad>(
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
    let start = State {
        x: curve.start_state(),
        lambda: 0.0,
        mu: Vec::new(),
    };
    let report_state = |s: &State| {
        let (f, c) = curve.eval(&s.x).unwrap_or((f64::NAN, f64::NAN));
        report(&s.x, s.lambda, f, c)
    };
    let stability = |s: &State| negative_eigenvalues(&curve, &s.x, s.lambda, false);
    follow_multiplier(
        &Single(&curve),
        start,
        final_pressure - p0,
        final_pressure,
        levels,
        settings,
        &report_state,
        &stability,
        check,
        on_level,
    )
}

/// Pseudo-arclength in the pressure with the height held at $H_0 - \delta$ (`displacement`
/// δ, scaled; the isometric test): the equilibria of $E - pV$ on $h = H_0 - \delta$
/// followed in $p$ from 0 to `final_pressure` (scaled) through limit points of the
/// pressure. The curve's constraint is the volume $V$, its multiplier the pressure (beyond
/// the problem's own), and the held height's multiplier, the negative force, is an unknown
/// of the arclength system beside it ([`PressureLoad::with_volume`]): each corrector solves
/// $$\begin{bmatrix}K & -\nabla V & -\nabla h\\\\ \nabla h^\top & 0 & 0\\\\ \dot x^\top &
/// \dot\lambda & 0\end{bmatrix}\begin{bmatrix}dx\\\\ d\lambda\\\\ d\mu\end{bmatrix} = -
/// \begin{bmatrix}g\\\\ h - h_\star\\\\ t^\top(y - y_k) - \Delta s\end{bmatrix},$$
/// $K$ the Hessian of the Lagrangian, by banded LDLᵀ solves and a 2 × 2 system; the
/// tangent and the arclength are in $(x, \lambda)$. A height other than $H_0$ is first
/// reached without pressure by a hidden displacement-controlled ramp of 10 steps. Every
/// level reports its stability under its pressure on the tangent space of the held height,
/// as a level-by-level path does. A start where every unknown the height depends on is
/// held on a bound (the clamped mesh held at $H_0$ with $\theta_\mathrm{max} = \theta_0$:
/// the state cannot move) is solved level by level ([`follow_pressure_observed`], `levels`
/// equal pressure steps).
pub(crate) fn follow_pressure_arclength_held<P: PressureLoad>(
    p: &P,
    final_pressure: f64,
    displacement: f64,
    levels: usize,
    settings: &Settings,
    check: impl FnMut(&[PathPoint], &PathPoint) -> Option<Error>,
    on_level: impl FnMut(&PathPoint),
) -> PathOutcome {
    let h0 = p.reference_height();
    let (x0, mu0) = if displacement == 0.0 {
        (p.start_state(), 0.0)
    } else {
        let loads: Vec<Load> = ramp(displacement, 11)
            .into_iter()
            .map(Load::Displacement)
            .collect();
        let pre = follow(p, &loads, settings, |_| {});
        match (pre.failure, pre.points.last()) {
            (None, Some(last)) => (last.x.clone(), -last.force),
            (e, _) => {
                return PathOutcome {
                    points: Vec::new(),
                    failure: Some(Error::NotConverged {
                        level: 0,
                        reason: format!(
                            "the held height was not reached without pressure: {}",
                            e.map_or("no level".into(), |e| e.to_string())
                        ),
                    }),
                }
            }
        }
    };
    let p0 = p.pressure();
    let with_volume = p.with_volume();
    let curve = Held {
        problem: &with_volume,
        curve: 1,
        held: 0,
        target: h0 - displacement,
    };
    // Where every unknown the height depends on is held on a bound (the clamped mesh held
    // at H0 with θmax = θ0), the state cannot move and the force is not a function of the
    // free unknowns: such a path is solved level by level.
    let (lo, hi) = curve.bounds();
    let free = active_set::free(&x0, lo, hi);
    let moves = curve.linearize(&x0, 0.0, &[mu0]).is_some_and(|d| {
        let on_free = norm(&pick(&d.held[0], &free));
        on_free > 1e-12 * norm(&d.held[0])
    });
    if !moves {
        let loads: Vec<Load> = (0..levels.max(2))
            .map(|k| Load::Pressure {
                pressure: p0 + (final_pressure - p0) * k as f64 / (levels.max(2) - 1) as f64,
                axial: Axial::Height(displacement),
            })
            .collect();
        return follow_pressure_observed(p, &loads, settings, &TrObservers::new(), check, on_level);
    }
    let report = |s: &State| {
        // The unloaded start is the reference state: its height is H0, not the round-off
        // of the height's quadrature.
        let unloaded = displacement == 0.0 && s.lambda == 0.0 && s.mu[0] == 0.0;
        let (f, c) = with_volume
            .eval(&s.x)
            .unwrap_or((f64::NAN, vec![f64::NAN; 2]));
        let height = if unloaded { h0 } else { c[0] };
        PathPoint {
            level: 0,
            displacement: h0 - height,
            force: -s.mu[0],
            x: s.x.clone(),
            // f = E − p0 V: the elastic energy is f + p0 V.
            energy: f + p0 * c[1],
            pressure: p0 + s.lambda,
            volume: c[1],
            negative_eigenvalues: None,
            event: None,
            height,
            newton_iterations: 0,
            seconds: 0.0,
        }
    };
    let stability =
        |s: &State| negative_eigenvalues(&p.at_pressure(p0 + s.lambda), &s.x, s.mu[0], true);
    follow_multiplier(
        &curve,
        State {
            x: x0,
            lambda: 0.0,
            mu: vec![mu0],
        },
        final_pressure - p0,
        final_pressure,
        levels,
        settings,
        &report,
        &stability,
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
    use crate::linalg::SymBanded;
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

    /// Two-unknown pressure S-curves: E = x₀⁴/4 − x₀²/2 + ½s², h = x₀ + x₁ + 1,
    /// V = 2x₀ + x₁, with the coupling s of the two toys:
    ///
    /// - the balloon (`held = false`), s = x₁ − x₀: under a pressure with free ends (F = 0)
    ///   the equilibria are p = (x₀³ − x₀)/3, x₁ = x₀ + p, with folds at x₀ = ±1/√3 and one
    ///   negative eigenvalue between them;
    /// - the bellows (`held = true`), s = x₁ + x₀ + 1, h held at 0: on the held height
    ///   E = x₀⁴/4 − x₀²/2 and V = x₀ − 1, so the equilibria are p = x₀³ − x₀ (folds at
    ///   x₀ = ±1/√3, one negative eigenvalue on the held height's tangent space between
    ///   them) with the force F = −μ = p.
    struct Toy {
        lo: Vec<f64>,
        hi: Vec<f64>,
        pressure: f64,
        held: bool,
    }
    impl Toy {
        /// s = x₁ + σx₀ + κ: (σ, κ) = (−1, 0) for the balloon, (1, 1) for the bellows.
        fn coupling(&self) -> (f64, f64) {
            if self.held {
                (1.0, 1.0)
            } else {
                (-1.0, 0.0)
            }
        }
        fn energy(&self, x: &[f64]) -> f64 {
            let (sigma, kappa) = self.coupling();
            let s = x[1] + sigma * x[0] + kappa;
            x[0].powi(4) / 4.0 - x[0].powi(2) / 2.0 + 0.5 * s * s
        }
        fn energy_parts(&self, x: &[f64]) -> (Vec<f64>, SymBanded) {
            let (sigma, kappa) = self.coupling();
            let s = x[1] + sigma * x[0] + kappa;
            let mut h = SymBanded::zeros(2, 1);
            h.add(0, 0, 3.0 * x[0] * x[0] - 1.0 + sigma * sigma);
            h.add(1, 1, 1.0);
            h.add(1, 0, sigma);
            (vec![x[0].powi(3) - x[0] + sigma * s, s], h)
        }
    }
    impl ConstrainedProblem for Toy {
        fn dim(&self) -> usize {
            2
        }
        fn bounds(&self) -> (&[f64], &[f64]) {
            (&self.lo, &self.hi)
        }
        fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
            let v = 2.0 * x[0] + x[1];
            Some((self.energy(x) - self.pressure * v, x[0] + x[1] + 1.0))
        }
        fn parts(&self, x: &[f64]) -> Option<Parts> {
            let (f, c) = ConstrainedProblem::eval(self, x)?;
            let (mut g, h) = self.energy_parts(x);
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
    impl PathProblem for Toy {
        fn start_state(&self) -> Vec<f64> {
            if self.held {
                vec![-1.0, 0.0]
            } else {
                vec![-1.0, -1.0]
            }
        }
        fn reference_height(&self) -> f64 {
            if self.held {
                0.0
            } else {
                -1.0
            }
        }
        fn volume(&self, x: &[f64]) -> f64 {
            2.0 * x[0] + x[1]
        }
        fn pressure(&self) -> f64 {
            self.pressure
        }
    }
    impl MultiConstrainedProblem for Toy {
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
            Some((self.energy(x), vec![x[0] + x[1] + 1.0, 2.0 * x[0] + x[1]]))
        }
        fn parts(&self, x: &[f64]) -> Option<crate::solver::MultiParts> {
            let (g, h) = self.energy_parts(x);
            let c = |c: f64, grad: Vec<f64>| crate::solver::ConstraintParts {
                c,
                grad,
                hess: SymBanded::zeros(2, 1),
            };
            Some(crate::solver::MultiParts {
                f: self.energy(x),
                grad_f: g,
                hess_f: h,
                constraints: vec![
                    c(x[0] + x[1] + 1.0, vec![1.0, 1.0]),
                    c(2.0 * x[0] + x[1], vec![2.0, 1.0]),
                ],
            })
        }
    }
    impl PressureLoad for Toy {
        type At<'a> = Toy;
        fn at_pressure(&self, p: f64) -> Toy {
            Toy {
                lo: self.lo.clone(),
                hi: self.hi.clone(),
                pressure: p,
                held: self.held,
            }
        }
        type Volume<'a> = &'a Toy;
        fn with_volume(&self) -> &Toy {
            self
        }
    }

    #[test]
    fn pressure_arclength_passes_both_folds_of_a_pressure_s_curve() {
        let b = Toy {
            lo: vec![-10.0; 2],
            hi: vec![10.0; 2],
            pressure: 0.0,
            held: false,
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

    #[test]
    fn pressure_arclength_at_a_held_height_passes_both_folds() {
        let b = Toy {
            lo: vec![-10.0; 2],
            hi: vec![10.0; 2],
            pressure: 0.0,
            held: true,
        };
        // p from 0 to 6: x₀ from −1 to 2, through the folds at p = ±0.385.
        let out = follow_pressure_arclength_held(
            &b,
            6.0,
            0.0,
            41,
            &Settings::default(),
            |_, _| None,
            |_| {},
        );
        assert!(out.failure.is_none(), "{:?}", out.failure);
        let last = out.points.last().unwrap();
        assert!((last.pressure - 6.0).abs() < 1e-12);
        assert!((last.x[0] - 2.0).abs() < 1e-8, "{:?}", last.x);
        let folds = out
            .points
            .iter()
            .filter(|pt| pt.event == Some(Event::Fold))
            .count();
        assert_eq!(folds, 2);
        let mut unstable = 0;
        for pt in &out.points {
            let x0 = pt.x[0];
            assert!((x0.powi(3) - x0 - pt.pressure).abs() < 1e-8, "{pt:?}");
            assert!((pt.x[0] + pt.x[1] + 1.0).abs() < 1e-9, "{pt:?}");
            assert!((pt.height - 0.0).abs() < 1e-9);
            assert!((pt.force - pt.pressure).abs() < 1e-8, "{pt:?}");
            assert!((pt.volume - (2.0 * x0 + pt.x[1])).abs() < 1e-12);
            let k = 3.0 * x0 * x0 - 1.0;
            if k.abs() > 0.05 {
                assert_eq!(pt.negative_eigenvalues, Some(usize::from(k < 0.0)), "{x0}");
                unstable += usize::from(k < 0.0);
            }
        }
        assert!(unstable > 0, "the unstable branch was not visited");
    }
}

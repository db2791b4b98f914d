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
//! multiplier, is ramped: [`pressure_arclength_held`]): their multipliers $\mu_j$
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

use crate::linalg::{dot, norm, SymBanded};
use crate::path::continuation::{
    ramp, Axial, Load, LoadStepper, PathPoint, PathProblem, PressureLoad,
};
use crate::path::runner::{
    AttemptError, CorrectorIteration, Halving, Inner, PathError, PathErrorKind, Step, Stepper,
};
use crate::path::stability::{negative_eigenvalues, Event};
use crate::solver::kkt::Bordered;
use crate::solver::{
    active_set, ConstrainedProblem, Derivatives, Memo, MultiConstrainedProblem, Parts, Selected,
    Settings, Status,
};
use nalgebra::DMatrix;

/// Newton iterations of one corrector.
const MAX_CORRECTOR: usize = 25;
/// Step halvings before the path fails.
const MAX_HALVINGS: u32 = 12;
/// Largest change of any unknown in one step (the unknowns' units: rad for a braid).
const MAX_CHANGE: f64 = 0.05;
/// Redos of one step for active-set changes (then the step is halved).
const MAX_ACTIVE_SET_UPDATES: usize = 8;

/// An accepted step: the state, its free unknowns and the full tangent it used.
type Stepped = (State, Vec<usize>, Tangent);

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
struct Single<P>(P);

impl<P: ConstrainedProblem> Curve for Single<P> {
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
struct Held<Q> {
    problem: Q,
    curve: usize,
    held: usize,
    target: f64,
}

impl<Q: MultiConstrainedProblem> Curve for Held<Q> {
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
/// the held constraints met to `settings.constraint_tol`); `on_step` sees each Newton step.
fn correct<C: Curve>(
    p: &C,
    base: &State,
    tan: &Tangent,
    ds: f64,
    free: &[usize],
    settings: &Settings,
    on_step: &mut dyn FnMut(&CorrectorIteration),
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
        on_step(&CorrectorIteration {
            iteration: it,
            gradient: gn,
            held: rn,
            arclength: rs,
            step,
        });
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

/// Force control by pseudo-arclength: the equilibria of $f - \lambda c$ followed from the
/// start state (λ = 0) until the load $F = -\lambda$ reaches `final_force` (scaled), in
/// steps of arclength that start at the tangent length of one load step
/// `final_force / (levels − 1)` and adapt to the corrector's effort. The last level is
/// solved at exactly `final_force`. Every level reports its stability (on the free
/// unknowns, no constraint: the load is prescribed) and its event: a fold where the load
/// rate $\dot\lambda$ of the tangent changed sign since the previous level, a bifurcation
/// where the inertia changed without one (`crate::path::stability`). At most
/// max(4 · `levels`, 64) levels are solved (a coarse path's first steps shrink until the
/// corrector converges). The problem is wrapped in a [`Memo`] for the whole path.
pub fn force_arclength<'a, P: PathProblem>(
    p: &'a P,
    final_force: f64,
    levels: usize,
    settings: &'a Settings,
) -> impl Stepper + 'a {
    let curve = Single(Memo::new(p));
    let start = State {
        x: curve.0.start_state(),
        lambda: 0.0,
        mu: Vec::new(),
    };
    let report = |c: &Single<Memo<&P>>, s: &State| {
        let p = &c.0;
        let h0 = p.reference_height();
        let (f, height) = p.eval(&s.x).unwrap_or((f64::NAN, f64::NAN));
        let pressure = p.pressure();
        let volume = p.volume(&s.x);
        PathPoint {
            level: 0,
            displacement: h0 - height,
            force: -s.lambda,
            x: s.x.clone(),
            energy: if pressure == 0.0 {
                f
            } else {
                f + pressure * volume
            },
            pressure,
            volume,
            negative_eigenvalues: None,
            event: None,
            height,
            newton_iterations: 0,
            seconds: 0.0,
        }
    };
    let stability =
        |c: &Single<Memo<&P>>, s: &State| negative_eigenvalues(&c.0, &s.x, s.lambda, false);
    ArcStepper::new(
        curve,
        start,
        -final_force,
        final_force,
        levels,
        settings,
        Box::new(report),
        Box::new(stability),
    )
}

/// How a state of the curve `C` is reported: from the state to the [`PathPoint`] (level,
/// stability, event, iterations and time are filled in).
type Report<'a, C> = Box<dyn Fn(&C, &State) -> PathPoint + 'a>;

/// The stability of a state: the negative eigenvalues ([`crate::path::stability`]).
type Stability<'a, C> = Box<dyn Fn(&C, &State) -> Option<usize> + 'a>;

/// The equilibrium pending acceptance: a step, or the landing on the target load.
enum Pending {
    Step(Stepped),
    Landing(State),
}

/// Pseudo-arclength on the curve `C`, as a stepper: the equilibria of `C` from a solved
/// state until λ reaches `target` (see [`force_arclength`]). Each level's step is an
/// arclength ([`Halving::Shorten`] up to 12 times); a step that passes the target is
/// replaced by the landing on it, which ends the path.
struct ArcStepper<'a, C: Curve> {
    curve: C,
    settings: &'a Settings,
    report: Report<'a, C>,
    stability: Stability<'a, C>,
    /// The λ the path ends at, and the final load as the caller names it (for the message
    /// of a path that does not reach it).
    target: f64,
    final_load: f64,
    levels: usize,
    max_levels: usize,
    /// The last accepted state, the tangent it was reached along and its load rate.
    cur: State,
    along: Tangent,
    rate: f64,
    dir: f64,
    /// The arclength of the next step.
    ds: f64,
    /// Corrector iterations of the level's converged correctors (the step adaptation's
    /// measure of effort).
    iters: u64,
    pending: Option<Pending>,
    /// The pending step's state and the tangent there, for the next step.
    next: Option<(State, Tangent)>,
    landed: bool,
    /// An error found at the start that stops the path after its first level.
    deferred: Option<PathError>,
}

impl<'a, C: Curve> ArcStepper<'a, C> {
    /// The stepper of the curve from `start` to λ = `target`.
    #[allow(clippy::too_many_arguments)]
    fn new(
        curve: C,
        start: State,
        target: f64,
        final_load: f64,
        levels: usize,
        settings: &'a Settings,
        report: Report<'a, C>,
        stability: Stability<'a, C>,
    ) -> Self {
        let n = start.x.len();
        ArcStepper {
            curve,
            settings,
            report,
            stability,
            target,
            final_load,
            levels,
            max_levels: (4 * levels).max(64),
            along: Tangent {
                x: vec![0.0; n],
                l: 0.0,
                m: Vec::new(),
            },
            cur: start,
            rate: 0.0,
            dir: 0.0,
            ds: 0.0,
            iters: 0,
            pending: None,
            next: None,
            landed: false,
            deferred: None,
        }
    }

    /// The reported point of a state (its level, stability and iterations set).
    fn make(&self, s: &State, level: usize, iters: u64) -> PathPoint {
        PathPoint {
            level,
            negative_eigenvalues: (self.stability)(&self.curve, s),
            newton_iterations: iters,
            ..(self.report)(&self.curve, s)
        }
    }

    /// One corrector from the last state with the step `ds` (on the hyperplane λ =
    /// target if `land`), the active set of the bounds updated between redos.
    fn try_step(&mut self, ds: f64, land: bool, inner: &mut Inner<'_, '_>) -> Option<Stepped> {
        let p = &self.curve;
        let (lo, hi) = p.bounds();
        // The active set of this step: the unknowns on a bound are held there.
        let mut base = self.cur.clone();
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
                oriented(p, &base, &free, Some(&self.along), self.dir)?
            };
            let (y, it) = correct(p, &base, &t, ds, &free, self.settings, &mut |c| {
                inner.corrector(c)
            })?;
            self.iters += it;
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
    }
}

impl<C: Curve> Stepper for ArcStepper<'_, C> {
    fn halving(&self) -> Halving {
        Halving::Shorten {
            times: MAX_HALVINGS,
        }
    }

    fn start(&mut self, _inner: &mut Inner<'_, '_>) -> Result<Option<PathPoint>, PathError> {
        if !self.curve.admissible(&self.cur.x) {
            return Err(PathError::new(
                0,
                PathErrorKind::Solver {
                    status: Status::InfeasibleStart,
                    halvings: 0,
                },
                "starting point outside the admissible set",
            ));
        }
        let first = self.make(&self.cur, 0, 0);
        if self.target == self.cur.lambda {
            self.landed = true;
            return Ok(Some(first));
        }
        self.dir = (self.target - self.cur.lambda).signum();
        let dl_level = (self.target - self.cur.lambda) / (self.levels.max(2) - 1) as f64;
        let (lo, hi) = self.curve.bounds();
        let free0 = active_set::free(&self.cur.x, lo, hi);
        match oriented(&self.curve, &self.cur, &free0, None, self.dir) {
            None => {
                self.deferred = Some(PathError::new(
                    1,
                    PathErrorKind::Tangent,
                    "the path has no tangent at the start",
                ));
            }
            Some((_, along)) => {
                self.rate = along.l;
                self.along = along;
                self.ds = (dl_level / self.rate).abs();
                if !self.ds.is_finite() {
                    self.deferred = Some(PathError::new(
                        1,
                        PathErrorKind::Tangent,
                        "the path has no initial load tangent",
                    ));
                }
            }
        }
        Ok(Some(first))
    }

    fn next_step(&mut self, accepted: &[PathPoint]) -> Result<Option<Step>, PathError> {
        if let Some(e) = self.deferred.take() {
            return Err(e);
        }
        if self.landed {
            return Ok(None);
        }
        if accepted.len() >= self.max_levels {
            let limit = self.max_levels;
            return Err(PathError::new(
                limit,
                PathErrorKind::StepLimit { limit },
                format!(
                    "the load {:.6e} was not reached within {limit} arclength steps",
                    self.final_load
                ),
            ));
        }
        self.iters = 0;
        Ok(Some(Step {
            from: 0.0,
            to: self.ds,
            halvings: 0,
            hidden: false,
        }))
    }

    fn attempt(&mut self, step: &Step, inner: &mut Inner<'_, '_>) -> Result<(), AttemptError> {
        // A step that passes the target load is replaced by the landing on it: the
        // corrector on the hyperplane λ = target from the last level (the branch of this
        // step); a step or a landing that does not converge is halved.
        match self.try_step(step.to, false, inner) {
            Some(r) if (r.0.lambda - self.target) * self.dir < 0.0 => {
                self.pending = Some(Pending::Step(r));
                Ok(())
            }
            Some(_) => {
                let to_target = self.target - self.cur.lambda;
                match self.try_step(to_target, true, inner) {
                    Some((y, _, _)) => {
                        self.pending = Some(Pending::Landing(y));
                        Ok(())
                    }
                    None => Err(AttemptError::Corrector),
                }
            }
            None => Err(AttemptError::Corrector),
        }
    }

    fn hide(&mut self, _step: &Step) {}

    fn accept(&mut self, _step: &Step, accepted: &[PathPoint]) -> Result<PathPoint, PathError> {
        let level = accepted.len();
        match self.pending.take() {
            Some(Pending::Landing(y)) => {
                let mut pt = self.make(&y, level, self.iters);
                pt.event = bifurcation(accepted.last(), &pt);
                self.landed = true;
                self.next = None;
                Ok(pt)
            }
            Some(Pending::Step((next, free, t_used))) => {
                // The tangent at the new point, for its load rate and the next step's
                // orientation.
                let Some((_, tn)) = oriented(&self.curve, &next, &free, Some(&t_used), self.dir)
                else {
                    return Err(PathError::new(
                        level,
                        PathErrorKind::Tangent,
                        "the tangent of the equilibrium path is not unique",
                    ));
                };
                let mut pt = self.make(&next, level, self.iters);
                pt.event = if tn.l * self.rate < 0.0 {
                    Some(Event::Fold)
                } else {
                    bifurcation(accepted.last(), &pt)
                };
                self.next = Some((next, tn));
                Ok(pt)
            }
            None => Err(PathError::new(
                level,
                PathErrorKind::Other,
                "no equilibrium to accept",
            )),
        }
    }

    fn commit(&mut self, step: &Step, _pt: &PathPoint, accepted: &[PathPoint]) {
        let Some((next, tn)) = self.next.take() else {
            return; // a landing: the path is complete
        };
        self.rate = tn.l;
        self.along = tn;
        self.cur = next;
        let ds_now = step.to;
        self.ds = ds_now;
        // Adapt the step: a quick corrector lengthens it, a slow one shortens it, and no
        // unknown may change by more than MAX_CHANGE in one step.
        let change = match accepted.last() {
            Some(prev) => self
                .cur
                .x
                .iter()
                .zip(&prev.x)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs())),
            None => 0.0,
        };
        if self.iters <= 3 && step.halvings == 0 {
            self.ds *= 1.5;
        } else if self.iters > 8 {
            self.ds *= 0.6;
        }
        if change > 0.0 {
            self.ds = self.ds.min(ds_now * MAX_CHANGE / change);
        }
    }

    fn failed(&self, level: usize, error: AttemptError, halvings: u32) -> PathError {
        let kind = match error {
            AttemptError::Solver(status) => PathErrorKind::Solver { status, halvings },
            AttemptError::Corrector => PathErrorKind::Corrector { halvings },
        };
        PathError::new(
            level,
            kind,
            format!(
                "the arclength corrector did not converge (also with the step halved {MAX_HALVINGS} times)"
            ),
        )
    }
}

/// Builds a path's stepper once its preparation (a hidden ramp) ran.
type Prepare<'a> =
    Box<dyn FnOnce(&mut Inner<'_, '_>) -> Result<Box<dyn Stepper + 'a>, PathError> + 'a>;

/// A stepper that is built at the start of its path, from the result of a hidden ramp:
/// the pressure controls by arclength, whose curves start at the held axial condition.
struct Prepared<'a> {
    prepare: Option<Prepare<'a>>,
    stepper: Option<Box<dyn Stepper + 'a>>,
}

impl<'a> Prepared<'a> {
    /// The stepper `prepare` builds at the start.
    fn new(
        prepare: impl FnOnce(&mut Inner<'_, '_>) -> Result<Box<dyn Stepper + 'a>, PathError> + 'a,
    ) -> Self {
        Prepared {
            prepare: Some(Box::new(prepare)),
            stepper: None,
        }
    }
    fn not_started() -> PathError {
        PathError::new(0, PathErrorKind::Other, "the path was not prepared")
    }
}

impl Stepper for Prepared<'_> {
    fn halving(&self) -> Halving {
        self.stepper.as_ref().map_or(
            Halving::Shorten {
                times: MAX_HALVINGS,
            },
            |s| s.halving(),
        )
    }
    fn start(&mut self, inner: &mut Inner<'_, '_>) -> Result<Option<PathPoint>, PathError> {
        let prepare = self.prepare.take().ok_or_else(Prepared::not_started)?;
        let stepper = self.stepper.insert(prepare(inner)?);
        stepper.start(inner)
    }
    fn next_step(&mut self, accepted: &[PathPoint]) -> Result<Option<Step>, PathError> {
        match &mut self.stepper {
            Some(s) => s.next_step(accepted),
            None => Err(Prepared::not_started()),
        }
    }
    fn attempt(&mut self, step: &Step, inner: &mut Inner<'_, '_>) -> Result<(), AttemptError> {
        match &mut self.stepper {
            Some(s) => s.attempt(step, inner),
            None => Err(AttemptError::Corrector),
        }
    }
    fn hide(&mut self, step: &Step) {
        if let Some(s) = &mut self.stepper {
            s.hide(step)
        }
    }
    fn accept(&mut self, step: &Step, accepted: &[PathPoint]) -> Result<PathPoint, PathError> {
        match &mut self.stepper {
            Some(s) => s.accept(step, accepted),
            None => Err(Prepared::not_started()),
        }
    }
    fn commit(&mut self, step: &Step, pt: &PathPoint, accepted: &[PathPoint]) {
        if let Some(s) = &mut self.stepper {
            s.commit(step, pt, accepted)
        }
    }
    fn failed(&self, level: usize, error: AttemptError, halvings: u32) -> PathError {
        match &self.stepper {
            Some(s) => s.failed(level, error, halvings),
            None => Prepared::not_started(),
        }
    }
}

/// The hidden ramp of 10 steps without pressure to the held axial condition `last` (a
/// displacement or a force) of a pressure path by arclength: its last state and the
/// negative force there, or the error `what` names.
fn held_start<P: PathProblem>(
    p: &P,
    last: Load,
    what: &str,
    settings: &Settings,
    inner: &mut Inner<'_, '_>,
) -> Result<(Vec<f64>, f64), PathError> {
    let loads: Vec<Load> = ramp(last.value(), 11)
        .into_iter()
        .map(|v| match last {
            Load::Force(_) => Load::Force(v),
            _ => Load::Displacement(v),
        })
        .collect();
    let pre = inner
        .nested(LoadStepper::new(p, loads, settings).without_stability())
        .run();
    match (pre.failure, pre.points.last()) {
        (None, Some(last)) => Ok((last.x.clone(), -last.force)),
        (e, _) => {
            let reason = format!(
                "the held {what} was not reached without pressure: {}",
                e.as_ref().map_or("no level".into(), |e| e.to_string())
            );
            let cause = e.unwrap_or_else(|| PathError::new(0, PathErrorKind::Other, "no level"));
            Err(PathError::new(
                0,
                PathErrorKind::Preparation(Box::new(cause)),
                reason,
            ))
        }
    }
}

/// Pseudo-arclength in the pressure with a constant compressive axial force `force`
/// (scaled; 0: free ends, the isotonic test): the equilibria of $E^* + F h - p V$ followed
/// in $p$ from 0 to `final_pressure` (scaled) through limit points of the pressure, like
/// [`force_arclength`] in the force. The constraint of the curve is the volume $V$, its
/// multiplier the pressure (beyond the problem's own, which `control = "pressure"` does not
/// have), and the height carries the load $-F$ ([`Selected`] on
/// `PressureLoad::with_volume`). A force other than 0 is first reached without pressure
/// by a hidden force-controlled ramp of 10 steps. Every level reports its stability under
/// a prescribed pressure and force (no active constraint).
pub(crate) fn pressure_arclength<'a, P: PressureLoad>(
    p: &'a P,
    final_pressure: f64,
    force: f64,
    levels: usize,
    settings: &'a Settings,
) -> impl Stepper + 'a {
    Prepared::new(move |inner: &mut Inner<'_, '_>| {
        let start = if force == 0.0 {
            p.start_state()
        } else {
            held_start(p, Load::Force(force), "axial force", settings, inner)?.0
        };
        let h0 = p.reference_height();
        let p0 = p.pressure();
        let curve = Single(Memo::new(Isotonic {
            selected: Selected {
                problem: p.with_volume(),
                constraint: 1,
                loads: vec![-force, 0.0],
            },
            start,
            h0,
        }));
        let report = move |c: &Single<Memo<Isotonic<P::Volume<'a>>>>, s: &State| {
            let (f, volume) = c.0.eval(&s.x).unwrap_or((f64::NAN, f64::NAN));
            // The unloaded start is the reference state: its shortening is 0, not the
            // round-off of the height's quadrature.
            let unloaded = force == 0.0 && s.lambda == 0.0;
            let height = if unloaded {
                h0
            } else {
                p.eval(&s.x).map_or(f64::NAN, |v| v.1)
            };
            PathPoint {
                level: 0,
                displacement: h0 - height,
                force,
                x: s.x.clone(),
                // f = E − p0 V + F h: the elastic energy is f − F h + p0 V.
                energy: f - force * height + p0 * volume,
                pressure: p0 + s.lambda,
                volume,
                negative_eigenvalues: None,
                event: None,
                height,
                newton_iterations: 0,
                seconds: 0.0,
            }
        };
        let stability = |c: &Single<Memo<Isotonic<P::Volume<'a>>>>, s: &State| {
            negative_eigenvalues(&c.0, &s.x, s.lambda, false)
        };
        let start = State {
            x: curve.0.start_state(),
            lambda: 0.0,
            mu: Vec::new(),
        };
        let stepper: Box<dyn Stepper + 'a> = Box::new(ArcStepper::new(
            curve,
            start,
            final_pressure - p0,
            final_pressure,
            levels,
            settings,
            Box::new(report),
            Box::new(stability),
        ));
        Ok(stepper)
    })
}

/// Pseudo-arclength in the pressure with the height held at $H_0 - \delta$ (`displacement`
/// δ, scaled; the isometric test): the equilibria of $E - pV$ on $h = H_0 - \delta$
/// followed in $p$ from 0 to `final_pressure` (scaled) through limit points of the
/// pressure. The curve's constraint is the volume $V$, its multiplier the pressure (beyond
/// the problem's own), and the held height's multiplier, the negative force, is an unknown
/// of the arclength system beside it (`PressureLoad::with_volume`): each corrector solves
/// $$\begin{bmatrix}K & -\nabla V & -\nabla h\\\\ \nabla h^\top & 0 & 0\\\\ \dot x^\top &
/// \dot\lambda & 0\end{bmatrix}\begin{bmatrix}dx\\\\ d\lambda\\\\ d\mu\end{bmatrix} = -
/// \begin{bmatrix}g\\\\ h - h_\star\\\\ t^\top(y - y_k) - \Delta s\end{bmatrix},$$
/// $K$ the Hessian of the Lagrangian, by banded LDLᵀ solves and a 2 × 2 system; the
/// tangent and the arclength are in $(x, \lambda)$. A height other than $H_0$ is first
/// reached without pressure by a hidden displacement-controlled ramp of 10 steps. Every
/// level reports its stability under its pressure on the tangent space of the held height,
/// as a level-by-level path does. A start where every unknown the height depends on is
/// held on a bound (the clamped mesh held at $H_0$ with $\theta_\mathrm{max} = \theta_0$:
/// the state cannot move) is solved level by level ([`LoadStepper::pressure`], `levels`
/// equal pressure steps).
pub(crate) fn pressure_arclength_held<'a, P: PressureLoad>(
    p: &'a P,
    final_pressure: f64,
    displacement: f64,
    levels: usize,
    settings: &'a Settings,
) -> impl Stepper + 'a {
    Prepared::new(move |inner: &mut Inner<'_, '_>| {
        let h0 = p.reference_height();
        let (x0, mu0) = if displacement == 0.0 {
            (p.start_state(), 0.0)
        } else {
            held_start(
                p,
                Load::Displacement(displacement),
                "height",
                settings,
                inner,
            )?
        };
        let p0 = p.pressure();
        let curve = Held {
            problem: p.with_volume(),
            curve: 1,
            held: 0,
            target: h0 - displacement,
        };
        // Where every unknown the height depends on is held on a bound (the clamped mesh
        // held at H0 with θmax = θ0), the state cannot move and the force is not a
        // function of the free unknowns: such a path is solved level by level.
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
            let stepper: Box<dyn Stepper + 'a> =
                Box::new(LoadStepper::pressure(p, loads, settings));
            return Ok(stepper);
        }
        let report = move |c: &Held<P::Volume<'a>>, s: &State| {
            // The unloaded start is the reference state: its height is H0, not the
            // round-off of the height's quadrature.
            let unloaded = displacement == 0.0 && s.lambda == 0.0 && s.mu[0] == 0.0;
            let (f, c) = c
                .problem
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
        let stability = move |_: &Held<P::Volume<'a>>, s: &State| {
            negative_eigenvalues(&p.at_pressure(p0 + s.lambda), &s.x, s.mu[0], true)
        };
        let stepper: Box<dyn Stepper + 'a> = Box::new(ArcStepper::new(
            curve,
            State {
                x: x0,
                lambda: 0.0,
                mu: vec![mu0],
            },
            final_pressure - p0,
            final_pressure,
            levels,
            settings,
            Box::new(report),
            Box::new(stability),
        ));
        Ok(stepper)
    })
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
    use crate::path::runner::Runner;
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
        let settings = Settings::default();
        let out = Runner::new(force_arclength(&s, -2.0, 21, &settings)).run();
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
        let settings = Settings::default();
        let out = Runner::new(pressure_arclength(&b, 2.0, 0.0, 41, &settings)).run();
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
        let settings = Settings::default();
        let out = Runner::new(pressure_arclength_held(&b, 6.0, 0.0, 41, &settings)).run();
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

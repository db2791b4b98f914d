//! An equilibrium curve of pseudo-arclength ([`Curve`]: one constraint followed, [`Single`],
//! or one more held, [`Held`]), its unit tangent ([`tangent`], [`oriented`]) and Newton's
//! corrector on the arclength hyperplane ([`correct`], [`bordered_step`]).

use crate::linalg::{dot, norm, SymBanded};
use crate::path::runner::CorrectorIteration;
use crate::solver::kkt::Bordered;
use crate::solver::{ConstrainedProblem, MultiConstrainedProblem, Settings};
use nalgebra::DMatrix;

/// Newton iterations of one corrector.
const MAX_CORRECTOR: usize = 25;

/// A state on the path: unknowns, the multiplier of the curve's constraint (the load
/// parameter) and those of the held constraints.
#[derive(Clone, Debug)]
pub(super) struct State {
    pub(super) x: Vec<f64>,
    pub(super) lambda: f64,
    pub(super) mu: Vec<f64>,
}

/// A tangent $(\dot x, \dot\lambda, \dot\mu)$, unit in $(\dot x, \dot\lambda)$ (the held
/// multipliers' rates $\dot\mu$ follow from them and are not part of the arclength).
#[derive(Clone, Debug)]
pub(super) struct Tangent {
    pub(super) x: Vec<f64>,
    pub(super) l: f64,
    pub(super) m: Vec<f64>,
}

/// The linearization of a curve at a state, in the full unknowns.
pub(super) struct Lin {
    /// Gradient of the Lagrangian $\nabla f - \lambda\nabla c - \sum_j\mu_j\nabla h_j$.
    pub(super) g: Vec<f64>,
    /// $\nabla c$ (the curve's constraint, whose multiplier λ is the load parameter).
    a: Vec<f64>,
    /// $\nabla h_j$ of the held constraints.
    pub(super) held: Vec<Vec<f64>>,
    /// $h_j - h_j^\star$.
    r: Vec<f64>,
    /// Hessian of the Lagrangian.
    k: SymBanded,
}

/// An equilibrium curve: the stationary points of $f - \lambda c - \sum_j \mu_j h_j$ on the
/// free unknowns with the held constraints $h_j = h_j^\star$ met, followed in λ; none held
/// for force control and the isotonic test, the height held for the isometric test.
pub(super) trait Curve {
    /// Lower and upper bounds of the unknowns.
    fn bounds(&self) -> (&[f64], &[f64]);
    /// Whether `x` is in the domain.
    fn admissible(&self, x: &[f64]) -> bool;
    /// The linearization at `(x, λ, μ)`; `None` outside the domain.
    fn linearize(&self, x: &[f64], lambda: f64, mu: &[f64]) -> Option<Lin>;
}

/// A [`ConstrainedProblem`] as a curve: its constraint's multiplier is the load, nothing
/// is held.
pub(super) struct Single<P>(pub(super) P);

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
pub(super) struct Held<Q> {
    pub(super) problem: Q,
    pub(super) curve: usize,
    pub(super) held: usize,
    pub(super) target: f64,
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
pub(super) fn pick(v: &[f64], free: &[usize]) -> Vec<f64> {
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
pub(super) fn correct<C: Curve>(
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
pub(super) fn oriented<C: Curve>(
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

//! The assembled problem's check ([`derivatives`]): E and h, their gradients and Hessians
//! as the solver sees them, against the `f64` path and central differences.

use super::density::w_hessian;
use super::judge::{judge, judge_values, Candidate, Tolerance, DEFAULT_STEP, EPS, STEP_FACTORS};
use super::report::DerivativeReport;
use crate::assembly::{to_local, BraidProblem};
use crate::discretization::bspline::LocalBasis;
use crate::discretization::chain::LocalChain;
use crate::discretization::Discretization;
use crate::error::{Error, Result};
use crate::linalg::SymBanded;
use crate::model::energy::EnergyDensity;

/// The name of each unknown of a discretization: `θ_k` / `φ_k`, k the coefficient.
pub fn unknown_names(disc: &Discretization) -> Vec<String> {
    let mut names = vec![String::new(); disc.ndof];
    for (k, d) in disc.theta.dof.iter().enumerate() {
        if let Some(i) = d {
            names[*i] = format!("θ_{k}");
        }
    }
    if let Some(p) = &disc.phi {
        for (k, d) in p.dof.iter().enumerate() {
            if let Some(i) = d {
                names[*i] = format!("φ_{k}");
            }
        }
    }
    names
}

/// Compare AD and finite-difference derivatives of E and h at `state` (the unknowns),
/// with the default step and [`Tolerance`].
///
/// The state must be admissible (embeddable, with the step's neighbourhood embeddable
/// too); bounds are not required, since E and h are defined outside them.
pub fn derivatives<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
) -> Result<DerivativeReport> {
    derivatives_with(problem, state, DEFAULT_STEP, Tolerance::default())
}

/// [`derivatives`] with a chosen base step (the default tolerance).
pub fn derivatives_with_step<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
    step: f64,
) -> Result<DerivativeReport> {
    derivatives_with(problem, state, step, Tolerance::default())
}

/// Sizes of the terms summed into E, h and each entry of their gradients: the same sums
/// with every factor replaced by its absolute value. For E each term also counts the
/// round-off of the strain deviations $\Delta u = u - u_0$ (of size $\epsilon|u|$), as
/// $|\partial W/\partial u|\,|u| + \max_i b_i\,\epsilon|u|^2$.
fn term_magnitudes<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
) -> Option<(f64, f64, Vec<f64>, Vec<f64>)> {
    let n = p.disc.ndof;
    let (mut me, mut mh) = (0.0, 0.0);
    let mut ge = vec![0.0; n];
    let mut gh = vec![0.0; n];
    let bmax = p.stiffness.b.iter().fold(0.0f64, |m, b| m.max(b.abs()));
    for (q, f) in p.disc.quad.iter().zip(p.fields_at_quadrature(x)) {
        let ((ve, g_e, _), (vh, g_h, _)) = p.local_hessians(&f)?;
        let w = q.weight.abs();
        let u = p.reference.strains(&to_local(&f))?;
        let du = [u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]];
        let (_, gw, _) = w_hessian(&p.density, &p.stiffness, du);
        let unorm = u.iter().chain(&p.u0).fold(0.0f64, |m, v| m.max(v.abs()));
        let gnorm = gw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let strain_roundoff = (gnorm * unorm + bmax * EPS * unorm * unorm) / p.reference.sin0;
        me += w * (ve.abs() + strain_roundoff);
        mh += w * vh.abs();
        let abs_basis = LocalBasis {
            index: q.basis.index,
            d: q.basis.d.map(|r| r.map(f64::abs)),
        };
        let chain = LocalChain::new(&abs_basis, p.disc.local_dofs(&q.basis));
        chain.add_gradient::<5>(w, &g_e.map(f64::abs), &mut ge);
        chain.add_gradient::<2>(w, &[g_h[0].abs(), g_h[1].abs(), 0.0, 0.0, 0.0], &mut gh);
    }
    Some((me, mh, ge, gh))
}

/// [`derivatives`] with a chosen base step and tolerance.
pub fn derivatives_with<W: EnergyDensity>(
    problem: &BraidProblem<W>,
    state: &[f64],
    step: f64,
    tol: Tolerance,
) -> Result<DerivativeReport> {
    let n = problem.disc.ndof;
    validate(n, state, step)?;
    let names = unknown_names(&problem.disc);
    let p0 = problem
        .assemble_parts(state)
        .ok_or_else(|| not_embeddable("the state"))?;
    let (e64, h64) = problem
        .objective_and_height(state)
        .ok_or_else(|| not_embeddable("the state"))?;
    let (mut me, mh, mut mge, mgh) =
        term_magnitudes(problem, state).ok_or_else(|| not_embeddable("the state"))?;
    // Under a held pressure the solver minimizes E − pV: E, its gradient and Hessian
    // here are those of E − pV, and the magnitudes count the pressure's terms.
    if let Some(p) = problem.pressure {
        let v = problem
            .volume(state)
            .ok_or_else(|| not_embeddable("the state"))?;
        let bare = problem
            .assemble_parts_at(state, None)
            .ok_or_else(|| not_embeddable("the state"))?;
        me += (p * v).abs();
        for (m, (a, b)) in mge.iter_mut().zip(p0.grad_f.iter().zip(&bare.grad_f)) {
            *m += (a - b).abs();
        }
    }
    let steps: Vec<f64> = STEP_FACTORS.iter().map(|f| f * step).collect();
    let fd = Differences::of(problem, state, &steps);
    fd.require_neighbours(&names)?;
    Ok(DerivativeReport {
        dim: n,
        step,
        values: [
            judge_values(
                "E",
                vec![("dual path vs f64 path".into(), p0.f, e64, me)],
                tol,
            ),
            judge_values(
                "h",
                vec![("dual path vs f64 path".into(), p0.c, h64, mh)],
                tol,
            ),
        ],
        quantities: [
            judge(
                "grad E",
                gradient_candidates(&names, &p0.grad_f, &fd.grad_e, me, &mge),
                &steps,
                tol,
            ),
            judge(
                "grad h",
                gradient_candidates(&names, &p0.grad_c, &fd.grad_h, mh, &mgh),
                &steps,
                tol,
            ),
            judge(
                "Hess E",
                hessian_candidates(&names, &p0.hess_f, &fd.hess_e, &mge),
                &steps,
                tol,
            ),
            judge(
                "Hess h",
                hessian_candidates(&names, &p0.hess_c, &fd.hess_h, &mgh),
                &steps,
                tol,
            ),
        ],
        unknowns: names,
    })
}

/// The inputs of [`derivatives_with`]: a state of `n` finite entries and a step > 0.
fn validate(n: usize, state: &[f64], step: f64) -> Result<()> {
    if state.len() != n {
        return Err(Error::Inadmissible(format!(
            "state has {} entries, the problem has {n} unknowns",
            state.len()
        )));
    }
    if state.iter().any(|v| !v.is_finite()) {
        return Err(Error::Inadmissible("state has non-finite entries".into()));
    }
    if !(step.is_finite() && step > 0.0) {
        return Err(Error::Inadmissible(format!(
            "finite-difference step must be > 0, got {step}"
        )));
    }
    Ok(())
}

/// The error for a state (or a neighbour of it, `what`) that is not embeddable.
fn not_embeddable(what: &str) -> Error {
    Error::Inadmissible(format!(
        "{what} is not embeddable (|θ_v| ≥ 1/(R0 tan θ0) or θ ≤ 0 somewhere)"
    ))
}

/// Central differences of the assembled problem along every unknown at every step of a
/// sweep: `grad_*[s][j]` of the `f64` values E and h along unknown j at step s, and
/// `hess_*[s][j][i]` of the AD gradients (column j, the direction; row i). `None` where a
/// neighbour is not embeddable.
struct Differences {
    grad_e: Vec<Vec<Option<f64>>>,
    grad_h: Vec<Vec<Option<f64>>>,
    hess_e: Vec<Vec<Option<Vec<f64>>>>,
    hess_h: Vec<Vec<Option<Vec<f64>>>>,
}

impl Differences {
    /// The differences at `state` with the steps `steps`.
    fn of<W: EnergyDensity>(problem: &BraidProblem<W>, state: &[f64], steps: &[f64]) -> Self {
        let n = problem.disc.ndof;
        let ns = steps.len();
        let mut grad_e = vec![vec![None; n]; ns];
        let mut grad_h = vec![vec![None; n]; ns];
        let mut hess_e: Vec<Vec<Option<Vec<f64>>>> = vec![vec![None; n]; ns];
        let mut hess_h: Vec<Vec<Option<Vec<f64>>>> = vec![vec![None; n]; ns];
        let mut xp = state.to_vec();
        for (s, &h) in steps.iter().enumerate() {
            for j in 0..n {
                xp[j] = state[j] + h;
                let plus = problem
                    .objective_and_height(&xp)
                    .zip(problem.assemble_parts(&xp));
                xp[j] = state[j] - h;
                let minus = problem
                    .objective_and_height(&xp)
                    .zip(problem.assemble_parts(&xp));
                xp[j] = state[j];
                let (Some(((ep, hp), gp)), Some(((em, hm), gm))) = (plus, minus) else {
                    continue;
                };
                grad_e[s][j] = Some((ep - em) / (2.0 * h));
                grad_h[s][j] = Some((hp - hm) / (2.0 * h));
                hess_e[s][j] = Some(
                    (0..n)
                        .map(|i| (gp.grad_f[i] - gm.grad_f[i]) / (2.0 * h))
                        .collect(),
                );
                hess_h[s][j] = Some(
                    (0..n)
                        .map(|i| (gp.grad_c[i] - gm.grad_c[i]) / (2.0 * h))
                        .collect(),
                );
            }
        }
        Differences {
            grad_e,
            grad_h,
            hess_e,
            hess_h,
        }
    }

    /// Every unknown needs two neighbouring steps that are admissible.
    fn require_neighbours(&self, names: &[String]) -> Result<()> {
        let ns = self.grad_e.len();
        for (j, name) in names.iter().enumerate() {
            if !(1..ns).any(|s| self.grad_e[s][j].is_some() && self.grad_e[s - 1][j].is_some()) {
                return Err(not_embeddable(&format!(
                    "a finite-difference neighbour along {name}"
                )));
            }
        }
        Ok(())
    }
}

/// The entries of a gradient: exact `ad`, differences `fd[s][i]`, the size `m` of the
/// differenced value and the growth `slope[i]` of the terms of entry i.
fn gradient_candidates(
    names: &[String],
    ad: &[f64],
    fd: &[Vec<Option<f64>>],
    m: f64,
    slope: &[f64],
) -> Vec<Candidate> {
    let ns = fd.len();
    (0..names.len())
        .map(|i| Candidate {
            i,
            j: i,
            at: names[i].clone(),
            ad: ad[i],
            fd: (0..ns).map(|s| fd[s][i]).collect(),
            magnitude: m,
            slope: slope[i],
        })
        .collect()
}

/// The entries of a Hessian: exact `ad`, differences `fd[s][j][i]` of the gradient along
/// column j, the size `m[i]` of the terms of gradient entry i; the growth is the row's
/// sum of |ad|.
fn hessian_candidates(
    names: &[String],
    ad: &SymBanded,
    fd: &[Vec<Option<Vec<f64>>>],
    m: &[f64],
) -> Vec<Candidate> {
    let n = names.len();
    let ns = fd.len();
    let mut v = Vec::with_capacity(n * n);
    for i in 0..n {
        let row: f64 = (0..n).map(|j| ad.get(i, j).abs()).sum();
        for j in 0..n {
            v.push(Candidate {
                i,
                j,
                at: format!("{}, {}", names[i], names[j]),
                ad: ad.get(i, j),
                fd: (0..ns)
                    .map(|s| fd[s][j].as_ref().map(|col| col[i]))
                    .collect(),
                magnitude: m[i],
                slope: row,
            });
        }
    }
    v
}

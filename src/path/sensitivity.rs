//! Sensitivity of an equilibrium along the displacement-controlled path: the exact tangent
//! stiffness $dF/d\delta$ and the second derivatives of the energy parts $d^2E_i/d\delta^2$
//! (paper §3.3, Fig. 6), with no finite differences.
//!
//! At a solved level of Eq. 30, $\min E$ s.t. $h(x) = h_\star = H_0 - \delta$ and the θ
//! bounds, the KKT conditions on the free unknowns are
//! $$\nabla E - \lambda\nabla h = 0,\qquad h(x) = H_0 - \delta,$$
//! with the force $F = -\lambda$. Freezing the active bounds (θ coefficients at a bound
//! whose multiplier is nonzero stay fixed) and differentiating once in δ gives the
//! bordered system
//! $$\begin{bmatrix} H_L & a\\\\ a^\top & 0\end{bmatrix}
//!   \begin{bmatrix} x' \\\\ -\lambda'\end{bmatrix} = \begin{bmatrix} 0 \\\\ -1\end{bmatrix},
//! \qquad H_L = \nabla^2E - \lambda\nabla^2h,\ a = \nabla h,$$
//! solved by banded LDLᵀ solves with $H_L$, $y = H_L^{-1}a$: $\lambda' = -1/(a^\top y)$,
//! $x' = \lambda' y$, so $dF/d\delta = -\lambda' = 1/(a^\top H_L^{-1} a)$. Where $H_L$
//! itself is singular but the bordered matrix is not (with φ free the stiffness changes
//! sign, and there $a^\top H_L^{-1}a$ passes through ±∞), the bordered matrix is factored
//! densely with partial pivoting instead (≤ 87 × 87 for the paper case).
//! Differentiating twice,
//! $$H_L x'' = \lambda'' a + 2\lambda'\\,\nabla^2h\\,x' - D^3L[x', x'],\qquad
//!   a^\top x'' = -x'^\top\nabla^2h\\,x',$$
//! where $D^3L[x',x']$ is the gradient of $x'^\top\nabla^2 L\\,x'$, $L = E - \lambda h$. Then
//! $$\frac{d^2E_i}{d\delta^2} = x'^\top\nabla^2E_i\\,x' + \nabla E_i^\top x''.$$
//! For the total energy this equals $x'^\top H_L x' = -\lambda' = dF/d\delta$ (a built-in
//! check, reported as [`Tangent::energy_curvature`]).
//!
//! All directional derivatives come from one [`HyperHyperDual64`] evaluation per local
//! input and quadrature point, through the same generic integrands as the assembly
//! (`BraidProblem::energy_integrand`, `Reference::z_v`): with the local inputs
//! $l + (\varepsilon_1 + \varepsilon_2)\\,l' + \varepsilon_3 e_a$, the
//! $\varepsilon_1\varepsilon_2\varepsilon_3$ part is $D^3L_q[l', l', e_a]$ and the
//! $\varepsilon_1\varepsilon_3$ part $D^2 z_{,v}[l', e_a]$.
//!
//! The derivatives are one-sided in the direction of increasing compression: a θ
//! coefficient sitting on a bound with a vanishing multiplier is free unless the tangent
//! would push it through the bound, in which case it is frozen too (lock onset).

use crate::assembly::BraidProblem;
use crate::discretization::QuadPoint;
use crate::error::{Error, Result};
use crate::model::energy::EnergyDensity;
use crate::model::strains::Local;
use crate::solver::linalg::{dot, Ldlt, SymBanded};
use crate::solver::problem::ConstrainedProblem;
use nalgebra::{DMatrix, DVector, Dyn, LU};
use num_dual::{DualNum, HyperHyperDual64};

/// Multiplier (scaled gradient of the Lagrangian) above which a bound counts as active.
pub const ACTIVE_MULTIPLIER_TOL: f64 = 1e-7;

/// Distance to a bound (rad) within which a θ coefficient counts as sitting on it.
pub const ON_BOUND_TOL: f64 = 1e-10;

/// First- and second-order sensitivity of one equilibrium (scaled units: lengths by R0,
/// energies by N_f B_ref/R0, forces by N_f B_ref/R0²).
#[derive(Clone, Debug)]
pub struct Tangent {
    /// Whether each unknown was frozen (an active bound).
    pub frozen: Vec<bool>,
    /// $dx/d\delta$ (zero on frozen unknowns).
    pub dx: Vec<f64>,
    /// $d^2x/d\delta^2$ (zero on frozen unknowns).
    pub d2x: Vec<f64>,
    /// Tangent stiffness $dF/d\delta = -d\lambda/d\delta$.
    pub stiffness: f64,
    /// $d^2F/d\delta^2 = -d^2\lambda/d\delta^2$.
    pub stiffness_rate: f64,
    /// $d^2E/d\delta^2 = x'^\top\nabla^2E\\,x' + \nabla E^\top x''$ (equals `stiffness`).
    pub energy_curvature: f64,
    /// $d^2E_i/d\delta^2$ of the quadratic parts (bend 1, bend 2, twist), as in
    /// [`BraidProblem::energy_parts`].
    pub part_curvatures: [f64; 3],
}

impl Tangent {
    /// Curvature of the whole bending energy (bend 1 + bend 2).
    pub fn bending_curvature(&self) -> f64 {
        self.part_curvatures[0] + self.part_curvatures[1]
    }
    /// Curvature of the torsional energy.
    pub fn twist_curvature(&self) -> f64 {
        self.part_curvatures[2]
    }
}

/// Hyper-hyper-dual number $re + e_1\varepsilon_1 + e_2\varepsilon_2 + e_3\varepsilon_3$.
fn hhd(re: f64, e1: f64, e2: f64, e3: f64) -> HyperHyperDual64 {
    HyperHyperDual64::new(re, e1, e2, e3, 0.0, 0.0, 0.0, 0.0)
}

/// Jacobian of the five local inputs with respect to the eight local coefficient slots
/// (θ slots 0–3: θ, θ_v, θ_vv; φ slots 4–7: φ, φ_v), as in the assembly.
fn local_jacobian(q: &QuadPoint) -> [[f64; 8]; 5] {
    let d = &q.basis.d;
    let mut jac = [[0.0f64; 8]; 5];
    for k in 0..4 {
        for a in 0..3 {
            jac[a][k] = d[a][k];
        }
        jac[3][4 + k] = d[0][k];
        jac[4][4 + k] = d[1][k];
    }
    jac
}

/// Local inputs $l'$ of a direction `dir` in the unknowns (fixed coefficients contribute 0).
fn local_direction(dofs: &[Option<usize>; 8], jac: &[[f64; 8]; 5], dir: &[f64]) -> [f64; 5] {
    let mut l = [0.0; 5];
    for (slot, d) in dofs.iter().enumerate() {
        if let Some(i) = *d {
            for (a, la) in l.iter_mut().enumerate() {
                *la += jac[a][slot] * dir[i];
            }
        }
    }
    l
}

/// `out += w Jᵀ g`: a local gradient in the inputs chained to the unknowns.
fn scatter(dofs: &[Option<usize>; 8], jac: &[[f64; 8]; 5], w: f64, g: &[f64; 5], out: &mut [f64]) {
    for (slot, d) in dofs.iter().enumerate() {
        if let Some(i) = *d {
            let s: f64 = (0..5).map(|a| g[a] * jac[a][slot]).sum();
            out[i] += w * s;
        }
    }
}

/// The quadratic energy parts $\tfrac12 b_i\Delta u_i^2/\sin\theta_0$ (bend 1, bend 2,
/// twist) at a point, generic over dual numbers (cf. [`crate::model::energy::quadratic_parts`]).
pub fn part_integrands<W: EnergyDensity, D: DualNum<f64> + Copy>(
    p: &BraidProblem<W>,
    x: &Local<D>,
) -> Option<[D; 3]> {
    let u = p.reference.strains(x)?;
    let s = p.reference.sin0;
    let mut out = [D::zero(); 3];
    for i in 0..3 {
        let du = u[i] - p.u0[i];
        out[i] = du * du * (0.5 * p.stiffness.b[i] / s);
    }
    Some(out)
}

fn local_of<D: Copy>(y: &[D; 5]) -> Local<D> {
    Local {
        theta: y[0],
        theta_v: y[1],
        theta_vv: y[2],
        phi: y[3],
        phi_v: y[4],
    }
}

/// Dual inputs $l_b + (\varepsilon_1 + \varepsilon_2) d1_b + \varepsilon_3 d3_b$; φ inputs
/// stay zero when φ ≡ 0.
fn dual_inputs(l: &[f64; 5], d1: &[f64; 5], d3: &[f64; 5], nin: usize) -> [HyperHyperDual64; 5] {
    let mut y = [hhd(0.0, 0.0, 0.0, 0.0); 5];
    for b in 0..nin {
        y[b] = hhd(l[b], d1[b], d1[b], d3[b]);
    }
    y
}

fn inadmissible() -> Error {
    Error::Inadmissible("sensitivity evaluated at a state that is not embeddable".into())
}

fn singular(what: &str) -> Error {
    Error::Inadmissible(format!(
        "sensitivity: {what} is singular (no unique tangent of the equilibrium path)"
    ))
}

/// Solver of the bordered KKT system on the kept unknowns,
/// $\begin{bmatrix}K & a\\\\ a^\top & 0\end{bmatrix}\begin{bmatrix}u\\\\ \mu\end{bmatrix}
/// = \begin{bmatrix}b\\\\ s\end{bmatrix}$, $K = H_L$ restricted.
enum Bordered {
    /// Two banded LDLᵀ solves: $y = K^{-1}a$, then $u = K^{-1}b - \mu y$ with
    /// $\mu = (a^\top K^{-1}b - s)/(a^\top y)$.
    Banded {
        factor: Ldlt,
        a: Vec<f64>,
        y: Vec<f64>,
        aty: f64,
    },
    /// Dense LU with partial pivoting of the whole bordered matrix. Used when $K$ itself
    /// is singular (e.g. where the stiffness changes sign, φ free: $a^\top K^{-1}a$ passes
    /// through ±∞) while the bordered system is not.
    Dense(LU<f64, Dyn, Dyn>),
}

impl Bordered {
    fn new(k: &SymBanded, a: Vec<f64>) -> Result<Self> {
        if let Some(factor) = k.ldlt() {
            let y = factor.solve(&a);
            let aty = dot(&a, &y);
            if aty != 0.0 && aty.is_finite() && y.iter().all(|v| v.is_finite()) {
                return Ok(Bordered::Banded { factor, a, y, aty });
            }
        }
        Self::dense(k, &a)
    }

    fn dense(k: &SymBanded, a: &[f64]) -> Result<Self> {
        let m = a.len();
        let mut d = DMatrix::<f64>::zeros(m + 1, m + 1);
        for i in 0..m {
            for j in 0..m {
                d[(i, j)] = k.get(i, j);
            }
            d[(i, m)] = a[i];
            d[(m, i)] = a[i];
        }
        let lu = d.lu();
        if !lu.is_invertible() {
            return Err(singular("the bordered KKT system"));
        }
        Ok(Bordered::Dense(lu))
    }

    /// $(u, \mu)$ for the right-hand side $(b, s)$.
    fn solve(&self, b: &[f64], s: f64) -> Result<(Vec<f64>, f64)> {
        let (u, mu) = match self {
            Bordered::Banded { factor, a, y, aty } => {
                let kb = factor.solve(b);
                let mu = (dot(a, &kb) - s) / aty;
                let u: Vec<f64> = kb.iter().zip(y).map(|(kb, y)| kb - mu * y).collect();
                (u, mu)
            }
            Bordered::Dense(lu) => {
                let m = b.len();
                let mut r = DVector::<f64>::zeros(m + 1);
                for (ri, bi) in r.iter_mut().zip(b) {
                    *ri = *bi;
                }
                r[m] = s;
                let sol = lu
                    .solve(&r)
                    .ok_or_else(|| singular("the bordered KKT system"))?;
                (sol.rows(0, m).iter().copied().collect(), sol[m])
            }
        };
        if !(mu.is_finite() && u.iter().all(|v| v.is_finite())) {
            return Err(singular("the bordered KKT system"));
        }
        Ok((u, mu))
    }
}

/// First-order part: frozen set, the bordered system, $x'$, $\lambda'$.
struct FirstOrder {
    frozen: Vec<bool>,
    keep: Vec<usize>,
    sys: Bordered,
    dx: Vec<f64>,
    dlambda: f64,
}

fn first_order<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
) -> Result<FirstOrder> {
    let n = p.dim();
    let der = p.assemble(x, lambda).ok_or_else(inadmissible)?;
    let (lo, hi) = p.bounds();
    let mut frozen = vec![false; n];
    let mut on_lower = vec![false; n];
    let mut on_upper = vec![false; n];
    for i in 0..n {
        let g = der.grad_f[i] - lambda * der.grad_c[i];
        on_lower[i] = x[i] - lo[i] <= ON_BOUND_TOL;
        on_upper[i] = hi[i] - x[i] <= ON_BOUND_TOL;
        frozen[i] = (on_lower[i] && g > ACTIVE_MULTIPLIER_TOL)
            || (on_upper[i] && g < -ACTIVE_MULTIPLIER_TOL);
    }
    // Freeze degenerate bounds the tangent would cross, until the tangent is feasible.
    loop {
        let keep: Vec<usize> = (0..n).filter(|&i| !frozen[i]).collect();
        if keep.is_empty() {
            return Err(singular(
                "the frozen problem (every unknown on an active bound)",
            ));
        }
        let k = der.hess.restrict(&keep);
        let a: Vec<f64> = keep.iter().map(|&i| der.grad_c[i]).collect();
        let sys = Bordered::new(&k, a)?;
        // [H_L a; aᵀ 0][x'; −λ'] = [0; −1]
        let (u, mu) = sys.solve(&vec![0.0; keep.len()], -1.0)?;
        let dlambda = -mu;
        let mut dx = vec![0.0; n];
        for (j, &i) in keep.iter().enumerate() {
            dx[i] = u[j];
        }
        let crossing: Vec<usize> = keep
            .iter()
            .copied()
            .filter(|&i| (on_lower[i] && dx[i] < 0.0) || (on_upper[i] && dx[i] > 0.0))
            .collect();
        if crossing.is_empty() {
            return Ok(FirstOrder {
                frozen,
                keep,
                sys,
                dx,
                dlambda,
            });
        }
        for i in crossing {
            frozen[i] = true;
        }
    }
}

/// Tangent stiffness $dF/d\delta = 1/(a^\top H_L^{-1}a)$ (scaled) at an equilibrium `x`
/// with height multiplier `lambda` (= −F).
pub fn tangent_stiffness<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
) -> Result<f64> {
    Ok(-first_order(p, x, lambda)?.dlambda)
}

/// Full first- and second-order sensitivity at an equilibrium `x` with height multiplier
/// `lambda` (= −F), see the module documentation.
pub fn tangent<W: EnergyDensity>(p: &BraidProblem<W>, x: &[f64], lambda: f64) -> Result<Tangent> {
    let n = p.dim();
    let fo = first_order(p, x, lambda)?;
    let nin = if p.has_phi() { 5 } else { 3 };
    let fields = p.fields_at_quadrature(x);
    // Right-hand side r = 2λ' ∇²h x' − D³L[x', x'] and the scalar x'ᵀ∇²h x'.
    let mut r = vec![0.0; n];
    let mut xhx = 0.0;
    for (q, f) in p.disc.quad.iter().zip(&fields) {
        let dofs = p.disc.local_dofs(&q.basis);
        let jac = local_jacobian(q);
        let l1 = local_direction(&dofs, &jac, &fo.dx);
        let mut local = [0.0; 5];
        for a in 0..nin {
            let mut ea = [0.0; 5];
            ea[a] = 1.0;
            let y = dual_inputs(f, &l1, &ea, nin);
            let e = p.energy_integrand(&local_of(&y)).ok_or_else(inadmissible)?;
            let z = p.reference.z_v(y[0], y[1]).ok_or_else(inadmissible)?;
            let d3l = e.eps1eps2eps3 - lambda * z.eps1eps2eps3;
            local[a] = 2.0 * fo.dlambda * z.eps1eps3 - d3l;
            if a == 0 {
                xhx += q.weight * z.eps1eps2;
            }
        }
        scatter(&dofs, &jac, q.weight, &local, &mut r);
    }
    let rk: Vec<f64> = fo.keep.iter().map(|&i| r[i]).collect();
    // [H_L a; aᵀ 0][x''; −λ''] = [r; −x'ᵀ∇²h x']
    let (z, mu) = fo.sys.solve(&rk, -xhx)?;
    let d2lambda = -mu;
    let mut d2x = vec![0.0; n];
    for (j, &i) in fo.keep.iter().enumerate() {
        d2x[i] = z[j];
    }
    // d²E_i/dδ² = D²E_i[x', x'] + DE_i[x''] for the parts and the total.
    let mut parts = [0.0; 3];
    let mut total = 0.0;
    for (q, f) in p.disc.quad.iter().zip(&fields) {
        let dofs = p.disc.local_dofs(&q.basis);
        let jac = local_jacobian(q);
        let l1 = local_direction(&dofs, &jac, &fo.dx);
        let l2 = local_direction(&dofs, &jac, &d2x);
        let y = dual_inputs(f, &l1, &l2, nin);
        let loc = local_of(&y);
        let e = p.energy_integrand(&loc).ok_or_else(inadmissible)?;
        total += q.weight * (e.eps1eps2 + e.eps3);
        let pi = part_integrands(p, &loc).ok_or_else(inadmissible)?;
        for i in 0..3 {
            parts[i] += q.weight * (pi[i].eps1eps2 + pi[i].eps3);
        }
    }
    Ok(Tangent {
        frozen: fo.frozen,
        dx: fo.dx,
        d2x,
        stiffness: -fo.dlambda,
        stiffness_rate: -d2lambda,
        energy_curvature: total,
        part_curvatures: parts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tridiagonal(d: &[f64], off: f64) -> SymBanded {
        let mut k = SymBanded::zeros(d.len(), 1);
        for (i, di) in d.iter().enumerate() {
            k.add(i, i, *di);
            if i > 0 {
                k.add(i, i - 1, off);
            }
        }
        k
    }

    #[test]
    fn bordered_banded_and_dense_agree() {
        let k = tridiagonal(&[4.0, -3.0, 5.0, 6.0], 1.0);
        let a = vec![1.0, 2.0, -1.0, 0.5];
        let b = [0.3, -1.0, 2.0, 0.7];
        let banded = Bordered::new(&k, a.clone()).unwrap();
        assert!(matches!(banded, Bordered::Banded { .. }));
        let dense = Bordered::dense(&k, &a).unwrap();
        let (u1, m1) = banded.solve(&b, -1.5).unwrap();
        let (u2, m2) = dense.solve(&b, -1.5).unwrap();
        assert!((m1 - m2).abs() < 1e-12);
        for (x, y) in u1.iter().zip(&u2) {
            assert!((x - y).abs() < 1e-12);
        }
        // residuals of K u + μ a = b and aᵀu = s
        let ku = k.matvec(&u1);
        for i in 0..4 {
            assert!((ku[i] + m1 * a[i] - b[i]).abs() < 1e-12);
        }
        assert!((dot(&a, &u1) + 1.5).abs() < 1e-12);
    }

    #[test]
    fn bordered_handles_singular_hessian() {
        // K singular, bordered system regular: falls back to the dense LU.
        let k = tridiagonal(&[1.0, 0.0, 2.0], 0.0);
        let a = vec![0.0, 1.0, 0.0];
        let sys = Bordered::new(&k, a).unwrap();
        assert!(matches!(sys, Bordered::Dense(_)));
        let (u, mu) = sys.solve(&[1.0, 2.0, 3.0], 4.0).unwrap();
        assert!((u[0] - 1.0).abs() < 1e-14 && (u[1] - 4.0).abs() < 1e-14);
        assert!((u[2] - 1.5).abs() < 1e-14 && (mu - 2.0).abs() < 1e-14);
    }
}

//! The discrete braid problem: energy and height as sums over quadrature points, with
//! exact gradients and banded Hessians from num-dual.
//!
//! At each Gauss point the integrand is a function of the five local inputs
//! $(\theta, \theta_{,v}, \theta_{,vv}, \varphi, \varphi_{,v})$ (three with φ ≡ 0). num-dual
//! differentiates it to second order; the local gradient and Hessian are then chained
//! through the B-spline basis, $\partial(\cdot)/\partial c_k = \sum_a g_a N_k^{(a)}$, and
//! summed into the banded global matrix.
//!
//! Scaled energy: $\tilde E = \frac{1}{\sin\theta_0}\int_0^{H_0} W(u - u_0)\,dv$ (Eq. 29 without
//! the load term), height $h = \int_0^{H_0} z_{,v}\,dv$.

use crate::discretization::Discretization;
use crate::energy::{quadratic_parts, EnergyDensity, Stiffness};
use crate::geometry::Reference;
use crate::linalg::SymBanded;
use crate::solver::problem::{ConstrainedProblem, Derivatives};
use crate::strains::Local;
use nalgebra::SVector;
use num_dual::{hessian, Dual2SVec64, DualNum};

/// The discretized mechanics of one braided mesh in scaled units.
#[derive(Clone, Debug)]
pub struct BraidProblem<W> {
    pub reference: Reference,
    pub stiffness: Stiffness,
    pub u0: [f64; 3],
    pub density: W,
    pub disc: Discretization,
    /// Bounds on θ [rad].
    pub theta_bounds: (f64, f64),
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// Field values at one point: θ, θ_v, θ_vv, φ, φ_v.
pub type Fields = [f64; 5];

impl<W: EnergyDensity> BraidProblem<W> {
    /// Assemble a problem; `theta_bounds` are applied to every θ coefficient.
    pub fn new(
        reference: Reference,
        stiffness: Stiffness,
        density: W,
        disc: Discretization,
        theta_bounds: (f64, f64),
    ) -> Self {
        let is_theta = disc.is_theta_dof();
        let lower = is_theta
            .iter()
            .map(|&t| if t { theta_bounds.0 } else { f64::NEG_INFINITY })
            .collect();
        let upper = is_theta
            .iter()
            .map(|&t| if t { theta_bounds.1 } else { f64::INFINITY })
            .collect();
        BraidProblem {
            u0: reference.reference_strains(),
            reference,
            stiffness,
            density,
            disc,
            theta_bounds,
            lower,
            upper,
        }
    }

    /// Whether φ is a field of the problem.
    pub fn has_phi(&self) -> bool {
        self.disc.phi.is_some()
    }

    /// Energy integrand $W(u - u_0)/\sin\theta_0$ at a point, generic over dual numbers.
    pub fn energy_integrand<D: DualNum<f64> + Copy>(&self, x: &Local<D>) -> Option<D> {
        let u = self.reference.strains(x)?;
        let du = [u[0] - self.u0[0], u[1] - self.u0[1], u[2] - self.u0[2]];
        Some(self.density.density(du, &self.stiffness) / self.reference.sin0)
    }

    /// Field values at every quadrature point.
    pub fn fields_at_quadrature(&self, x: &[f64]) -> Vec<Fields> {
        let tc = self.disc.theta_coefficients(x);
        let pc = self.disc.phi.as_ref().map(|p| p.coefficients(x));
        self.disc
            .quad
            .iter()
            .map(|q| local_fields(&q.basis, &tc, pc.as_deref()))
            .collect()
    }

    /// An evaluator of the fields of state `x` at arbitrary `v` (coefficients computed once).
    pub fn evaluator(&self, x: &[f64]) -> FieldEvaluator<'_> {
        FieldEvaluator {
            basis: &self.disc.basis,
            theta: self.disc.theta_coefficients(x),
            phi: self.disc.phi.as_ref().map(|p| p.coefficients(x)),
        }
    }

    /// Field values at an arbitrary height coordinate `v`.
    pub fn fields_at(&self, x: &[f64], v: f64) -> Fields {
        let tc = self.disc.theta_coefficients(x);
        let pc = self.disc.phi.as_ref().map(|p| p.coefficients(x));
        local_fields(&self.disc.basis.eval(v), &tc, pc.as_deref())
    }

    /// Scaled energy and height; `None` if the state is not embeddable anywhere.
    pub fn energy_and_height(&self, x: &[f64]) -> Option<(f64, f64)> {
        let mut e = 0.0;
        let mut h = 0.0;
        for (q, f) in self.disc.quad.iter().zip(self.fields_at_quadrature(x)) {
            let l = to_local(&f);
            e += q.weight * self.energy_integrand(&l)?;
            h += q.weight * self.reference.z_v(l.theta, l.theta_v)?;
        }
        Some((e, h))
    }

    /// Scaled quadratic energy parts (bend 1, bend 2, twist) $\frac{1}{\sin\theta_0}\int \tfrac12 b_i\Delta u_i^2$.
    pub fn energy_parts(&self, x: &[f64]) -> Option<[f64; 3]> {
        let mut parts = [0.0; 3];
        for (q, f) in self.disc.quad.iter().zip(self.fields_at_quadrature(x)) {
            let u = self.reference.strains(&to_local(&f))?;
            let du = [u[0] - self.u0[0], u[1] - self.u0[1], u[2] - self.u0[2]];
            let p = quadratic_parts(du, &self.stiffness);
            for i in 0..3 {
                parts[i] += q.weight * p[i] / self.reference.sin0;
            }
        }
        Some(parts)
    }

    /// Local value, gradient and Hessian of the energy integrand in the local inputs
    /// (3 inputs with φ ≡ 0, else 5), padded to 5.
    pub fn local_energy_hessian(&self, f: &Fields) -> Option<(f64, [f64; 5], [[f64; 5]; 5])> {
        let mut g5 = [0.0; 5];
        let mut h5 = [[0.0; 5]; 5];
        if self.has_phi() {
            let x = SVector::<f64, 5>::from(*f);
            let (v, g, h) = hessian(
                |y: SVector<Dual2SVec64<5>, 5>| {
                    self.energy_integrand(&Local {
                        theta: y[0],
                        theta_v: y[1],
                        theta_vv: y[2],
                        phi: y[3],
                        phi_v: y[4],
                    })
                },
                &x,
            )?;
            for a in 0..5 {
                g5[a] = g[a];
                for b in 0..5 {
                    h5[a][b] = h[(a, b)];
                }
            }
            Some((v, g5, h5))
        } else {
            let x = SVector::<f64, 3>::new(f[0], f[1], f[2]);
            let (v, g, h) = hessian(
                |y: SVector<Dual2SVec64<3>, 3>| {
                    let zero = Dual2SVec64::<3>::from_re(0.0);
                    self.energy_integrand(&Local {
                        theta: y[0],
                        theta_v: y[1],
                        theta_vv: y[2],
                        phi: zero,
                        phi_v: zero,
                    })
                },
                &x,
            )?;
            for a in 0..3 {
                g5[a] = g[a];
                for b in 0..3 {
                    h5[a][b] = h[(a, b)];
                }
            }
            Some((v, g5, h5))
        }
    }

    /// Local value, gradient and Hessian of $z_{,v}(\theta, \theta_{,v})$.
    pub fn local_height_hessian(&self, f: &Fields) -> Option<(f64, [f64; 2], [[f64; 2]; 2])> {
        let x = SVector::<f64, 2>::new(f[0], f[1]);
        let (v, g, h) = hessian(
            |y: SVector<Dual2SVec64<2>, 2>| self.reference.z_v(y[0], y[1]),
            &x,
        )?;
        Some((
            v,
            [g[0], g[1]],
            [[h[(0, 0)], h[(0, 1)]], [h[(1, 0)], h[(1, 1)]]],
        ))
    }

    /// Energy, height, their gradients and the banded Hessian of $E - \nu h$.
    pub fn assemble(&self, x: &[f64], nu: f64) -> Option<Derivatives> {
        let n = self.disc.ndof;
        let mut grad_e = vec![0.0; n];
        let mut grad_h = vec![0.0; n];
        let mut hess = SymBanded::zeros(n, self.disc.bandwidth);
        let mut e = 0.0;
        let mut hgt = 0.0;
        let nin = if self.has_phi() { 5 } else { 3 };
        for (q, f) in self.disc.quad.iter().zip(self.fields_at_quadrature(x)) {
            let (ve, ge, he) = self.local_energy_hessian(&f)?;
            let (vh, gh, hh) = self.local_height_hessian(&f)?;
            e += q.weight * ve;
            hgt += q.weight * vh;
            // Jacobian of the local inputs with respect to the 8 local coefficients.
            let dofs = self.disc.local_dofs(&q.basis);
            let d = &q.basis.d;
            let mut jac = [[0.0f64; 8]; 5];
            for k in 0..4 {
                for a in 0..3 {
                    jac[a][k] = d[a][k];
                }
                jac[3][4 + k] = d[0][k];
                jac[4][4 + k] = d[1][k];
            }
            // Local Hessian of the Lagrangian integrand in the inputs.
            let mut hl = he;
            for a in 0..2 {
                for b in 0..2 {
                    hl[a][b] -= nu * hh[a][b];
                }
            }
            let w = q.weight;
            for (al, da) in dofs.iter().enumerate() {
                let Some(i) = *da else { continue };
                let mut gsum = 0.0;
                for a in 0..nin {
                    gsum += ge[a] * jac[a][al];
                }
                grad_e[i] += w * gsum;
                if al < 4 {
                    grad_h[i] += w * (gh[0] * jac[0][al] + gh[1] * jac[1][al]);
                }
                // t_a = sum_b hl[a][b] jac[b][al]
                let mut t = [0.0; 5];
                for a in 0..nin {
                    for b in 0..nin {
                        t[a] += hl[a][b] * jac[b][al];
                    }
                }
                for (be, db) in dofs.iter().enumerate().take(al + 1) {
                    let Some(j) = *db else { continue };
                    let mut s = 0.0;
                    for a in 0..nin {
                        s += jac[a][be] * t[a];
                    }
                    if s != 0.0 {
                        if i == j && al != be {
                            // two local slots of one unknown (periodic with few coefficients)
                            hess.add(i, j, 2.0 * w * s);
                        } else {
                            hess.add(i, j, w * s);
                        }
                    }
                }
            }
        }
        Some(Derivatives {
            f: e,
            c: hgt,
            grad_f: grad_e,
            grad_c: grad_h,
            hess,
        })
    }
}

/// Evaluates θ, θ_v, θ_vv, φ, φ_v of one state at any v (see [`BraidProblem::evaluator`]).
pub struct FieldEvaluator<'a> {
    basis: &'a crate::bspline::Basis,
    theta: Vec<f64>,
    phi: Option<Vec<f64>>,
}

impl FieldEvaluator<'_> {
    /// Field values at `v`.
    pub fn at(&self, v: f64) -> Fields {
        local_fields(&self.basis.eval(v), &self.theta, self.phi.as_deref())
    }
}

/// θ, θ_v, θ_vv, φ, φ_v from the coefficients at one local basis.
fn local_fields(b: &crate::bspline::LocalBasis, tc: &[f64], pc: Option<&[f64]>) -> Fields {
    let mut f = [0.0; 5];
    for k in 0..4 {
        let i = b.index[k];
        for a in 0..3 {
            f[a] += tc[i] * b.d[a][k];
        }
        if let Some(pc) = pc {
            f[3] += pc[i] * b.d[0][k];
            f[4] += pc[i] * b.d[1][k];
        }
    }
    f
}

fn to_local(f: &Fields) -> Local<f64> {
    Local {
        theta: f[0],
        theta_v: f[1],
        theta_vv: f[2],
        phi: f[3],
        phi_v: f[4],
    }
}

impl<W: EnergyDensity> ConstrainedProblem for BraidProblem<W> {
    fn dim(&self) -> usize {
        self.disc.ndof
    }
    fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }
    fn eval(&self, x: &[f64]) -> Option<(f64, f64)> {
        self.energy_and_height(x)
    }
    fn derivatives(&self, x: &[f64], nu: f64) -> Option<Derivatives> {
        self.assemble(x, nu)
    }
}

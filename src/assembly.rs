//! The discrete braid problem: energy and height as sums over quadrature points, with
//! exact gradients and banded Hessians from num-dual.
//!
//! At each Gauss point the integrand is a function of the five local inputs
//! $(\theta, \theta_{,v}, \theta_{,vv}, \varphi, \varphi_{,v})$ (three with φ ≡ 0). num-dual
//! differentiates it to second order; the local gradient and Hessian are then chained
//! through the B-spline basis, $\partial(\cdot)/\partial c_k = \sum_a g_a N_k^{(a)}$
//! ([`crate::discretization::chain`]), and summed into the banded global matrix.
//!
//! Scaled energy: $\tilde E = \frac{1}{\sin\theta_0}\int_0^{H_0} W(u - u_0)\\,dv$ (Eq. 29 without
//! the load term), height $h = \int_0^{H_0} z_{,v}\\,dv$.

use crate::discretization::Discretization;
use crate::model::energy::{EnergyDensity, Stiffness};
use crate::model::geometry::Reference;
use crate::model::strains::Local;
use crate::solver::linalg::SymBanded;
use crate::solver::problem::{ConstrainedProblem, Derivatives, Parts};
use nalgebra::{Const, SMatrix, SVector, U1};
use num_dual::{hessian, Derivative, Dual2SVec64, DualNum};

/// The discretized mechanics of one braided mesh in scaled units.
#[derive(Clone, Debug)]
pub struct BraidProblem<W> {
    /// Reference geometry (R0, θ0, H0, …).
    pub reference: Reference,
    /// Rod stiffnesses (scaled).
    pub stiffness: Stiffness,
    /// Rod strains of the reference state.
    pub u0: [f64; 3],
    /// Energy density W.
    pub density: W,
    /// Discretization of θ and φ.
    pub disc: Discretization,
    /// Bounds on θ (rad).
    pub theta_bounds: (f64, f64),
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// A three-input second-order dual number embedded in five inputs (the first three).
fn lift(d: &Dual2SVec64<3>) -> Dual2SVec64<5> {
    let g = d.v1.unwrap_generic(U1, Const::<3>);
    let h = d.v2.unwrap_generic(Const::<3>, Const::<3>);
    let mut g5 = SMatrix::<f64, 1, 5>::zeros();
    let mut h5 = SMatrix::<f64, 5, 5>::zeros();
    for a in 0..3 {
        g5[(0, a)] = g[(0, a)];
        for b in 0..3 {
            h5[(a, b)] = h[(a, b)];
        }
    }
    Dual2SVec64::new(d.re, Derivative::some(g5), Derivative::some(h5))
}

/// Value, gradient and Hessian of a second-order dual number in `N` inputs, padded to 5.
fn extract<const N: usize>(w: Dual2SVec64<N>) -> (f64, [f64; 5], [[f64; 5]; 5]) {
    let g = w.v1.unwrap_generic(U1, Const::<N>);
    let h = w.v2.unwrap_generic(Const::<N>, Const::<N>);
    let mut g5 = [0.0; 5];
    let mut h5 = [[0.0; 5]; 5];
    for a in 0..N {
        g5[a] = g[(0, a)];
        for b in 0..N {
            h5[a][b] = h[(a, b)];
        }
    }
    (w.re, g5, h5)
}

/// Field values at one point: θ, θ_v, θ_vv, φ, φ_v.
pub type Fields = [f64; 5];

impl<W: EnergyDensity> BraidProblem<W> {
    /// Assemble a problem; `theta_bounds` = (θmin, θmax) in rad are applied to every θ
    /// coefficient. Errors name the bound that is not admissible: the bounds must satisfy
    /// $0 < \theta_\mathrm{min} \le \theta_0 \le \theta_\mathrm{max} < \pi/2$, so that the
    /// reference state is feasible.
    pub fn new(
        reference: Reference,
        stiffness: Stiffness,
        density: W,
        disc: Discretization,
        theta_bounds: (f64, f64),
    ) -> crate::Result<Self> {
        let (tmin, tmax) = theta_bounds;
        let t0 = reference.theta0;
        if !(tmin.is_finite() && tmin > 0.0 && tmin <= t0) {
            return Err(crate::Error::field(
                "mesh.theta_min_deg",
                format!(
                    "must be in (0, braid_angle_deg = {}] degrees, got {}",
                    t0.to_degrees(),
                    tmin.to_degrees()
                ),
            ));
        }
        if !(tmax.is_finite() && tmax >= t0 && tmax < std::f64::consts::FRAC_PI_2) {
            return Err(crate::Error::field(
                "mesh.theta_max_deg",
                format!(
                    "must be in [braid_angle_deg = {}, 90) degrees, got {}",
                    t0.to_degrees(),
                    tmax.to_degrees()
                ),
            ));
        }
        let is_theta = disc.is_theta_dof();
        let lower = is_theta
            .iter()
            .map(|&t| if t { theta_bounds.0 } else { f64::NEG_INFINITY })
            .collect();
        let upper = is_theta
            .iter()
            .map(|&t| if t { theta_bounds.1 } else { f64::INFINITY })
            .collect();
        Ok(BraidProblem {
            u0: reference.reference_strains(),
            reference,
            stiffness,
            density,
            disc,
            theta_bounds,
            lower,
            upper,
        })
    }

    /// Whether φ is a field of the problem.
    pub fn has_phi(&self) -> bool {
        self.disc.phi.is_some()
    }

    /// Energy integrand $W(u - u_0)/\sin\theta_0$ at a point, generic over dual numbers.
    pub fn energy_integrand<D: DualNum<f64> + Copy>(&self, x: &Local<D>) -> Option<D> {
        let u = self.reference.strains(x)?;
        Some(self.energy_of_strains(u))
    }

    /// $W(u - u_0)/\sin\theta_0$ for given rod strains $u$.
    pub fn energy_of_strains<D: DualNum<f64> + Copy>(&self, u: [D; 3]) -> D {
        let du = [u[0] - self.u0[0], u[1] - self.u0[1], u[2] - self.u0[2]];
        self.density.density(du, &self.stiffness) / self.reference.sin0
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

    /// Scaled energy parts of the density, $\frac{1}{\sin\theta_0}\int W_j\\,dv$ for the
    /// parts $W_j$ of [`EnergyDensity::parts`] (by default bend 1, bend 2, twist), in the
    /// order of [`EnergyDensity::part_names`]; they sum to the energy.
    pub fn energy_parts(&self, x: &[f64]) -> Option<Vec<f64>> {
        let mut parts = vec![0.0; self.density.part_names().len()];
        for (q, f) in self.disc.quad.iter().zip(self.fields_at_quadrature(x)) {
            let u = self.reference.strains(&to_local(&f))?;
            let du = [u[0] - self.u0[0], u[1] - self.u0[1], u[2] - self.u0[2]];
            let p = self.density.parts(du, &self.stiffness);
            for (acc, pi) in parts.iter_mut().zip(p) {
                *acc += q.weight * pi / self.reference.sin0;
            }
        }
        Some(parts)
    }

    /// Local value, gradient and Hessian of the energy integrand in the local inputs
    /// (3 inputs with φ ≡ 0, else 5), padded to 5.
    ///
    /// The Darboux strains $y$ depend on $(\theta, \theta_{,v}, \theta_{,vv})$ only, so they are
    /// differentiated in those three inputs; with φ free they are then embedded in five
    /// inputs for the rotation by φ (Eq. 19) and the density. Exact, like differentiating
    /// [`Self::energy_integrand`] in all five inputs, at about half the cost.
    pub fn local_energy_hessian(&self, f: &Fields) -> Option<(f64, [f64; 5], [[f64; 5]; 5])> {
        Some(self.local_hessians(f)?.0)
    }

    /// [`Self::local_energy_hessian`] and [`Self::local_height_hessian`] from one evaluation
    /// ($z_{,v}$ is part of the strains).
    #[allow(clippy::type_complexity)]
    pub fn local_hessians(
        &self,
        f: &Fields,
    ) -> Option<(
        (f64, [f64; 5], [[f64; 5]; 5]),
        (f64, [f64; 2], [[f64; 2]; 2]),
    )> {
        let t: [Dual2SVec64<3>; 3] =
            std::array::from_fn(|a| Dual2SVec64::from_re(f[a]).derivative(a));
        let zv = self.reference.z_v(t[0], t[1])?;
        let y = self.reference.darboux_strains_at(t[0], t[1], t[2], zv);
        let energy = if self.has_phi() {
            let y5 = [lift(&y[0]), lift(&y[1]), lift(&y[2])];
            let phi = Dual2SVec64::<5>::from_re(f[3]).derivative(3);
            let phi_v = Dual2SVec64::<5>::from_re(f[4]).derivative(4);
            let u = self.reference.rotate_strains(y5, phi, phi_v);
            extract(self.energy_of_strains(u))
        } else {
            // φ ≡ 0: the rod strains are the Darboux strains (Eq. 19 with φ = 0).
            extract(self.energy_of_strains(y))
        };
        let (vh, gh, hh) = extract(zv);
        Some((
            energy,
            (
                vh,
                [gh[0], gh[1]],
                [[hh[0][0], hh[0][1]], [hh[1][0], hh[1][1]]],
            ),
        ))
    }

    /// Local value, gradient and Hessian of the energy integrand by differentiating
    /// [`Self::energy_integrand`] in all its inputs at once (the reference for
    /// [`Self::local_energy_hessian`]).
    pub fn local_energy_hessian_direct(
        &self,
        f: &Fields,
    ) -> Option<(f64, [f64; 5], [[f64; 5]; 5])> {
        let x = SVector::<f64, 5>::from(*f);
        let nin = if self.has_phi() { 5 } else { 3 };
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
        let mut g5 = [0.0; 5];
        let mut h5 = [[0.0; 5]; 5];
        for a in 0..nin {
            g5[a] = g[a];
            for b in 0..nin {
                h5[a][b] = h[(a, b)];
            }
        }
        Some((v, g5, h5))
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
        Some(self.assemble_parts(x)?.combine(nu))
    }

    /// Energy and height with their gradients and banded Hessians, separately.
    pub fn assemble_parts(&self, x: &[f64]) -> Option<Parts> {
        let n = self.disc.ndof;
        let mut grad_e = vec![0.0; n];
        let mut grad_h = vec![0.0; n];
        let mut hess_e = SymBanded::zeros(n, self.disc.bandwidth);
        let mut hess_h = SymBanded::zeros(n, self.disc.bandwidth);
        let mut e = 0.0;
        let mut hgt = 0.0;
        let phi = self.has_phi();
        for (q, f) in self.disc.quad.iter().zip(self.fields_at_quadrature(x)) {
            let ((ve, ge, he), (vh, gh, hh)) = self.local_hessians(&f)?;
            let w = q.weight;
            e += w * ve;
            hgt += w * vh;
            // Chain through the basis (discretization::chain).
            let chain = self.disc.chain(q);
            if phi {
                chain.add_gradient::<5>(w, &ge, &mut grad_e);
                chain.add_hessian::<5>(w, &he, &mut hess_e);
            } else {
                chain.add_gradient::<3>(w, &ge, &mut grad_e);
                chain.add_hessian::<3>(w, &he, &mut hess_e);
            }
            let gh5 = [gh[0], gh[1], 0.0, 0.0, 0.0];
            let mut hh5 = [[0.0; 5]; 5];
            hh5[0][0] = hh[0][0];
            hh5[0][1] = hh[0][1];
            hh5[1][0] = hh[1][0];
            hh5[1][1] = hh[1][1];
            chain.add_gradient::<2>(w, &gh5, &mut grad_h);
            chain.add_hessian::<2>(w, &hh5, &mut hess_h);
        }
        Some(Parts {
            f: e,
            c: hgt,
            grad_f: grad_e,
            grad_c: grad_h,
            hess_f: hess_e,
            hess_c: hess_h,
        })
    }
}

/// Evaluates θ, θ_v, θ_vv, φ, φ_v of one state at any v (see [`BraidProblem::evaluator`]).
pub struct FieldEvaluator<'a> {
    basis: &'a crate::discretization::bspline::Basis,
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
fn local_fields(
    b: &crate::discretization::bspline::LocalBasis,
    tc: &[f64],
    pc: Option<&[f64]>,
) -> Fields {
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

/// The field values of a point as the strains' [`Local`] inputs.
pub fn to_local(f: &Fields) -> Local<f64> {
    Local {
        theta: f[0],
        theta_v: f[1],
        theta_vv: f[2],
        phi: f[3],
        phi_v: f[4],
    }
}

/// The braid problem as the solver sees it: $f = \tilde E$, $c = h$, bounds on θ. It
/// keeps no memo; wrap it in [`crate::solver::Memo`] for repeated solves.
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
    fn parts(&self, x: &[f64]) -> Option<Parts> {
        self.assemble_parts(x)
    }
}

//! Exact sensitivities of the force of a solved displacement-controlled level to the
//! scaled problem data: $\partial\tilde F/\partial q$ for the free height
//! $q = \tilde H_0 = H_0/R_0$, the prescribed shortening $q = \tilde\delta = \delta/R_0$, a
//! scaled stiffness $q = b_i$ and a scaled parameter $q = c_j$ of the density.
//!
//! At a solved level the KKT conditions on the free unknowns are
//! $\nabla_x L(x, q) = \nabla E - \lambda\nabla h = 0$, $h(x, q) = h_\star(q) = \tilde H_0 -
//! \tilde\delta$ ([`crate::path::sensitivity`]). With the active bounds frozen (the frozen
//! set of the tangent in δ; the θ bounds do not depend on these data, so frozen
//! coefficients stay where they are) differentiating in $q$ gives the bordered system
//! $$\begin{bmatrix} H_L & a\\\\ a^\top & 0\end{bmatrix}
//!   \begin{bmatrix} x_{,q} \\\\ -\lambda_{,q}\end{bmatrix} =
//!   -\begin{bmatrix} \partial_q\nabla_x L \\\\ \partial_q h - \partial_q h_\star\end{bmatrix},$$
//! the same matrix as the tangent in δ (one factorization serves every datum), and
//! $\partial\tilde F/\partial q = -\lambda_{,q}$.
//!
//! The right-hand sides are exact, from num-dual through the same generic integrands as
//! the assembly:
//! - $\tilde H_0$: the open and periodic bases are uniform on $[0, \tilde H_0]$, so at fixed
//!   coefficients a longer mesh is the affine image of a shorter one: with $s = 1 + \varepsilon$
//!   the quadrature weights scale by $s$, θ_v and φ_v by $1/s$, θ_vv by $1/s^2$ (and the
//!   basis derivatives in the chain rule alike). A [`HyperDual64`] with $\varepsilon_1$ along
//!   a local input and $\varepsilon_2 = \varepsilon$ gives $\partial_\varepsilon$ of the local
//!   gradient; dividing by $\tilde H_0$ gives the derivative in $\tilde H_0$.
//!   $\partial h_\star/\partial\tilde H_0 = 1$.
//! - $\tilde\delta$: $\partial_q\nabla_x L = 0$, $\partial_q h = 0$, $\partial h_\star/\partial\tilde\delta = -1$
//!   (so $\partial\tilde F/\partial\tilde\delta$ is the tangent stiffness).
//! - $b_i$, $c_j$: $\partial_q\nabla_x E = \nabla_x\frac{1}{\sin\theta_0}\int \partial W/\partial q\\,dv$
//!   with $\partial W/\partial q$ from [`EnergyDensity::stiffness_derivative`] and
//!   [`EnergyDensity::parameter_derivative`], differentiated in the local inputs by
//!   [`Dual64`]; the height does not depend on them.
//!
//! Only for a uniform discretization (`lock_front = "coefficient_bounds"`): a fitted one has
//! its fronts as further unknowns, which this system does not include.

use crate::assembly::BraidProblem;
use crate::error::{Error, Result};
use crate::model::energy::EnergyDensity;
use crate::model::strains::Local;
use crate::path::sensitivity::{first_order, inadmissible, singular};
use crate::solver::problem::ConstrainedProblem;
use num_dual::{Dual64, HyperDual64};

/// A scaled datum of the braid problem that a design parameter moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Datum {
    /// The scaled free height $\tilde H_0 = H_0/R_0$ (the length of the discretization).
    Height,
    /// The prescribed scaled shortening $\tilde\delta = \delta/R_0$ of the level.
    Displacement,
    /// The scaled stiffness $b_i = B_i/B_\mathrm{ref}$ ($i$ = 0, 1, 2: bending about
    /// $d_1$, $d_2$, twist).
    Stiffness(usize),
    /// The density's own scaled parameter $c_j$ ([`EnergyDensity::parameter_derivative`]).
    Density(usize),
}

/// The powers of $1/s$ by which the local inputs $(\theta, \theta_{,v}, \theta_{,vv},
/// \varphi, \varphi_{,v})$ scale when the mesh is stretched by $s$ at fixed coefficients.
const LENGTH_POWERS: [f64; 5] = [0.0, 1.0, 2.0, 0.0, 1.0];

fn local_of<D: Copy>(y: &[D; 5]) -> Local<D> {
    Local {
        theta: y[0],
        theta_v: y[1],
        theta_vv: y[2],
        phi: y[3],
        phi_v: y[4],
    }
}

/// $\partial\tilde F/\partial q$ for each datum of `data` at the solved level `x` with
/// height multiplier `lambda` (= −F̃) of `p`, in scaled units (see the module
/// documentation).
///
/// Errors: a fitted discretization, a pressure load, a density that does not give a
/// needed derivative, a state that is not embeddable, or a singular bordered system.
pub fn force_sensitivities<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
    data: &[Datum],
) -> Result<Vec<f64>> {
    if p.disc.fronts.is_some() {
        return Err(Error::Inadmissible(
            "parameter sensitivities: the discretization has fitted lock fronts (use lock_front = \"coefficient_bounds\")".into(),
        ));
    }
    if p.pressure.is_some() {
        return Err(Error::Inadmissible(
            "parameter sensitivities: not available under a pressure load".into(),
        ));
    }
    let fo = first_order(p, x, lambda, None)?;
    let fields = p.fields_at_quadrature(x);
    let n = p.dim();
    let mut out = Vec::with_capacity(data.len());
    for &d in data {
        let (r, s) = match d {
            Datum::Displacement => (vec![0.0; n], 1.0),
            Datum::Height => height_rhs(p, &fields, lambda)?,
            Datum::Stiffness(i) => (
                energy_rhs(p, &fields, |du, k| p.density.stiffness_derivative(i, du, k))?,
                0.0,
            ),
            Datum::Density(j) => (
                energy_rhs(p, &fields, |du, k| p.density.parameter_derivative(j, du, k))?,
                0.0,
            ),
        };
        // [H_L a; aᵀ 0][x_q; −λ_q] = −[∂q∇L; ∂q h − ∂q h⋆]
        let b: Vec<f64> = fo.keep.iter().map(|&i| -r[i]).collect();
        let (_, mu) = fo
            .sys
            .solve(&b, -s)
            .ok_or_else(|| singular("the bordered KKT system"))?;
        out.push(mu);
    }
    Ok(out)
}

/// $\partial_{\tilde H_0}\nabla_x L$ and $\partial_{\tilde H_0}h - \partial_{\tilde H_0}h_\star$.
fn height_rhs<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    lambda: f64,
) -> Result<(Vec<f64>, f64)> {
    let n = p.dim();
    let nin = if p.has_phi() { 5 } else { 3 };
    let h0 = p.disc.basis.length();
    let mut r = vec![0.0; n];
    let mut dh = 0.0;
    for (q, f) in p.disc.quad.iter().zip(fields) {
        let chain = p.disc.chain(q);
        let mut local = [0.0; 5];
        for a in 0..nin {
            // l_b / s^k_b + ε₁ e_a with s = 1 + ε₂
            let y: [HyperDual64; 5] = std::array::from_fn(|b| {
                if b < nin {
                    HyperDual64::new(
                        f[b],
                        if a == b { 1.0 } else { 0.0 },
                        -LENGTH_POWERS[b] * f[b],
                        0.0,
                    )
                } else {
                    HyperDual64::from_re(0.0)
                }
            });
            let l = local_of(&y);
            let e = p.energy_integrand(&l).ok_or_else(inadmissible)?;
            let z = p.reference.z_v(y[0], y[1]).ok_or_else(inadmissible)?;
            let lag = e - z * lambda;
            // d/dε [s · s^(−k_a) · ∂L/∂l_a(l/s^k)] at ε = 0
            local[a] = (1.0 - LENGTH_POWERS[a]) * lag.eps1 + lag.eps1eps2;
            if a == 0 {
                // d/dε [s · z_v(l/s^k)]
                dh += q.weight * (z.re + z.eps2);
            }
        }
        chain.add_gradient::<5>(q.weight / h0, &local, &mut r);
    }
    Ok((r, dh / h0 - 1.0))
}

/// $\nabla_x \frac{1}{\sin\theta_0}\int w(\Delta u)\\,dv$ for a derivative `w` of the density.
fn energy_rhs<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    w: impl Fn([Dual64; 3], &crate::model::energy::Stiffness) -> Option<Dual64>,
) -> Result<Vec<f64>> {
    let n = p.dim();
    let nin = if p.has_phi() { 5 } else { 3 };
    let mut r = vec![0.0; n];
    let missing = || {
        Error::Inadmissible(format!(
            "parameter sensitivities: the density {} does not give the derivative needed",
            p.density.name()
        ))
    };
    for (q, f) in p.disc.quad.iter().zip(fields) {
        let chain = p.disc.chain(q);
        let mut local = [0.0; 5];
        for (a, g) in local.iter_mut().enumerate().take(nin) {
            let y: [Dual64; 5] = std::array::from_fn(|b| {
                let d = Dual64::from_re(if b < nin { f[b] } else { 0.0 });
                if a == b {
                    d.derivative()
                } else {
                    d
                }
            });
            let u = p.reference.strains(&local_of(&y)).ok_or_else(inadmissible)?;
            let du = [u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]];
            let v = w(du, &p.stiffness).ok_or_else(missing)? / p.reference.sin0;
            *g = v.eps;
        }
        chain.add_gradient::<5>(q.weight, &local, &mut r);
    }
    Ok(r)
}

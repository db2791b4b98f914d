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
//! With fitted lock fronts ([`crate::path::fronts`]) the front positions $f$ (two, or one at
//! a point contact) are further unknowns of the level, fixed by $\partial L/\partial f = 0$
//! ([`BraidProblem::front_gradient`]). The system then has the rows and columns of $f$:
//! $$\begin{bmatrix} H_L & L_{xf} & a\\\\ L_{fx} & L_{ff} & a_f\\\\ a^\top & a_f^\top & 0\end{bmatrix}
//!   \begin{bmatrix} x_{,q} \\\\ f_{,q} \\\\ -\lambda_{,q}\end{bmatrix} =
//!   -\begin{bmatrix} \partial_q\nabla_x L \\\\ \partial_q L_f \\\\ \partial_q h - \partial_q h_\star\end{bmatrix},$$
//! factored densely with partial pivoting. A front moves the patches on either side: at
//! fixed coefficients patch $r$ of width $w_r$ is stretched by $s_r = 1 + \varepsilon_r$ (as
//! for $\tilde H_0$ above, patch by patch), $\partial/\partial v_a = \partial_{\varepsilon_0}/w_0 -
//! \partial_{\varepsilon_1}/w_1$, $\partial/\partial v_b = \partial_{\varepsilon_1}/w_1 -
//! \partial_{\varepsilon_2}/w_2$ (a point contact: $\partial_{\varepsilon_0}/w_0 - \partial_{\varepsilon_2}/w_2$);
//! the second derivatives in $\varepsilon_r$ come from [`Dual2_64`] (no cross terms: each
//! quadrature point lies in one patch). $\tilde H_0$ at fixed fronts stretches the last
//! patch alone.

use crate::assembly::{local_fields, strain_energy, BraidProblem};
use crate::error::{Error, Result};
use crate::model::energy::{EnergyDensity, Stiffness};
use crate::model::geometry::Reference;
use crate::model::strains::Local;
use crate::path::sensitivity::{first_order, inadmissible, singular};
use crate::solver::active_set;
use crate::solver::problem::ConstrainedProblem;
use nalgebra::{DMatrix, DVector};
use num_dual::{Dual2_64, Dual64, DualNum, HyperDual64};

/// A scaled datum of the braid problem that a design parameter moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Datum {
    /// The braid angle θ0 (rad): the reference geometry and strains, the θ coefficients
    /// fixed to θ0 by the ends, and the θ bounds moving at the given rates
    /// $d\theta_\mathrm{min}/d\theta_0$, $d\theta_\mathrm{max}/d\theta_0$ (−1 and 1 for the
    /// defaults 90° − θ0 and θ0, else 0), with the coefficients held on them.
    BraidAngle {
        /// $d\theta_\mathrm{min}/d\theta_0$.
        theta_min_rate: f64,
        /// $d\theta_\mathrm{max}/d\theta_0$.
        theta_max_rate: f64,
    },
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
    if p.pressure.is_some() {
        return Err(Error::Inadmissible(
            "parameter sensitivities: not available under a pressure load".into(),
        ));
    }
    let fo = first_order(p, x, lambda, None)?;
    let fields = p.fields_at_quadrature(x);
    if let Some(fronts) = p.disc.fronts {
        return fitted(p, x, lambda, fronts, &fo.frozen, &fo.keep, &fields, data);
    }
    let n = p.dim();
    let mut out = Vec::with_capacity(data.len());
    for &d in data {
        let (r, s) = match d {
            Datum::Displacement => (vec![0.0; n], 1.0),
            Datum::Height => height_rhs(p, &fields, lambda)?,
            Datum::BraidAngle {
                theta_min_rate,
                theta_max_rate,
            } => {
                let motion = coefficient_motion(p, x, &fo.frozen, theta_min_rate, theta_max_rate);
                let (r, dh, _) = braid_angle_rates(p, &fields, &motion, lambda, None)?;
                (r, dh)
            }
            Datum::Stiffness(i) => (
                energy_rhs(p, &fields, &|du, k| {
                    p.density.stiffness_derivative(i, du, k)
                })?,
                0.0,
            ),
            Datum::Density(j) => (
                energy_rhs(p, &fields, &|du, k| {
                    p.density.parameter_derivative(j, du, k)
                })?,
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
        let (local, dz) = stretch_gradient(p, f, nin, lambda)?;
        p.disc
            .chain(q)
            .add_gradient::<5>(q.weight / h0, &local, &mut r);
        dh += q.weight * dz;
    }
    Ok((r, dh / h0 - 1.0))
}

/// $\nabla_x \frac{1}{\sin\theta_0}\int w(\Delta u)\\,dv$ for a derivative `w` of the density.
fn energy_rhs<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    w: &impl Fn([Dual64; 3], &Stiffness) -> Option<Dual64>,
) -> Result<Vec<f64>> {
    let n = p.dim();
    let nin = if p.has_phi() { 5 } else { 3 };
    let mut r = vec![0.0; n];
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
            let u = p
                .reference
                .strains(&local_of(&y))
                .ok_or_else(inadmissible)?;
            let du = [u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]];
            let v = w(du, &p.stiffness).ok_or_else(|| missing(p))? / p.reference.sin0;
            *g = v.eps;
        }
        chain.add_gradient::<5>(q.weight, &local, &mut r);
    }
    Ok(r)
}

/// The patch (0, 1, 2) of a point at `v` of a fitted discretization with fronts `[a, b]`
/// (as [`BraidProblem::front_gradient`] assigns them).
fn patch_of(v: f64, [a, b]: [f64; 2]) -> usize {
    if v < a {
        0
    } else if v < b {
        1
    } else {
        2
    }
}

/// Per-patch derivatives in the stretch $\varepsilon_r$ of patch $r$ at fixed coefficients.
struct PatchDerivatives {
    /// $\partial_{\varepsilon_r}\nabla_x L$.
    grad: [Vec<f64>; 3],
    /// $\partial_{\varepsilon_r} h$.
    height: [f64; 3],
    /// $\partial^2_{\varepsilon_r} L$.
    second: [f64; 3],
}

fn patch_derivatives<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    lambda: f64,
    fronts: [f64; 2],
) -> Result<PatchDerivatives> {
    let n = p.dim();
    let nin = if p.has_phi() { 5 } else { 3 };
    let mut out = PatchDerivatives {
        grad: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        height: [0.0; 3],
        second: [0.0; 3],
    };
    for (q, f) in p.disc.quad.iter().zip(fields) {
        let r = patch_of(q.v, fronts);
        let (local, dz) = stretch_gradient(p, f, nin, lambda)?;
        p.disc
            .chain(q)
            .add_gradient::<5>(q.weight, &local, &mut out.grad[r]);
        out.height[r] += q.weight * dz;
        // d²/dε² [s L(l / s^k)] with s = 1 + ε
        let s = Dual2_64::from_re(1.0).derivative();
        let y: [Dual2_64; 5] = std::array::from_fn(|b| {
            if b < nin {
                s.powi(-(LENGTH_POWERS[b] as i32)) * f[b]
            } else {
                Dual2_64::from_re(0.0)
            }
        });
        let l = local_of(&y);
        let e = p.energy_integrand(&l).ok_or_else(inadmissible)?;
        let z = p.reference.z_v(y[0], y[1]).ok_or_else(inadmissible)?;
        out.second[r] += q.weight * (s * (e - z * lambda)).v2;
    }
    Ok(out)
}

/// The local $\partial_\varepsilon$ of the chain-rule gradient of $L$ and $\partial_\varepsilon$
/// of $s\,z_{,v}$ at one point under the stretch $s = 1 + \varepsilon$ (module documentation).
fn stretch_gradient<W: EnergyDensity>(
    p: &BraidProblem<W>,
    f: &[f64; 5],
    nin: usize,
    lambda: f64,
) -> Result<([f64; 5], f64)> {
    let mut local = [0.0; 5];
    let mut dz = 0.0;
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
            dz = z.re + z.eps2;
        }
    }
    Ok((local, dz))
}

/// $\partial_{\varepsilon_r}$ of $\frac{1}{\sin\theta_0}\int w(\Delta u)\,dv$ over each patch, for a
/// derivative `w` of the density (its front rows of the right-hand side).
fn energy_patch_rates<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    fronts: [f64; 2],
    w: &impl Fn([Dual64; 3], &Stiffness) -> Option<Dual64>,
) -> Result<[f64; 3]> {
    let nin = if p.has_phi() { 5 } else { 3 };
    let mut out = [0.0; 3];
    let s = Dual64::from_re(1.0).derivative();
    for (q, f) in p.disc.quad.iter().zip(fields) {
        let y: [Dual64; 5] = std::array::from_fn(|b| {
            if b < nin {
                s.powi(-(LENGTH_POWERS[b] as i32)) * f[b]
            } else {
                Dual64::from_re(0.0)
            }
        });
        let u = p
            .reference
            .strains(&local_of(&y))
            .ok_or_else(inadmissible)?;
        let du = [u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]];
        let v = w(du, &p.stiffness).ok_or_else(|| missing(p))? / p.reference.sin0;
        out[patch_of(q.v, fronts)] += q.weight * (s * v).eps;
    }
    Ok(out)
}

fn missing<W: EnergyDensity>(p: &BraidProblem<W>) -> Error {
    Error::Inadmissible(format!(
        "parameter sensitivities: the density {} does not give the derivative needed",
        p.density.name()
    ))
}

/// [`force_sensitivities`] on a fitted discretization: the fronts join the unknowns.
#[allow(clippy::too_many_arguments)]
fn fitted<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
    fronts: [f64; 2],
    frozen: &[bool],
    keep: &[usize],
    fields: &[[f64; 5]],
    data: &[Datum],
) -> Result<Vec<f64>> {
    let [a, b] = fronts;
    let h0 = p.disc.basis.length();
    let widths = [a, b - a, h0 - b];
    // d/dfront_i = Σ_r t[i][r] ∂/∂ε_r
    let t: Vec<[f64; 3]> = if a == b {
        vec![[1.0 / widths[0], 0.0, -1.0 / widths[2]]]
    } else {
        vec![
            [1.0 / widths[0], -1.0 / widths[1], 0.0],
            [0.0, 1.0 / widths[1], -1.0 / widths[2]],
        ]
    };
    let nf = t.len();
    let der = p
        .assemble_parts_at(x, None)
        .ok_or_else(inadmissible)?
        .combine(lambda);
    let pd = patch_derivatives(p, fields, lambda, fronts)?;
    let m = keep.len();
    let dim = m + nf + 1;
    let mut mat = DMatrix::<f64>::zeros(dim, dim);
    for (j, &kj) in keep.iter().enumerate() {
        for (i, &ki) in keep.iter().enumerate() {
            mat[(i, j)] = der.hess.get(ki, kj);
        }
        mat[(j, m + nf)] = der.grad_c[kj];
        mat[(m + nf, j)] = der.grad_c[kj];
        for (fi, ti) in t.iter().enumerate() {
            let lxf: f64 = (0..3).map(|r| ti[r] * pd.grad[r][kj]).sum();
            mat[(j, m + fi)] = lxf;
            mat[(m + fi, j)] = lxf;
        }
    }
    for (fi, ti) in t.iter().enumerate() {
        for (fj, tj) in t.iter().enumerate() {
            mat[(m + fi, m + fj)] = (0..3).map(|r| ti[r] * tj[r] * pd.second[r]).sum();
        }
        let af: f64 = (0..3).map(|r| ti[r] * pd.height[r]).sum();
        mat[(m + fi, m + nf)] = af;
        mat[(m + nf, m + fi)] = af;
    }
    let lu = mat.lu();
    let mut out = Vec::with_capacity(data.len());
    for &d in data {
        // (∂q∇L, ∂q L_f, ∂q h − ∂q h⋆)
        let (rx, rf, rh): (Vec<f64>, Vec<f64>, f64) = match d {
            Datum::Displacement => (vec![0.0; p.dim()], vec![0.0; nf], 1.0),
            Datum::BraidAngle {
                theta_min_rate,
                theta_max_rate,
            } => {
                let motion = coefficient_motion(p, x, frozen, theta_min_rate, theta_max_rate);
                let (rx, dh, rates) = braid_angle_rates(p, fields, &motion, lambda, Some(fronts))?;
                let rf = t
                    .iter()
                    .map(|ti| (0..3).map(|r| ti[r] * rates[r]).sum())
                    .collect();
                (rx, rf, dh)
            }
            Datum::Height => {
                // The last patch alone stretches: ∂/∂H̃0 = ∂/∂ε₂ / w₂.
                let w2 = widths[2];
                let rx = pd.grad[2].iter().map(|g| g / w2).collect();
                let rf = t.iter().map(|ti| ti[2] * pd.second[2] / w2).collect();
                (rx, rf, pd.height[2] / w2 - 1.0)
            }
            Datum::Stiffness(i) => {
                let w = |du: [Dual64; 3], k: &Stiffness| p.density.stiffness_derivative(i, du, k);
                let (rx, rf) = energy_rows(p, fields, fronts, &t, &w)?;
                (rx, rf, 0.0)
            }
            Datum::Density(j) => {
                let w = |du: [Dual64; 3], k: &Stiffness| p.density.parameter_derivative(j, du, k);
                let (rx, rf) = energy_rows(p, fields, fronts, &t, &w)?;
                (rx, rf, 0.0)
            }
        };
        let mut rhs = DVector::<f64>::zeros(dim);
        for (i, &k) in keep.iter().enumerate() {
            rhs[i] = -rx[k];
        }
        for (fi, v) in rf.iter().enumerate() {
            rhs[m + fi] = -v;
        }
        rhs[m + nf] = -rh;
        let sol = lu
            .solve(&rhs)
            .filter(|s| s.iter().all(|v| v.is_finite()))
            .ok_or_else(|| singular("the bordered KKT system with the lock fronts"))?;
        out.push(sol[m + nf]);
    }
    Ok(out)
}

/// The coefficient and front rows of the right-hand side of a density derivative `w`.
fn energy_rows<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    fronts: [f64; 2],
    t: &[[f64; 3]],
    w: &impl Fn([Dual64; 3], &Stiffness) -> Option<Dual64>,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let rx = energy_rhs(p, fields, w)?;
    let rates = energy_patch_rates(p, fields, fronts, w)?;
    let rf = t
        .iter()
        .map(|ti| (0..3).map(|r| ti[r] * rates[r]).sum())
        .collect();
    Ok((rx, rf))
}

/// $d c_k/d\theta_0$ of every θ coefficient held while θ0 moves: 1 where the ends fix it
/// to θ0, the bound's rate where it sits on θmin (fixed by a fitted lock, or a frozen
/// unknown) or on θmax (a frozen unknown), 0 for the free unknowns.
fn coefficient_motion<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    frozen: &[bool],
    theta_min_rate: f64,
    theta_max_rate: f64,
) -> Vec<f64> {
    let (lo, hi) = p.bounds();
    let (tmin, _) = p.theta_bounds;
    let t0 = p.reference.theta0;
    p.disc
        .theta
        .dof
        .iter()
        .zip(&p.disc.theta.fixed)
        .map(|(dof, fixed)| match *dof {
            Some(i) if frozen[i] && active_set::on_lower(x[i], lo[i]) => theta_min_rate,
            Some(i) if frozen[i] && active_set::on_upper(x[i], hi[i]) => theta_max_rate,
            Some(_) => 0.0,
            None if *fixed == t0 => 1.0,
            None if *fixed == tmin => theta_min_rate,
            None => 0.0,
        })
        .collect()
}

/// The θ0 derivatives at fixed free unknowns, the held coefficients moving by `motion`:
/// $d_{\theta_0}\nabla_x L$, $d_{\theta_0}h$ and, on a fitted discretization with
/// `fronts`, the mixed $\partial_{\varepsilon_r}d_{\theta_0}L$ of each patch.
/// θ0 is the $\varepsilon_2$ part of a [`HyperDual64`] in the reference geometry (sines,
/// cosines, reference strains) and in the local inputs of the moving coefficients.
fn braid_angle_rates<W: EnergyDensity>(
    p: &BraidProblem<W>,
    fields: &[[f64; 5]],
    motion: &[f64],
    lambda: f64,
    fronts: Option<[f64; 2]>,
) -> Result<(Vec<f64>, f64, [f64; 3])> {
    let nin = if p.has_phi() { 5 } else { 3 };
    let reference = Reference::new(
        HyperDual64::from_re(p.reference.r0),
        HyperDual64::new(p.reference.theta0, 0.0, 1.0, 0.0),
    );
    let u0 = reference.reference_strains();
    let lag = |y: &[HyperDual64; 5]| -> Result<(HyperDual64, HyperDual64)> {
        let l = local_of(y);
        let u = reference.strains(&l).ok_or_else(inadmissible)?;
        let e = strain_energy(&reference, u0, &p.density, &p.stiffness, u);
        let z = reference.z_v(y[0], y[1]).ok_or_else(inadmissible)?;
        Ok((e - z * lambda, z))
    };
    let mut r = vec![0.0; p.dim()];
    let mut dh = 0.0;
    let mut rates = [0.0; 3];
    for (q, f) in p.disc.quad.iter().zip(fields) {
        let dl = local_fields(&q.basis, motion, None);
        let mut local = [0.0; 5];
        for a in 0..nin {
            // l + ε₁ e_a + ε₂ dl
            let y: [HyperDual64; 5] = std::array::from_fn(|b| {
                if b < nin {
                    HyperDual64::new(f[b], if a == b { 1.0 } else { 0.0 }, dl[b], 0.0)
                } else {
                    HyperDual64::from_re(0.0)
                }
            });
            let (l, z) = lag(&y)?;
            local[a] = l.eps1eps2;
            if a == 0 {
                dh += q.weight * z.eps2;
            }
        }
        p.disc.chain(q).add_gradient::<5>(q.weight, &local, &mut r);
        if let Some(fr) = fronts {
            // (l + ε₂ dl) / s^k with s = 1 + ε₁: ∂ε₁∂θ0 [s L]
            let y: [HyperDual64; 5] = std::array::from_fn(|b| {
                if b < nin {
                    let k = LENGTH_POWERS[b];
                    HyperDual64::new(f[b], -k * f[b], dl[b], -k * dl[b])
                } else {
                    HyperDual64::from_re(0.0)
                }
            });
            let s = HyperDual64::new(1.0, 1.0, 0.0, 0.0);
            let (l, _) = lag(&y)?;
            rates[patch_of(q.v, fr)] += q.weight * (s * l).eps1eps2;
        }
    }
    Ok((r, dh, rates))
}

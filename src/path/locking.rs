//! The force of a fully locked state.
//!
//! When every θ unknown sits at a bound (the unloaded reference with θmax = θ0, or the
//! uniform helix at θmin at the deepest compression of free or periodic ends) the height
//! cannot change and the multiplier λ of the height constraint is not unique: every λ in an
//! interval satisfies the KKT conditions $\nabla_i E - \lambda\nabla_i h \ge 0$ at a lower
//! bound and $\le 0$ at an upper one (φ does not enter h). The augmented Lagrangian returns
//! some λ in it; the reported force is instead the one of least magnitude, which is the
//! limit along the load path (the force at which the last coefficient locks, or 0).

use crate::assembly::BraidProblem;
use crate::model::energy::EnergyDensity;
use crate::solver::active_set::{self, Side};
use crate::solver::ConstrainedProblem;

/// The KKT interval [λlo, λhi] of a state whose θ unknowns are all at a bound, or `None`
/// if some θ unknown is free (λ is then unique).
pub fn locked_multipliers<W: EnergyDensity>(p: &BraidProblem<W>, x: &[f64]) -> Option<(f64, f64)> {
    let is_theta = p.disc.is_theta_dof();
    let (lo, hi) = p.bounds();
    // On a bound by the rule of `solver::active_set`.
    let at = |i: usize| active_set::side(x[i], lo[i], hi[i]).map(|s| s == Side::Lower);
    let mut lower_side = Vec::new();
    for i in 0..x.len() {
        if is_theta[i] {
            lower_side.push((i, at(i)?));
        }
    }
    if lower_side.is_empty() {
        return None;
    }
    let d = p.assemble(x, 0.0)?;
    let (mut lam_lo, mut lam_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, at_lower) in lower_side {
        let (ge, gh) = (d.grad_f[i], d.grad_c[i]);
        // at a lower bound: ge − λ gh ≥ 0; at an upper bound: ge − λ gh ≤ 0.
        let s = if at_lower { 1.0 } else { -1.0 };
        if gh * s > 0.0 {
            lam_hi = lam_hi.min(ge / gh);
        } else if gh * s < 0.0 {
            lam_lo = lam_lo.max(ge / gh);
        }
    }
    (lam_lo <= lam_hi).then_some((lam_lo, lam_hi))
}

/// Scaled multipliers below this count as zero (round-off of a stress-free state).
pub(crate) const ZERO_FORCE: f64 = 1e-10;

/// The multiplier to report at `x`: `lambda` itself unless the state is fully locked and
/// `lambda` lies in its KKT interval (to `tol`), then the interval's point nearest 0.
pub(crate) fn reported_multiplier<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
) -> f64 {
    match locked_multipliers(p, x) {
        Some((a, b)) => {
            let tol = 1e-6 * (1.0 + lambda.abs());
            if lambda >= a - tol && lambda <= b + tol {
                // Zero to round-off (the unloaded reference): exactly zero.
                if a <= ZERO_FORCE && b >= -ZERO_FORCE {
                    0.0
                } else {
                    0.0f64.clamp(a, b)
                }
            } else {
                lambda
            }
        }
        None => lambda,
    }
}

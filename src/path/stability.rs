//! The stability of an equilibrium and the events between levels of a path.
//!
//! At an equilibrium $x$ with multiplier λ of the constraint $c$, let $K$ be the Hessian
//! of the Lagrangian $\nabla^2 f - \lambda\nabla^2 c$ on the free unknowns (those on no
//! bound; the unknowns on an active bound are held). With the constraint active
//! (displacement control, or pressure control at a held height) the equilibrium is stable
//! when $K$ is positive definite on the tangent space $a^\top u = 0$, $a = \nabla c$; with
//! no active constraint (force control) when $K$ is. The number of negative eigenvalues
//! comes from the inertia of the banded LDLᵀ of $K$: by Haynsworth's inertia formula the
//! bordered matrix $\begin{bmatrix}K & a\\\\ a^\top & 0\end{bmatrix}$ has
//! $n_-(K) + n_-(-a^\top K^{-1}a)$ negative eigenvalues, and also $n_-(Z^\top K Z) + 1$
//! ($Z$ a basis of the tangent space), so
//! $n_-(Z^\top K Z) = n_-(K) - [a^\top K^{-1}a < 0]$; with several active constraints
//! (a held height and a held volume) $n_-(Z^\top K Z) = n_-(K) - n_-(A^\top K^{-1}A)$.
//!
//! Between two levels, a **fold** is a limit point of the load (its increments change
//! sign) and a **bifurcation** a change of the inertia without a fold.

use crate::linalg::dot;
use crate::solver::kkt::{BandedKkt, MultiKkt};
use crate::solver::{active_set, ConstrainedProblem, MultiConstrainedProblem};
use nalgebra::{DMatrix, SymmetricEigen};

/// Number of negative eigenvalues of the Hessian of $f - \lambda c$ on the free unknowns
/// at `x`, restricted to the tangent space of the constraint when `constrained`. `None`
/// outside the domain. A singular $K$ (exactly at a critical point) is decided by a dense
/// symmetric eigen-decomposition of the restricted Hessian instead of the LDLᵀ.
pub fn negative_eigenvalues<P: ConstrainedProblem>(
    p: &P,
    x: &[f64],
    lambda: f64,
    constrained: bool,
) -> Option<usize> {
    let d = p.derivatives(x, lambda)?;
    let (lo, hi) = p.bounds();
    let free = active_set::free(x, lo, hi);
    if free.is_empty() {
        return Some(0);
    }
    let k = d.hess.restrict(&free);
    let a: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
    if let Some(kkt) = BandedKkt::new(&k, a.clone()) {
        let neg = kkt.negative_eigenvalues();
        if !constrained {
            return Some(neg);
        }
        let s = kkt.compliance();
        if s.is_finite() && s != 0.0 {
            return Some(neg - usize::from(s < 0.0));
        }
    }
    // Dense fallback: eigenvalues of K (or of PKP with P the projector on aᵀu = 0).
    let m = free.len();
    let mut dense = DMatrix::<f64>::from_fn(m, m, |i, j| k.get(i, j));
    let scale = dense.amax().max(f64::MIN_POSITIVE);
    if constrained {
        let aa = dot(&a, &a);
        if aa > 0.0 {
            let av = nalgebra::DVector::from_vec(a);
            let proj = DMatrix::<f64>::identity(m, m) - (&av * av.transpose()) / aa;
            dense = &proj * dense * &proj;
        }
    }
    let eig = SymmetricEigen::new(dense);
    Some(
        eig.eigenvalues
            .iter()
            .filter(|&&l| l < -1e-12 * scale)
            .count(),
    )
}

/// [`negative_eigenvalues`] of a problem with several constraints: the Hessian of
/// $f - \sum_j\lambda_j c_j$ on the free unknowns at `x`, restricted to the tangent space
/// of the constraints $j$ with `constrained[j]` (the others are loads, their multiplier in
/// the Hessian only). `None` outside the domain. Where $K$ or the compliance matrix
/// $A^\top K^{-1}A$ is singular, a dense eigen-decomposition of the projected Hessian
/// decides.
pub fn negative_eigenvalues_multi<P: MultiConstrainedProblem>(
    p: &P,
    x: &[f64],
    lambda: &[f64],
    constrained: &[bool],
) -> Option<usize> {
    let d = p.parts(x)?;
    let (lo, hi) = p.bounds();
    let free = active_set::free(x, lo, hi);
    if free.is_empty() {
        return Some(0);
    }
    let k = d.lagrangian_hessian(lambda).restrict(&free);
    let a: Vec<Vec<f64>> = d
        .constraints
        .iter()
        .zip(constrained)
        .filter(|(_, on)| **on)
        .map(|(c, _)| free.iter().map(|&i| c.grad[i]).collect())
        .collect();
    if let Some(kkt) = MultiKkt::new(&k, a.clone()) {
        if a.is_empty() {
            return Some(kkt.negative_eigenvalues());
        }
        if let Some(n) = kkt.tangent_negative_eigenvalues() {
            return Some(n);
        }
    }
    // Dense fallback: eigenvalues of PKP with P the projector on Aᵀu = 0.
    let m = free.len();
    let dense = DMatrix::<f64>::from_fn(m, m, |i, j| k.get(i, j));
    let scale = dense.amax().max(f64::MIN_POSITIVE);
    let proj = if a.is_empty() {
        DMatrix::<f64>::identity(m, m)
    } else {
        let amat = DMatrix::<f64>::from_fn(m, a.len(), |i, j| a[j][i]);
        let svd = amat.svd(true, false);
        let u = svd.u?;
        let smax = svd.singular_values.amax();
        let mut p = DMatrix::<f64>::identity(m, m);
        for (j, sv) in svd.singular_values.iter().enumerate() {
            if *sv > 1e-12 * smax {
                let col = u.column(j);
                p -= col * col.transpose();
            }
        }
        p
    };
    let eig = SymmetricEigen::new(&proj * dense * &proj);
    Some(
        eig.eigenvalues
            .iter()
            .filter(|&&l| l < -1e-12 * scale)
            .count(),
    )
}

/// What happened between the previous level and this one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Event {
    /// A limit point of the load: its increments changed sign.
    Fold,
    /// The number of negative eigenvalues changed without a fold.
    Bifurcation,
}

/// The event at level `k` of a path with ramped loads `loads` and inertias `negative`
/// (`None`: unknown): a fold where the load increment before `k` has the opposite sign of
/// the one before `k − 1`, a bifurcation where the inertia changed between `k − 1` and `k`
/// without a fold.
pub(crate) fn event_at(loads: &[f64], negative: &[Option<usize>], k: usize) -> Option<Event> {
    if k >= 2 {
        let d1 = loads[k - 1] - loads[k - 2];
        let d2 = loads[k] - loads[k - 1];
        if d1 * d2 < 0.0 {
            return Some(Event::Fold);
        }
    }
    if k >= 1 {
        if let (Some(a), Some(b)) = (negative[k - 1], negative[k]) {
            if a != b {
                return Some(Event::Bifurcation);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_from_loads_and_inertia() {
        let loads = [0.0, 1.0, 2.0, 1.5, 1.0, 2.0];
        let neg = [Some(0), Some(0), Some(0), Some(1), Some(1), Some(0)];
        let ev: Vec<_> = (0..loads.len())
            .map(|k| event_at(&loads, &neg, k))
            .collect();
        assert_eq!(
            ev,
            [None, None, None, Some(Event::Fold), None, Some(Event::Fold)]
        );
        let mono = [0.0, 1.0, 2.0];
        let neg = [Some(0), Some(1), Some(1)];
        assert_eq!(event_at(&mono, &neg, 1), Some(Event::Bifurcation));
        assert_eq!(event_at(&mono, &neg, 2), None);
    }
}

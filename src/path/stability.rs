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

use crate::solver::kkt::Bordered;
use crate::solver::{active_set, ConstrainedProblem, MultiConstrainedProblem, OneConstraint};

/// Number of negative eigenvalues of the Hessian of $f - \lambda c$ on the free unknowns
/// at `x`, restricted to the tangent space of the constraint when `constrained`: the
/// problem as one of one constraint ([`negative_eigenvalues_multi`]). `None` outside the
/// domain.
pub fn negative_eigenvalues<P: ConstrainedProblem>(
    p: &P,
    x: &[f64],
    lambda: f64,
    constrained: bool,
) -> Option<usize> {
    negative_eigenvalues_multi(&OneConstraint(p), x, &[lambda], &[constrained])
}

/// [`negative_eigenvalues`] of a problem with several constraints: the Hessian of
/// $f - \sum_j\lambda_j c_j$ on the free unknowns at `x`, restricted to the tangent space
/// of the constraints $j$ with `constrained[j]` (the others are loads, their multiplier in
/// the Hessian only), from the bordered system's inertia (`Bordered::tangent_inertia`:
/// Haynsworth's formula on the banded LDLᵀ, or where $K$ or the compliance matrix
/// $A^\top K^{-1}A$ is singular a dense eigen-decomposition of the projected Hessian).
/// `None` outside the domain.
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
    Some(Bordered::symmetric(&k, a).tangent_inertia())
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

//! The one rule for "is this unknown at a bound", used by every solver and path module.
//!
//! Unknown $i$ is **on its lower bound** when
//! $$x_i - l_i \le \tau\\,(1 + |l_i|)$$
//! with $\tau =$ [`BOUND_TOL`] $= 10^{-10}$ (the one tolerance of the crate for this
//! question), and on its upper bound likewise with $u_i - x_i$ (an infinite bound is never reached).
//! The solvers project onto the box exactly, so an unknown at a bound normally sits on it
//! bitwise; the tolerance only absorbs round-off of values carried through other
//! computations (a polished or predicted state).
//!
//! An unknown on a bound is **held** by it (the bound is active) when the gradient $g_i$ of
//! the Lagrangian pushes it outward by more than a multiplier threshold:
//! $g_i > t$ on a lower bound, $g_i < -t$ on an upper one. The trust-region solver and the
//! compliance of the snap check use $t = 0$ (any outward push); the path sensitivity uses
//! $t =$ [`DEGENERATE_MULTIPLIER`] so that a bound whose multiplier vanishes to the
//! solver's tolerance (lock onset) is treated one-sidedly instead of frozen.

/// Relative distance within which an unknown counts as on a bound (see the module docs).
pub(crate) const BOUND_TOL: f64 = 1e-10;

/// Multiplier (outward gradient of the Lagrangian, scaled units) at or below which a bound
/// is degenerate rather than active, for derivatives along a path (100× the default
/// gradient tolerance of the solver).
pub(crate) const DEGENERATE_MULTIPLIER: f64 = 1e-7;

/// Which bound an unknown sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Side {
    /// On the lower bound.
    Lower,
    /// On the upper bound.
    Upper,
}

/// Whether `x` is within the tolerance of the value `b` on either side (`false` for an
/// infinite `b`).
#[inline]
#[cfg(test)]
pub(crate) fn on(x: f64, b: f64) -> bool {
    b.is_finite() && (x - b).abs() <= BOUND_TOL * (1.0 + b.abs())
}

/// Whether `x` is on (or below) the lower bound `lo`.
#[inline]
pub fn on_lower(x: f64, lo: f64) -> bool {
    lo.is_finite() && x - lo <= BOUND_TOL * (1.0 + lo.abs())
}

/// Whether `x` is on (or above) the upper bound `hi`.
#[inline]
pub(crate) fn on_upper(x: f64, hi: f64) -> bool {
    hi.is_finite() && hi - x <= BOUND_TOL * (1.0 + hi.abs())
}

/// The bound `x` sits on, if any (the lower one if both coincide).
#[inline]
pub(crate) fn side(x: f64, lo: f64, hi: f64) -> Option<Side> {
    if on_lower(x, lo) {
        Some(Side::Lower)
    } else if on_upper(x, hi) {
        Some(Side::Upper)
    } else {
        None
    }
}

/// Whether an unknown on a bound is held there by the gradient `g` of the Lagrangian
/// (outward push larger than `threshold`); `false` off the bounds.
#[inline]
pub(crate) fn held(x: f64, lo: f64, hi: f64, g: f64, threshold: f64) -> bool {
    (on_lower(x, lo) && g > threshold) || (on_upper(x, hi) && g < -threshold)
}

/// Indices of the unknowns on no bound.
pub(crate) fn free(x: &[f64], lo: &[f64], hi: &[f64]) -> Vec<usize> {
    (0..x.len())
        .filter(|&i| side(x[i], lo[i], hi[i]).is_none())
        .collect()
}

/// Indices of the unknowns not held by a bound under the gradient `g` (see [`held`]).
pub(crate) fn not_held(x: &[f64], lo: &[f64], hi: &[f64], g: &[f64], threshold: f64) -> Vec<usize> {
    (0..x.len())
        .filter(|&i| !held(x[i], lo[i], hi[i], g[i], threshold))
        .collect()
}

/// Number of unknowns on a bound.
pub(crate) fn count(x: &[f64], lo: &[f64], hi: &[f64]) -> usize {
    (0..x.len())
        .filter(|&i| side(x[i], lo[i], hi[i]).is_some())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_a_bound_within_the_tolerance_only() {
        let (lo, hi) = (0.5, 1.0);
        assert_eq!(side(0.5, lo, hi), Some(Side::Lower));
        assert_eq!(side(0.5 + 1e-10, lo, hi), Some(Side::Lower)); // 1e-10 ≤ 1.5e-10
        assert_eq!(side(0.5 + 2e-10, lo, hi), None);
        assert_eq!(side(0.4, lo, hi), Some(Side::Lower)); // outside counts as on it
        assert_eq!(side(1.0 - 1.9e-10, lo, hi), Some(Side::Upper));
        assert_eq!(side(1.0 - 3e-10, lo, hi), None);
        assert_eq!(side(0.75, lo, hi), None);
        // infinite bounds are never reached
        assert_eq!(side(1e300, f64::NEG_INFINITY, f64::INFINITY), None);
        assert!(!on(1.0, f64::INFINITY));
        assert!(on(1.0 + 1e-12, 1.0) && !on(1.1, 1.0));
        // the tolerance is relative to 1 + |b|: 4e-10 at b = ±3, 1e-10 at b = 0
        assert!(on(3.0 + 3.5e-10, 3.0) && on(-3.0 - 3.5e-10, -3.0));
        assert!(!on(3.0 + 4.5e-10, 3.0) && !on(3.0 - 4.5e-10, 3.0));
        assert!(on(5e-11, 0.0) && on(-5e-11, 0.0) && !on(1.5e-10, 0.0));
    }

    #[test]
    fn held_needs_an_outward_push() {
        let (lo, hi) = (0.0, 1.0);
        assert!(held(0.0, lo, hi, 1e-3, 0.0));
        assert!(!held(0.0, lo, hi, -1e-3, 0.0)); // pulled inside: free
        assert!(!held(0.0, lo, hi, 0.0, 0.0)); // degenerate
        assert!(!held(0.0, lo, hi, 5e-8, DEGENERATE_MULTIPLIER));
        assert!(held(1.0, lo, hi, -1e-3, 0.0));
        assert!(!held(1.0, lo, hi, 0.0, 0.0)); // degenerate on the upper bound too
        let t = DEGENERATE_MULTIPLIER;
        assert!(!held(1.0, lo, hi, -t, t) && !held(0.0, lo, hi, t, t)); // equal to it
        assert!(!held(0.5, lo, hi, 1e3, 0.0)); // off the bounds
        let x = [0.0, 0.5, 1.0, 1.0];
        let g = [1.0, 1.0, 1.0, -1.0];
        let l = [lo; 4];
        let h = [hi; 4];
        assert_eq!(free(&x, &l, &h), vec![1]);
        assert_eq!(not_held(&x, &l, &h, &g, 0.0), vec![1, 2]);
        assert_eq!(count(&x, &l, &h), 3);
    }
}

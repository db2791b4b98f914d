//! Per-level extremes of the fields, exact for the discrete state: on each knot span θ and
//! φ are cubic polynomials, analysed in closed form (critical points, and the roots of
//! $\theta - \theta_\mathrm{min} - \epsilon$ on the monotone pieces), so the smallest θ,
//! the largest |φ| and the locked length cost O(spans) evaluations, not a sampling.

use super::{BraidProblem, FieldEvaluator};
use crate::model::energy::EnergyDensity;

/// Tolerance for "locked": θ within this of θmin (rad).
pub(crate) const LOCK_TOL: f64 = 1e-3;

/// A cubic $a + bt + ct^2 + dt^3$ on $t \in [0, 1]$.
#[derive(Clone, Copy, Debug)]
struct Cubic([f64; 4]);

impl Cubic {
    /// The cubic through values `p0`, `p1` and slopes `m0`, `m1` (per unit v) at the ends of
    /// a span of width `h` (Hermite form: exact for a cubic).
    fn hermite(p0: f64, m0: f64, p1: f64, m1: f64, h: f64) -> Self {
        let (m0, m1) = (m0 * h, m1 * h);
        Cubic([
            p0,
            m0,
            3.0 * (p1 - p0) - 2.0 * m0 - m1,
            2.0 * (p0 - p1) + m0 + m1,
        ])
    }
    fn at(&self, t: f64) -> f64 {
        let [a, b, c, d] = self.0;
        a + t * (b + t * (c + t * d))
    }
    /// 0, the critical points inside (0, 1) in increasing order, 1.
    fn breakpoints(&self) -> Vec<f64> {
        let [_, b, c, d] = self.0;
        // p'(t) = b + 2c t + 3d t²
        let (qa, qb, qc) = (3.0 * d, 2.0 * c, b);
        let mut roots = Vec::new();
        let scale = qa.abs().max(qb.abs()).max(qc.abs());
        if scale > 0.0 {
            if qa.abs() <= 1e-14 * scale {
                if qb != 0.0 {
                    roots.push(-qc / qb);
                }
            } else {
                let disc = qb * qb - 4.0 * qa * qc;
                if disc >= 0.0 {
                    let s = disc.sqrt();
                    let q = -0.5 * (qb + qb.signum() * s);
                    roots.push(q / qa);
                    if q != 0.0 {
                        roots.push(qc / q);
                    }
                }
            }
        }
        let mut out = vec![0.0];
        roots.retain(|t| *t > 0.0 && *t < 1.0);
        roots.sort_by(f64::total_cmp);
        out.extend(roots);
        out.push(1.0);
        out
    }
    /// Smallest and largest value on [0, 1].
    fn range(&self) -> (f64, f64) {
        self.breakpoints()
            .into_iter()
            .map(|t| self.at(t))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }
    /// Measure of {t ∈ [0, 1] : p(t) ≤ thr}.
    fn measure_below(&self, thr: f64) -> f64 {
        let bp = self.breakpoints();
        let mut m = 0.0;
        for w in bp.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let (e0, e1) = (self.at(t0) - thr, self.at(t1) - thr);
            m += match (e0 <= 0.0, e1 <= 0.0) {
                (true, true) => t1 - t0,
                (false, false) => 0.0,
                // monotone piece with one crossing: bisect for it
                (below0, _) => {
                    let (mut a, mut b) = (t0, t1);
                    for _ in 0..60 {
                        let mid = 0.5 * (a + b);
                        if (self.at(mid) - thr <= 0.0) == below0 {
                            a = mid;
                        } else {
                            b = mid;
                        }
                    }
                    let root = 0.5 * (a + b);
                    if below0 {
                        root - t0
                    } else {
                        t1 - root
                    }
                }
            };
        }
        m
    }
}

/// Per-level extremes of the fields, exact for the discrete state (scaled lengths).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FieldExtremes {
    /// Smallest θ (rad).
    pub min_theta: f64,
    /// Largest |φ| (rad).
    pub max_abs_phi: f64,
    /// Length where θ ≤ θmin + [`LOCK_TOL`] (scaled by R0).
    pub locked_length: f64,
}

/// Min θ, max |φ| and the locked length of state `x`, span by span (see the module docs).
pub(crate) fn field_extremes<W: EnergyDensity>(p: &BraidProblem<W>, x: &[f64]) -> FieldExtremes {
    extremes_of(p, &p.evaluator(x))
}

/// [`field_extremes`] of the state whose fields `ev` evaluates.
pub(crate) fn extremes_of<W: EnergyDensity>(
    p: &BraidProblem<W>,
    ev: &FieldEvaluator<'_>,
) -> FieldExtremes {
    let basis = &p.disc.basis;
    let spans = basis.spans();
    let thr = p.theta_bounds.0 + LOCK_TOL;
    let mut out = FieldExtremes {
        min_theta: f64::INFINITY,
        max_abs_phi: 0.0,
        locked_length: 0.0,
    };
    // Uniform knots: the fields at the knots once; multi-patch: each span's own ends.
    let knots: Vec<[f64; 5]> = if basis.is_patched() {
        Vec::new()
    } else {
        let h = basis.span_width();
        (0..=spans).map(|s| ev.at(s as f64 * h)).collect()
    };
    for s in 0..spans {
        let (lo, hi) = basis.span_bounds(s);
        let h = if basis.is_patched() {
            hi - lo
        } else {
            basis.span_width()
        };
        let (a, b) = if basis.is_patched() {
            (&ev.at_in_span(s, lo), &ev.at_in_span(s, hi))
        } else {
            (&knots[s], &knots[s + 1])
        };
        let theta = Cubic::hermite(a[0], a[1], b[0], b[1], h);
        let (lo, _) = theta.range();
        out.min_theta = out.min_theta.min(lo);
        if lo <= thr {
            out.locked_length += h * theta.measure_below(thr);
        }
        if p.has_phi() {
            let phi = Cubic::hermite(a[3], a[4], b[3], b[4], h);
            let (plo, phi_hi) = phi.range();
            out.max_abs_phi = out.max_abs_phi.max(plo.abs()).max(phi_hi.abs());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_range_and_measure() {
        // p(t) = (t − 0.5)² − 0.01 = t² − t + 0.24: min −0.01 at 0.5, below 0 on (0.4, 0.6)
        let c = Cubic([0.24, -1.0, 1.0, 0.0]);
        let (lo, hi) = c.range();
        assert!((lo + 0.01).abs() < 1e-15 && (hi - 0.24).abs() < 1e-15);
        assert!((c.measure_below(0.0) - 0.2).abs() < 1e-12);
        // Hermite form reproduces a cubic: p = 1 + 2t − t³ on a span of width 2 (v = 2t)
        let h = Cubic::hermite(1.0, 1.0, 2.0, -0.5, 2.0);
        for t in [0.0, 0.3, 0.7, 1.0] {
            assert!((h.at(t) - (1.0 + 2.0 * t - t * t * t)).abs() < 1e-14);
        }
    }
}

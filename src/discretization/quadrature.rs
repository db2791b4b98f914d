//! Gauss–Legendre quadrature on [-1, 1] (nodes by Newton iteration on P_q).

/// Largest number of Gauss points per span supported.
pub(crate) const MAX_POINTS: usize = 16;

/// Nodes and weights of the `q`-point Gauss–Legendre rule on [-1, 1], nodes ascending.
///
/// Exact for polynomials of degree 2q − 1. `q` must be in `1..=MAX_POINTS`.
pub fn gauss_legendre(q: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(
        (1..=MAX_POINTS).contains(&q),
        "quadrature points out of range"
    );
    let mut x = vec![0.0; q];
    let mut w = vec![0.0; q];
    for i in 0..q {
        // Initial guess (Tricomi) and Newton iteration on P_q.
        let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre(q, t);
            dp = d;
            let dt = p / d;
            t -= dt;
            if dt.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre(q, t);
        if d.is_finite() {
            dp = d;
        }
        x[q - 1 - i] = t;
        w[q - 1 - i] = 2.0 / ((1.0 - t * t) * dp * dp);
    }
    (x, w)
}

/// Legendre polynomial P_q(t) and its derivative.
fn legendre(q: usize, t: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, t);
    if q == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=q {
        let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    let d = q as f64 * (t * p1 - p0) / (t * t - 1.0);
    (p1, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn integrates_polynomials_exactly() {
        for q in 1..=MAX_POINTS {
            let (x, w) = gauss_legendre(q);
            // the documented order: strictly ascending, inside (-1, 1)
            assert!(x.windows(2).all(|p| p[0] < p[1]), "q={q}: {x:?}");
            assert!(x[0] > -1.0 && x[q - 1] < 1.0, "q={q}: {x:?}");
            for deg in 0..(2 * q) {
                let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!(
                    (num - exact).abs() < 1e-13,
                    "q={q} deg={deg}: {num} vs {exact}"
                );
            }
        }
    }

    /// The 3-point rule (the default) against its closed form: nodes $0, \pm\sqrt{3/5}$,
    /// weights $8/9, 5/9$.
    #[test]
    fn three_point_rule_is_the_closed_form() {
        let (x, w) = gauss_legendre(3);
        let r = (0.6f64).sqrt();
        for (a, b) in x.iter().zip([-r, 0.0, r]) {
            assert!((a - b).abs() < 1e-15, "{x:?}");
        }
        for (a, b) in w.iter().zip([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0]) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
    }
}

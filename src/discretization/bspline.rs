//! Cubic B-spline bases on [0, L]: uniform open (clamped) knots, or uniform periodic.
//!
//! A field is $f(v) = \sum_k c_k N_k(v)$. At any $v$ exactly four basis functions are
//! non-zero; [`Basis::eval`] returns their indices and their values with first and
//! second derivatives, which is all the assembly needs.

use num_dual::DualNum;

/// Spline degree (cubic: C² fields, square-integrable θ_vv).
pub(crate) const DEGREE: usize = 3;

/// The four non-zero basis functions at a point: coefficient indices and
/// values `d[0]`, first derivatives `d[1]` and second derivatives `d[2]`.
#[derive(Clone, Copy, Debug)]
pub struct LocalBasis {
    /// Indices of the four coefficients whose basis functions are non-zero, ascending.
    pub index: [usize; 4],
    /// `d[k][j]`: the k-th derivative (k = 0, 1, 2) of the basis function of `index[j]`.
    pub d: [[f64; 4]; 3],
}

/// A cubic B-spline basis with `n` coefficients over [0, length].
#[derive(Clone, Debug)]
pub struct Basis {
    n: usize,
    length: f64,
    periodic: bool,
    knots: Vec<f64>,
    /// Multi-patch bases: span s covers `[breaks[s], breaks[s + 1]]` and its knot span
    /// index is `span_knot[s]`. Empty for the uniform bases.
    breaks: Vec<f64>,
    span_knot: Vec<usize>,
}

impl Basis {
    /// Uniform open knot vector (end knots of multiplicity 4): `n - 3` spans; n ≥ 4.
    pub fn open(n: usize, length: f64) -> Self {
        assert!(n > DEGREE, "need at least 4 coefficients");
        let spans = n - DEGREE;
        let h = length / spans as f64;
        let knots = (0..n + DEGREE + 1)
            .map(|i| {
                let j = i.saturating_sub(DEGREE).min(spans);
                if j == spans {
                    length
                } else {
                    j as f64 * h
                }
            })
            .collect();
        Basis {
            n,
            length,
            periodic: false,
            knots,
            breaks: Vec::new(),
            span_knot: Vec::new(),
        }
    }

    /// Open basis made of patches joined end to end: patch r covers
    /// `[ends[r], ends[r + 1]]` with `spans[r]` spans, uniform in the interior patches and
    /// graded toward both ends in the first and the last ([`patch_fraction`]: finer at the
    /// junctions, the lock fronts of [`crate::discretization::Discretization::fitted`]). The junctions are knots of
    /// multiplicity 2 ([`JUNCTION_MULTIPLICITY`]), so every field is C¹ across them and
    /// its second derivative may jump there; further conditions are imposed on the
    /// coefficients. The basis has `Σ spans + patches + 2` coefficients. `ends` must
    /// increase strictly and every patch needs at least one span.
    pub fn patches(ends: &[f64], spans: &[usize]) -> Self {
        assert!(ends.len() == spans.len() + 1 && !spans.is_empty());
        for (r, &m) in spans.iter().enumerate() {
            assert!(m >= 1 && ends[r + 1] > ends[r], "degenerate patch");
        }
        let (knots, breaks, span_knot) = patch_knots(ends, spans);
        let n = knots.len() - DEGREE - 1;
        Basis {
            n,
            length: *ends.last().unwrap_or(&0.0) - ends[0],
            periodic: false,
            knots,
            breaks,
            span_knot,
        }
    }

    /// The basis functions of span `s` of a [`Basis::patches`] basis whose patch ends are
    /// `ends` (generic, so that num-dual differentiates in the ends: the patch knots move
    /// with them), at the point `t ∈ [0, 1]` of the span; also the point and the span
    /// width. `spans` must be the basis's own.
    pub fn eval_patched_at<D: DualNum<f64> + Copy>(
        ends: &[D],
        spans: &[usize],
        s: usize,
        t: f64,
    ) -> ([[D; 4]; 3], D, D) {
        let (knots, breaks, span_knot) = patch_knots(ends, spans);
        let (lo, hi) = (breaks[s], breaks[s + 1]);
        let v = lo + (hi - lo) * t;
        (cox_de_boor(&knots, span_knot[s], v), v, hi - lo)
    }

    /// [`Basis::eval_patched_at`] at many points of one set of patch ends: the knots once,
    /// then for each `(s, t)` of `points` the basis functions of span `s` at the point
    /// `t ∈ [0, 1]` of the span, the point and the span width.
    pub fn eval_patched_many<D: DualNum<f64> + Copy>(
        ends: &[D],
        spans: &[usize],
        points: impl Iterator<Item = (usize, f64)>,
    ) -> Vec<([[D; 4]; 3], D, D)> {
        let (knots, breaks, span_knot) = patch_knots(ends, spans);
        points
            .map(|(s, t)| {
                let (lo, hi) = (breaks[s], breaks[s + 1]);
                let v = lo + (hi - lo) * t;
                (cox_de_boor(&knots, span_knot[s], v), v, hi - lo)
            })
            .collect()
    }

    /// The Greville abscissa of coefficient `k` (the mean of its three interior knots) of
    /// an open basis; for a periodic one the centre of its support.
    pub fn greville(&self, k: usize) -> f64 {
        if self.periodic {
            let h = self.span_width();
            return ((k as f64 + 2.0) * h).rem_euclid(self.length);
        }
        (self.knots[k + 1] + self.knots[k + 2] + self.knots[k + 3]) / 3.0
    }

    /// Whether this is a multi-patch basis ([`Basis::patches`]).
    pub fn is_patched(&self) -> bool {
        !self.breaks.is_empty()
    }

    /// The interval `[start, end]` of span `s`.
    pub fn span_bounds(&self, s: usize) -> (f64, f64) {
        if self.is_patched() {
            (self.breaks[s], self.breaks[s + 1])
        } else {
            let h = self.span_width();
            (s as f64 * h, (s + 1) as f64 * h)
        }
    }

    /// Uniform periodic basis: `n` spans, C² across v = 0 ≡ L; n ≥ 4.
    pub fn periodic(n: usize, length: f64) -> Self {
        assert!(n > DEGREE, "need at least 4 coefficients");
        Basis {
            n,
            length,
            periodic: true,
            knots: Vec::new(),
            breaks: Vec::new(),
            span_knot: Vec::new(),
        }
    }

    /// Number of coefficients.
    pub fn len(&self) -> usize {
        self.n
    }
    /// Always false (a basis has at least 4 functions).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Whether the basis is periodic.
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }
    /// Number of knot spans.
    pub fn spans(&self) -> usize {
        if self.is_patched() {
            self.breaks.len() - 1
        } else if self.periodic {
            self.n
        } else {
            self.n - DEGREE
        }
    }
    /// Width of one span (of a uniform basis; the mean width of a multi-patch one).
    pub fn span_width(&self) -> f64 {
        self.length / self.spans() as f64
    }
    /// Length of the domain.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Span containing `v` (the last span for v = L).
    pub fn span_of(&self, v: f64) -> usize {
        if self.is_patched() {
            let k = self.breaks.partition_point(|b| *b <= v);
            return k.saturating_sub(1).min(self.spans() - 1);
        }
        let s = (v / self.span_width()).floor();
        (s.max(0.0) as usize).min(self.spans() - 1)
    }

    /// The four non-zero basis functions and their first two derivatives at `v`.
    pub fn eval(&self, v: f64) -> LocalBasis {
        if self.periodic {
            self.eval_periodic(v)
        } else {
            self.eval_open(self.span_of(v), v)
        }
    }

    /// [`Basis::eval`] with the polynomial piece of span `s` (for `v` at or near the ends
    /// of the span: the one-sided values at a patch junction).
    pub fn eval_in_span(&self, s: usize, v: f64) -> LocalBasis {
        if self.periodic {
            self.eval_periodic(v)
        } else {
            self.eval_open(s.min(self.spans() - 1), v)
        }
    }

    fn eval_periodic(&self, v: f64) -> LocalBasis {
        let h = self.span_width();
        let s = self.span_of(v);
        let t = (v - s as f64 * h) / h;
        let (t2, t3) = (t * t, t * t * t);
        let mt = 1.0 - t;
        let val = [
            mt * mt * mt / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        ];
        let d1 = [
            -mt * mt / 2.0 / h,
            (9.0 * t2 - 12.0 * t) / 6.0 / h,
            (-9.0 * t2 + 6.0 * t + 3.0) / 6.0 / h,
            t2 / 2.0 / h,
        ];
        let h2 = h * h;
        let d2 = [mt / h2, (3.0 * t - 2.0) / h2, (-3.0 * t + 1.0) / h2, t / h2];
        let n = self.n;
        LocalBasis {
            index: [s % n, (s + 1) % n, (s + 2) % n, (s + 3) % n],
            d: [val, d1, d2],
        }
    }

    /// The basis functions of span `span` of an open basis at `v`.
    fn eval_open(&self, span: usize, v: f64) -> LocalBasis {
        // knot span index: u[i] <= v < u[i+1]
        let i = if self.is_patched() {
            self.span_knot[span]
        } else {
            span + DEGREE
        };
        LocalBasis {
            index: [i - 3, i - 2, i - 1, i],
            d: cox_de_boor(&self.knots, i, v),
        }
    }

    /// Evaluate the field with coefficients `c` and its first two derivatives at `v`.
    pub fn field(&self, c: &[f64], v: f64) -> [f64; 3] {
        let b = self.eval(v);
        let mut out = [0.0; 3];
        for (k, &idx) in b.index.iter().enumerate() {
            for (o, d) in out.iter_mut().zip(&b.d) {
                *o += c[idx] * d[k];
            }
        }
        out
    }
}

/// Multiplicity of the interior junction knots of [`Basis::patches`] (cubic: C¹ there).
pub(crate) const JUNCTION_MULTIPLICITY: usize = DEGREE - 1;

/// Knots, span breaks and span knot indices of [`Basis::patches`], generic in the ends.
fn patch_knots<D: DualNum<f64> + Copy>(
    ends: &[D],
    spans: &[usize],
) -> (Vec<D>, Vec<D>, Vec<usize>) {
    let mut knots = Vec::new();
    let mut breaks = Vec::new();
    let mut span_knot = Vec::new();
    let last = spans.len() - 1;
    for _ in 0..=DEGREE {
        knots.push(ends[0]);
    }
    for (r, &m) in spans.iter().enumerate() {
        let (a, b) = (ends[r], ends[r + 1]);
        for j in 0..m {
            let t = a + (b - a) * patch_fraction(r, spans.len(), j, m);
            if j > 0 {
                knots.push(t);
            }
            span_knot.push(knots.len() - 1);
            breaks.push(t);
        }
        let mult = if r == last {
            DEGREE + 1
        } else {
            JUNCTION_MULTIPLICITY
        };
        for _ in 0..mult {
            knots.push(b);
        }
    }
    breaks.push(ends[spans.len()]);
    (knots, breaks, span_knot)
}

/// Grading of the knots of a multi-patch basis toward the lock fronts
/// ([`patch_fraction`]): the spans of a free patch shrink linearly toward its front, to
/// $1 - \beta$ of the mean there (before [`END_GRADING`]). θ − θmin grows as the cube of
/// the distance to a front and θ_vvv jumps there; the locked length and the force resolve
/// the front where the spans are small (measured on the four paper cases at n = 43, see
/// `docs/accuracy.md`).
pub(crate) const FRONT_GRADING: f64 = 0.2;

/// Grading of the knots of a free patch toward both its ends (the lock front and the end
/// layer of the mesh end; [`patch_fraction`]): the span widths vary as
/// $1 - \alpha\cos(2\pi s)$ of the mean along the patch, $s \in [0, 1]$. With
/// [`FRONT_GRADING`] the smallest span at a front is 0.6 of the mean. (A smallest span of
/// 0.4 of the mean, α = 0.4, was as accurate at n = 43, but at n = 341 with
/// `gradient_tolerance = 1e-10` the level solves of the deepest levels stalled at a
/// projected gradient of 1.1e-10 to 1.3e-10, the round-off floor, and those levels fell
/// back to the coefficient bounds.)
pub(crate) const END_GRADING: f64 = 0.2;

/// The place of knot `j` of the `m` spans of patch `r` of a basis of `patches` patches, as
/// a fraction of the patch: $g(s) = s - \alpha\sin(2\pi s)/(2\pi) \pm \beta s(1 - s)$ at
/// $s = j/m$ ([`END_GRADING`] α, [`FRONT_GRADING`] β; + for the first patch, whose front is
/// its right end, − for the last, whose front is its left end). $g$ increases strictly
/// ($g' \ge 1 - \alpha - \beta > 0$), fixes 0 and 1, and is a fixed function of $s$, so that
/// the knots stay affine in the patch ends (num-dual differentiates in the fronts through
/// them). A single patch and the interior patches (the locked one) stay uniform.
pub(crate) fn patch_fraction(r: usize, patches: usize, j: usize, m: usize) -> f64 {
    let s = j as f64 / m as f64;
    let tau = std::f64::consts::TAU;
    let both = s - END_GRADING * (tau * s).sin() / tau;
    let toward_front = FRONT_GRADING * s * (1.0 - s);
    if patches < 2 {
        s
    } else if r == 0 {
        both + toward_front
    } else if r + 1 == patches {
        both - toward_front
    } else {
        s
    }
}

/// Cox–de Boor with derivatives (Piegl & Tiller, The NURBS Book, A2.3): values, first and
/// second derivatives of the four basis functions non-zero on the knot span
/// `u[i] ≤ v < u[i+1]`, generic in the knots and the point.
fn cox_de_boor<D: DualNum<f64> + Copy>(u: &[D], i: usize, v: D) -> [[D; 4]; 3] {
    let p = DEGREE;
    let zero = D::from(0.0);
    let mut ndu = [[zero; 4]; 4];
    let mut left = [zero; 4];
    let mut right = [zero; 4];
    ndu[0][0] = D::from(1.0);
    for j in 1..=p {
        left[j] = v - u[i + 1 - j];
        right[j] = u[i + j] - v;
        let mut saved = zero;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    let mut ders = [[zero; 4]; 3];
    for j in 0..=p {
        ders[0][j] = ndu[j][p];
    }
    let mut a = [[zero; 4]; 2];
    for r in 0..=p {
        let (mut s1, mut s2) = (0usize, 1usize);
        a[0][0] = D::from(1.0);
        for k in 1..=2usize {
            let mut d = zero;
            let rk = r as isize - k as isize;
            let pk = p - k;
            if r >= k {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                d = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if r as isize - 1 <= pk as isize {
                k - 1
            } else {
                p - r
            };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    // Multiply by p!/(p-k)!
    for j in 0..=p {
        ders[1][j] *= D::from(p as f64);
        ders[2][j] *= D::from((p * (p - 1)) as f64);
    }
    ders
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_derivatives() {
        for basis in [Basis::open(9, 3.0), Basis::periodic(9, 3.0)] {
            for k in 0..=300 {
                let v = 3.0 * k as f64 / 300.0;
                let b = basis.eval(v);
                let s: f64 = b.d[0].iter().sum();
                let s1: f64 = b.d[1].iter().sum();
                let s2: f64 = b.d[2].iter().sum();
                assert!((s - 1.0).abs() < 1e-13 && s1.abs() < 1e-11 && s2.abs() < 1e-9);
                // derivatives against finite differences
                let c: Vec<f64> = (0..9).map(|i| ((i * 7 % 5) as f64).sin()).collect();
                let e = 1e-5;
                if v > 2.0 * e && v < 3.0 - 2.0 * e {
                    let f = |x| basis.field(&c, x);
                    let d1 = (f(v + e)[0] - f(v - e)[0]) / (2.0 * e);
                    let d2 = (f(v + e)[1] - f(v - e)[1]) / (2.0 * e);
                    assert!((d1 - f(v)[1]).abs() < 1e-6);
                    // second derivative jumps only at knots; skip near them
                    let t = v / basis.span_width();
                    if (t - t.round()).abs() > 1e-3 {
                        assert!((d2 - f(v)[2]).abs() < 1e-5, "{v}");
                    }
                }
            }
        }
    }

    #[test]
    fn open_ends_interpolate() {
        let basis = Basis::open(7, 2.0);
        let c = [1.0, 2.0, 0.5, 3.0, -1.0, 4.0, 5.0];
        assert!((basis.field(&c, 0.0)[0] - 1.0).abs() < 1e-14);
        assert!((basis.field(&c, 2.0)[0] - 5.0).abs() < 1e-14);
        let h = basis.span_width();
        assert!((basis.field(&c, 0.0)[1] - 3.0 / h * (2.0 - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn patches_are_uniform_bases_joined_c1() {
        let b = Basis::patches(&[0.0, 1.0, 1.5, 4.0], &[4, 1, 5]);
        assert_eq!(b.len(), 10 + 3 + 2);
        assert_eq!(b.spans(), 10);
        let c: Vec<f64> = (0..b.len()).map(|i| (i as f64 * 0.9).sin()).collect();
        for s in 0..b.spans() {
            let (lo, hi) = b.span_bounds(s);
            for k in 0..=20 {
                let v = lo + (hi - lo) * k as f64 / 20.0;
                let l = b.eval_in_span(s, v);
                let sum: f64 = l.d[0].iter().sum();
                assert!((sum - 1.0).abs() < 1e-13);
                let e = 1e-6 * (hi - lo);
                if k > 0 && k < 20 {
                    let f = |x: f64| {
                        let l = b.eval_in_span(s, x);
                        let mut o = [0.0; 2];
                        for j in 0..4 {
                            o[0] += c[l.index[j]] * l.d[0][j];
                            o[1] += c[l.index[j]] * l.d[1][j];
                        }
                        o
                    };
                    let d1 = (f(v + e)[0] - f(v - e)[0]) / (2.0 * e);
                    let d2 = (f(v + e)[1] - f(v - e)[1]) / (2.0 * e);
                    let fv = b.field(&c, v);
                    assert!((d1 - fv[1]).abs() < 1e-6 * (1.0 + d1.abs()));
                    assert!((d2 - fv[2]).abs() < 1e-4 * (1.0 + d2.abs()));
                }
            }
        }
        // C¹ junctions (knots of multiplicity 2): value and first derivative agree from
        // both sides, the second derivative jumps.
        for (v, s_left) in [(1.0, 3), (1.5, 4)] {
            let (l, rt) = (b.eval_in_span(s_left, v), b.eval_in_span(s_left + 1, v));
            let at = |lb: &LocalBasis, a: usize| -> f64 {
                (0..4).map(|j| c[lb.index[j]] * lb.d[a][j]).sum()
            };
            assert!((at(&l, 0) - at(&rt, 0)).abs() < 1e-13);
            assert!((at(&l, 1) - at(&rt, 1)).abs() < 1e-11);
            assert!((at(&l, 2) - at(&rt, 2)).abs() > 1e-3);
        }
    }

    #[test]
    fn patched_basis_derivatives_in_the_ends_match_finite_differences() {
        use num_dual::Dual64;
        let spans = [4, 2, 5];
        let ends = [0.0, 1.0, 1.5, 4.0];
        for (s, t) in [(3, 0.3), (4, 0.7), (6, 0.1), (2, 0.9)] {
            for k in 1..3 {
                let mut e: Vec<Dual64> = ends.iter().map(|x| Dual64::from_re(*x)).collect();
                e[k] = e[k].derivative();
                let (d, v, w) = Basis::eval_patched_at(&e, &spans, s, t);
                let at = |f: &[f64]| Basis::eval_patched_at(f, &spans, s, t);
                let eps = 1e-6;
                let (mut ep, mut em) = (ends, ends);
                ep[k] += eps;
                em[k] -= eps;
                let ((dp, vp, wp), (dm, vm, wm)) = (at(&ep), at(&em));
                assert!((v.eps - (vp - vm) / (2.0 * eps)).abs() < 1e-7);
                assert!((w.eps - (wp - wm) / (2.0 * eps)).abs() < 1e-7);
                for a in 0..3 {
                    for j in 0..4 {
                        let fd = (dp[a][j] - dm[a][j]) / (2.0 * eps);
                        assert!(
                            (d[a][j].eps - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                            "span {s} end {k} derivative {a} function {j}: {} vs {fd}",
                            d[a][j].eps
                        );
                    }
                }
            }
        }
    }
}

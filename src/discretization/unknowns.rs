//! Discretization of θ(v) and φ(v): cubic B-splines, end conditions, unknowns, and the
//! Gauss–Legendre quadrature table.
//!
//! The unknowns `x` are the free B-spline coefficients, interleaved by coefficient index
//! (θ₀, φ₀, θ₁, φ₁, …) so that the Hessian is banded. Coefficients fixed by an end
//! condition are not unknowns. With φ ≡ 0 there is no φ field at all.

use crate::discretization::bspline::{Basis, LocalBasis, DEGREE};
use crate::discretization::quadrature::{gauss_legendre, MAX_POINTS};
use crate::error::{Error, Result};

/// Weight of the locked patch's length when [`Discretization::fitted_spans`] shares the
/// spans with φ free (θ is constant there, φ smooth): a tenth, which gave the smallest
/// locked-regime force error of the φ-free paper case at n = 43 among 0.1, 0.25 and 0.4
/// (`docs/accuracy.md`).
pub(crate) const LOCKED_PATCH_WEIGHT: f64 = 0.1;

/// End conditions at v = 0 and v = H0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ends {
    /// θ = θ0 and θ_v = 0 (fused ends in rigid cylindrical supports); φ = 0.
    Clamped,
    /// θ = θ0 only (θ_v natural); φ = 0.
    Pinned,
    /// Nothing imposed: natural conditions for θ and φ.
    Free,
    /// C² periodic θ and φ (the long-mesh limit).
    Periodic,
}

impl Ends {
    /// The name used in scene files (`"clamped"`, `"pinned"`, `"free"`, `"periodic"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Ends::Clamped => "clamped",
            Ends::Pinned => "pinned",
            Ends::Free => "free",
            Ends::Periodic => "periodic",
        }
    }
    /// Smallest number of coefficients per field for which some θ coefficient is free.
    pub fn min_coefficients(&self) -> usize {
        match self {
            Ends::Clamped => 5,
            _ => 4,
        }
    }
}

/// Whether the misalignment φ is a field of the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhiMode {
    /// φ ≡ 0: the director frame is the Darboux frame (paper: "Darboux hypothesis").
    Zero,
    /// φ is a free field, relaxed at equilibrium.
    Free,
}

/// Map from the coefficients of one field to the unknowns.
#[derive(Clone, Debug)]
pub struct FieldMap {
    /// For each coefficient: its unknown index, or `None` if fixed.
    pub dof: Vec<Option<usize>>,
    /// Value of each coefficient when fixed (ignored for free ones).
    pub fixed: Vec<f64>,
}

impl FieldMap {
    /// Coefficients from the unknowns.
    pub fn coefficients(&self, x: &[f64]) -> Vec<f64> {
        self.dof
            .iter()
            .zip(&self.fixed)
            .map(|(d, f)| d.map_or(*f, |i| x[i]))
            .collect()
    }
}

/// One quadrature point: position, weight, and the local basis there.
#[derive(Clone, Copy, Debug)]
pub struct QuadPoint {
    /// Position on the reference height, $v \in [0, H_0]$ (scaled units).
    pub v: f64,
    /// Quadrature weight (the Gauss weight times half the span width).
    pub weight: f64,
    /// The non-zero basis functions and their derivatives at `v`.
    pub basis: LocalBasis,
}

/// The discretized fields and the quadrature rule.
#[derive(Clone, Debug)]
pub struct Discretization {
    /// The B-spline basis shared by θ and φ (open, or periodic for periodic ends).
    pub(crate) basis: Basis,
    /// The end conditions that fix coefficients.
    pub(crate) ends: Ends,
    /// Coefficients of θ(v) and which of them are unknowns.
    pub(crate) theta: FieldMap,
    /// Coefficients of φ(v), or `None` when φ ≡ 0 (no φ unknowns).
    pub(crate) phi: Option<FieldMap>,
    /// Number of unknowns.
    pub(crate) ndof: usize,
    /// Half-bandwidth of the Hessian in the unknowns' ordering.
    pub(crate) bandwidth: usize,
    /// Every quadrature point over the height, span by span.
    pub(crate) quad: Vec<QuadPoint>,
    /// Gauss–Legendre points per knot span (`discretization.quadrature_points`).
    pub(crate) points_per_span: usize,
    /// The lock fronts $(v_a, v_b)$ of a fitted discretization ([`Discretization::fitted`]),
    /// `None` for the uniform one.
    pub(crate) fronts: Option<[f64; 2]>,
    /// Spans of the patches $[0, v_a]$, $[v_a, v_b]$, $[v_b, H_0]$ of a fitted discretization
    /// (empty for the uniform one).
    pub(crate) patch_spans: Vec<usize>,
}

impl Discretization {
    /// The B-spline basis shared by θ and φ (open, or periodic for periodic ends).
    pub fn basis(&self) -> &Basis {
        &self.basis
    }
    /// The end conditions that fix coefficients.
    pub fn ends(&self) -> Ends {
        self.ends
    }
    /// Coefficients of θ(v) and which of them are unknowns.
    pub fn theta(&self) -> &FieldMap {
        &self.theta
    }
    /// Coefficients of φ(v), or `None` when φ ≡ 0 (no φ unknowns).
    pub fn phi(&self) -> Option<&FieldMap> {
        self.phi.as_ref()
    }
    /// Number of unknowns.
    pub fn ndof(&self) -> usize {
        self.ndof
    }
    /// Half-bandwidth of the Hessian in the unknowns' ordering.
    pub fn bandwidth(&self) -> usize {
        self.bandwidth
    }
    /// Every quadrature point over the height, span by span.
    pub fn quad(&self) -> &[QuadPoint] {
        &self.quad
    }
    /// Gauss–Legendre points per knot span (`discretization.quadrature_points`).
    pub fn points_per_span(&self) -> usize {
        self.points_per_span
    }
    /// The lock fronts $(v_a, v_b)$ of a fitted discretization ([`Discretization::fitted`]),
    /// `None` for the uniform one.
    pub fn fronts(&self) -> Option<[f64; 2]> {
        self.fronts
    }
    /// Spans of the patches $[0, v_a]$, $[v_a, v_b]$, $[v_b, H_0]$ of a fitted discretization
    /// (empty for the uniform one).
    pub fn patch_spans(&self) -> &[usize] {
        &self.patch_spans
    }
}

impl Discretization {
    /// Build the discretization of [0, `length`] with `n` coefficients per field and `q`
    /// Gauss points per span; θ is fixed to `theta0` where the ends require it.
    pub fn new(
        n: usize,
        q: usize,
        length: f64,
        ends: Ends,
        phi: PhiMode,
        theta0: f64,
    ) -> Result<Self> {
        if n < ends.min_coefficients() {
            return Err(Error::field(
                "discretization.coefficients",
                format!(
                    "{n} is too few for {} ends: at least {} are needed",
                    ends.as_str(),
                    ends.min_coefficients()
                ),
            ));
        }
        if !(1..=MAX_POINTS).contains(&q) {
            return Err(Error::field(
                "discretization.quadrature_points",
                format!("{q} is outside the supported range 1..={MAX_POINTS}"),
            ));
        }
        let basis = match ends {
            Ends::Periodic => Basis::periodic(n, length),
            _ => Basis::open(n, length),
        };
        let fixed = end_fixed_theta(n, ends, theta0);
        let (theta, phi, ndof) = interleave(&fixed, theta0, phi, ends);
        Ok(Self::assemble_table(
            basis,
            ends,
            theta,
            phi,
            ndof,
            q,
            None,
            Vec::new(),
        ))
    }

    /// The discretization fitted to one interior lock front pair $0 < v_a < v_b < H_0$:
    /// three patches $[0, v_a]$, $[v_a, v_b]$, $[v_b, H_0]$ of cubic B-splines
    /// ([`Basis::patches`]: the free patches' spans graded finer toward the fronts and the
    /// mesh ends, the locked patch uniform) with about the span budget `n − 3` of the
    /// uniform basis,
    /// θ ≡ `theta_min` on $[v_a, v_b]$ and joined there C² (the three coefficients of the
    /// free side whose functions reach a front are fixed to `theta_min`: θ = θmin,
    /// θ_v = θ_vv = 0 at the front, θ_vvv may jump as in the obstacle problem), φ joined C¹
    /// by the double knots (φ_vv may jump, as φ's Euler–Lagrange equation requires; see
    /// [`crate::path::fronts`]). The end conditions are those of `ends` (not periodic).
    #[allow(clippy::too_many_arguments)]
    pub fn fitted(
        n: usize,
        q: usize,
        length: f64,
        ends: Ends,
        phi: PhiMode,
        theta0: f64,
        theta_min: f64,
        fronts: [f64; 2],
    ) -> Result<Self> {
        let [a, b] = fronts;
        if !(a > 0.0 && b > a && b < length) {
            return Err(Error::field(
                "discretization.lock_front",
                format!("the fronts {a} .. {b} are not inside (0, {length})"),
            ));
        }
        let spans = Self::fitted_spans(n, length, phi, fronts);
        Self::fitted_with_spans(q, length, ends, phi, theta0, theta_min, fronts, spans)
    }

    /// The spans of the three patches of [`Discretization::fitted`]: the span budget
    /// `n − 3` of the uniform basis shared in proportion to the patch lengths, at least 3
    /// per free patch; with φ ≡ 0 the locked patch has one span (θ is constant there). For
    /// a point contact ($v_a = v_b$) the middle count is 0.
    pub fn fitted_spans(n: usize, length: f64, phi: PhiMode, fronts: [f64; 2]) -> [usize; 3] {
        let [a, b] = fronts;
        // φ is C¹ at the junctions (knots of multiplicity 2): one span more than the uniform
        // basis's n − 3 gives as many unknowns as φ joined C⁰ with n − 3 spans had.
        let extra = usize::from(phi == PhiMode::Free && a != b);
        let budget = n.saturating_sub(DEGREE).max(8) + extra;
        let min_free = 3;
        let lens = [a, b - a, length - b];
        if a == b {
            // Point contact: two patches.
            let m1 =
                ((budget as f64 * a / length).round() as usize).clamp(min_free, budget - min_free);
            return [m1, 0, budget - m1];
        }
        if phi == PhiMode::Zero {
            let free = budget - 1;
            let m1 = ((free as f64 * lens[0] / (lens[0] + lens[2])).round() as usize)
                .clamp(min_free, free - min_free);
            [m1, 1, free - m1]
        } else {
            // With θ constant, φ is smooth on the locked patch: its length counts a quarter.
            let w = LOCKED_PATCH_WEIGHT;
            let eff = lens[0] + w * lens[1] + lens[2];
            let m1 = ((budget as f64 * lens[0] / eff).round() as usize).max(min_free);
            let m3 = ((budget as f64 * lens[2] / eff).round() as usize).max(min_free);
            let m2 = budget.saturating_sub(m1 + m3).max(1);
            [m1, m2, m3]
        }
    }

    /// [`Discretization::fitted`] with the patch spans given.
    #[allow(clippy::too_many_arguments)]
    pub fn fitted_with_spans(
        q: usize,
        length: f64,
        ends: Ends,
        phi: PhiMode,
        theta0: f64,
        theta_min: f64,
        fronts: [f64; 2],
        spans: [usize; 3],
    ) -> Result<Self> {
        let [a, b] = fronts;
        if ends == Ends::Periodic {
            return Err(Error::field(
                "discretization.lock_front",
                "\"fitted\" needs open ends, not periodic ones".to_string(),
            ));
        }
        if !(1..=MAX_POINTS).contains(&q) {
            return Err(Error::field(
                "discretization.quadrature_points",
                format!("{q} is outside the supported range 1..={MAX_POINTS}"),
            ));
        }
        // spans[1] == 0: point contact at v_a = v_b.
        let point = spans[1] == 0;
        let ordered = if point { b == a } else { b > a };
        if !(a > 0.0 && ordered && b < length) || spans[0] < 3 || spans[2] < 3 {
            return Err(Error::field(
                "discretization.lock_front",
                format!("the fronts {a} .. {b} or the patch spans {spans:?} are not admissible"),
            ));
        }
        let basis = if point {
            Basis::patches(&[0.0, a, length], &[spans[0], spans[2]])
        } else {
            Basis::patches(&[0.0, a, b, length], &spans)
        };
        let nc = basis.len();
        let mut theta_fixed = end_fixed_theta(nc, ends, theta0);
        // The knot index i of a span (its basis functions are i − 3 ..= i).
        let knot = |s: usize| basis.eval_in_span(s, basis.span_bounds(s).0).index[3];
        // Interval: θ = θmin, θ_v = θ_vv = 0 at the fronts from the free sides (the three
        // coefficients of the last span before v_a whose functions reach it, likewise after
        // v_b) and θ ≡ θmin between; point contact: θ = θmin, θ_v = 0 at the double knot
        // (two coefficients), θ_vv free on either side.
        let (lo, hi) = if point {
            let i = knot(spans[0] - 1);
            (i - 1, i)
        } else {
            (knot(spans[0] - 1) - 2, knot(spans[0] + spans[1]) - 1)
        };
        for f in &mut theta_fixed[lo..=hi] {
            *f = Some(theta_min);
        }
        let (theta, phi, ndof) = interleave(&theta_fixed, theta0, phi, ends);
        Ok(Self::assemble_table(
            basis,
            ends,
            theta,
            phi,
            ndof,
            q,
            Some(fronts),
            spans.to_vec(),
        ))
    }

    /// The quadrature table and the bandwidth of a discretization.
    #[allow(clippy::too_many_arguments)]
    fn assemble_table(
        basis: Basis,
        ends: Ends,
        theta: FieldMap,
        phi: Option<FieldMap>,
        ndof: usize,
        q: usize,
        fronts: Option<[f64; 2]>,
        patch_spans: Vec<usize>,
    ) -> Self {
        let (gx, gw) = gauss_legendre(q);
        let h = basis.span_width();
        let mut quad = Vec::with_capacity(basis.spans() * q);
        for s in 0..basis.spans() {
            let (lo, hi) = basis.span_bounds(s);
            for (x, w) in gx.iter().zip(&gw) {
                // The uniform basis keeps its historical rounding.
                let (v, weight) = if basis.is_patched() {
                    (lo + 0.5 * (x + 1.0) * (hi - lo), 0.5 * (hi - lo) * w)
                } else {
                    ((s as f64 + 0.5 * (x + 1.0)) * h, 0.5 * h * w)
                };
                quad.push(QuadPoint {
                    v,
                    weight,
                    basis: basis.eval(v),
                });
            }
        }
        let mut d = Discretization {
            basis,
            ends,
            theta,
            phi,
            ndof,
            bandwidth: 0,
            quad,
            points_per_span: q,
            fronts,
            patch_spans,
        };
        d.bandwidth = d
            .quad
            .iter()
            .map(|p| {
                let dofs = d.local_dofs(&p.basis);
                let mut lo = usize::MAX;
                let mut hi = 0;
                for i in dofs.iter().flatten() {
                    lo = lo.min(*i);
                    hi = hi.max(*i);
                }
                hi.saturating_sub(lo)
            })
            .max()
            .unwrap_or(0);
        d
    }

    /// Number of coefficients per field.
    pub fn coefficients(&self) -> usize {
        self.basis.len()
    }

    /// Unknown indices of the θ (first 4) and φ (last 4) coefficients active at a point.
    pub fn local_dofs(&self, b: &LocalBasis) -> [Option<usize>; 8] {
        let mut out = [None; 8];
        for k in 0..4 {
            out[k] = self.theta.dof[b.index[k]];
            if let Some(p) = &self.phi {
                out[4 + k] = p.dof[b.index[k]];
            }
        }
        out
    }

    /// θ coefficients from the unknowns.
    pub fn theta_coefficients(&self, x: &[f64]) -> Vec<f64> {
        self.theta.coefficients(x)
    }

    /// φ coefficients from the unknowns (zeros when φ ≡ 0).
    pub fn phi_coefficients(&self, x: &[f64]) -> Vec<f64> {
        match &self.phi {
            Some(p) => p.coefficients(x),
            None => vec![0.0; self.coefficients()],
        }
    }

    /// Unknowns of the uniform state θ ≡ `theta`, φ ≡ 0 (where the ends allow it).
    pub fn uniform_state(&self, theta: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.ndof];
        for i in self.theta.dof.iter().flatten() {
            x[*i] = theta;
        }
        x
    }

    /// Whether unknown `i` is a θ coefficient.
    pub fn is_theta_dof(&self) -> Vec<bool> {
        let mut out = vec![false; self.ndof];
        for i in self.theta.dof.iter().flatten() {
            out[*i] = true;
        }
        out
    }
}

/// The θ coefficients fixed by the end conditions (to `theta0`) of a basis of `n`
/// coefficients: θ and θ_v at clamped ends, θ at pinned ones.
fn end_fixed_theta(n: usize, ends: Ends, theta0: f64) -> Vec<Option<f64>> {
    let mut fixed = vec![None; n];
    let at: &[usize] = match ends {
        Ends::Clamped => &[0, 1, n - 2, n - 1],
        Ends::Pinned => &[0, n - 1],
        Ends::Free | Ends::Periodic => &[],
    };
    for &k in at {
        fixed[k] = Some(theta0);
    }
    fixed
}

/// The unknowns of a basis: every θ coefficient not fixed in `theta_fixed` and, with φ
/// free, every φ coefficient except the end ones of clamped and pinned ends (φ = 0
/// there), interleaved by coefficient index (θ₀, φ₀, θ₁, φ₁, …) so that the Hessian is
/// banded (`theta0` stands in the map for the free θ coefficients). Returns the θ and φ
/// maps and the number of unknowns.
fn interleave(
    theta_fixed: &[Option<f64>],
    theta0: f64,
    phi: PhiMode,
    ends: Ends,
) -> (FieldMap, Option<FieldMap>, usize) {
    let n = theta_fixed.len();
    let phi_end_fixed = matches!(ends, Ends::Clamped | Ends::Pinned);
    let mut ndof = 0;
    let mut tdof = vec![None; n];
    let mut pdof = vec![None; n];
    for k in 0..n {
        if theta_fixed[k].is_none() {
            tdof[k] = Some(ndof);
            ndof += 1;
        }
        if phi == PhiMode::Free && !(phi_end_fixed && (k == 0 || k == n - 1)) {
            pdof[k] = Some(ndof);
            ndof += 1;
        }
    }
    let theta = FieldMap {
        dof: tdof,
        fixed: theta_fixed.iter().map(|f| f.unwrap_or(theta0)).collect(),
    };
    let phi = (phi == PhiMode::Free).then(|| FieldMap {
        dof: pdof,
        fixed: vec![0.0; n],
    });
    (theta, phi, ndof)
}

/// How the lock fronts are discretized (`[discretization] lock_front`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LockFront {
    /// Knots fitted to the lock fronts (`crate::path::fronts`).
    #[default]
    Fitted,
    /// Bounds on the B-spline coefficients of uniform knots (the paper's formulation).
    CoefficientBounds,
}

impl LockFront {
    /// The name used in scene files.
    pub fn as_str(&self) -> &'static str {
        match self {
            LockFront::Fitted => "fitted",
            LockFront::CoefficientBounds => "coefficient_bounds",
        }
    }
}

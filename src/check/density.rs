//! The density's check ([`density`]): its contract at $\Delta u = 0$ and its derivatives up
//! to the third at sample strains.

use super::judge::{judge, judge_values, Candidate, Tolerance, DEFAULT_STEP, STEP_FACTORS};
use super::report::{Condition, DensityReport};
use crate::model::energy::{EnergyDensity, Stiffness};
use crate::model::registry::parametric_gap;
use num_dual::HyperHyperDual64;

/// The largest relative gap allowed between [`EnergyDensity::parametric_density`] and
/// [`EnergyDensity::density`] (written once, they agree to round-off).
const PARAMETRIC_LIMIT: f64 = 1e-10;

/// The contract condition that [`EnergyDensity::parametric_density`] at the density's own
/// stiffnesses and parameters is [`EnergyDensity::density`], from the largest relative gap
/// `gap` of their values and gradients.
fn parametric_condition(gap: f64) -> Condition {
    Condition {
        what: "parametric_density = density at its own stiffnesses and parameters (largest relative gap, value and gradient)".into(),
        value: gap,
        limit: PARAMETRIC_LIMIT,
        holds: gap <= PARAMETRIC_LIMIT,
    }
}

pub(crate) use crate::model::energy::w_hessian;

/// $\partial^3 W/\partial\Delta u_a\partial\Delta u_b\partial\Delta u_c$ and the value, from
/// one hyper-hyper-dual evaluation (the number type of [`crate::path::sensitivity`]).
fn w_third<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    du: [f64; 3],
    a: usize,
    b: usize,
    c: usize,
) -> (f64, f64) {
    let e = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let y: [HyperHyperDual64; 3] = std::array::from_fn(|i| {
        HyperHyperDual64::new(du[i], e(i, a), e(i, b), e(i, c), 0.0, 0.0, 0.0, 0.0)
    });
    let r = w.density(y, k);
    (r.re, r.eps1eps2eps3)
}

/// `du` moved by `h` along strain `c`.
fn shift(du: [f64; 3], c: usize, h: f64) -> [f64; 3] {
    let mut y = du;
    y[c] += h;
    y
}

const DU: [&str; 3] = ["Δu1", "Δu2", "Δu3"];

/// Deterministic sample strains: three random directions at each of the magnitudes
/// 0.01, 0.1 and 0.5 (scaled units, strains × R0).
pub fn sample_strains() -> Vec<[f64; 3]> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut out = Vec::new();
    for m in [0.01, 0.1, 0.5] {
        for _ in 0..3 {
            out.push([m * next(), m * next(), m * next()]);
        }
    }
    out
}

/// The density's contract and its derivatives up to the third at Δu = 0 and at `points`,
/// with the default step and tolerance. The strain deviations and the stiffnesses `k` are
/// in the density's units: the solver's for the density of a problem (`p.density`, a
/// [`crate::model::scaled::Scaled`] view; [`sample_strains`] are of that size), SI for a
/// density as written (Δu in 1/m, `k` in N m²).
pub fn density<W: EnergyDensity>(w: &W, k: &Stiffness, points: &[[f64; 3]]) -> DensityReport {
    density_with(w, k, points, DEFAULT_STEP, Tolerance::default())
}

/// [`density`] with a chosen base step and tolerance.
pub fn density_with<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    points: &[[f64; 3]],
    step: f64,
    tol: Tolerance,
) -> DensityReport {
    let mut pts = vec![[0.0; 3]];
    pts.extend(points.iter().filter(|p| p.iter().all(|v| v.is_finite())));
    let mut contract = contract_at_zero(w, k);

    // A density that opts in to the sensitivities: its parametric form is W.
    if let Some(gap) = parametric_gap(w, k, &pts) {
        contract.push(parametric_condition(gap));
    }

    contract.push(parts_condition(w, k, &pts));

    let steps: Vec<f64> = STEP_FACTORS.iter().map(|f| f * step).collect();
    let mut cands = DensityCandidates::default();
    for (p, &du) in pts.iter().enumerate() {
        cands.add_point(w, k, p, du, &steps);
    }
    DensityReport {
        name: w.name(),
        points: pts,
        contract,
        quantities: [
            judge_values("W", cands.values, tol),
            judge("dW", cands.first, &steps, tol),
            judge("d2W", cands.second, &steps, tol),
            judge("d3W", cands.third, &steps, tol),
        ],
    }
}

/// The contract at 0 ([`crate::model::energy::ZeroState::conditions`], the same
/// conditions a scene is refused on when it is resolved): W(0) = 0, ∇W(0) = 0 and the
/// Hessian at 0 symmetric and positive definite.
fn contract_at_zero<W: EnergyDensity>(w: &W, k: &Stiffness) -> Vec<Condition> {
    crate::model::energy::ZeroState::of(w, k)
        .conditions()
        .into_iter()
        .map(|(what, value, limit, holds)| Condition {
            what: what.into(),
            value,
            limit,
            holds,
        })
        .collect()
}

/// The parts: one per name, summing to W at every point of `pts`.
fn parts_condition<W: EnergyDensity>(w: &W, k: &Stiffness, pts: &[[f64; 3]]) -> Condition {
    let names = w.part_names();
    let mut worst_sum: f64 = 0.0;
    let mut count_ok = true;
    for du in pts {
        let parts = w.parts(*du, k);
        count_ok &= parts.len() == names.len();
        let total = w.density(*du, k);
        let sum: f64 = parts.iter().sum();
        let size = parts.iter().map(|p| p.abs()).sum::<f64>().max(total.abs());
        if size > 0.0 || sum != total {
            worst_sum = worst_sum.max((sum - total).abs() / size.max(1e-300));
        }
    }
    Condition {
        what: format!(
            "parts {} sum to W (largest |Σ parts − W| / |W|)",
            names.join(", ")
        ),
        value: if count_ok { worst_sum } else { f64::INFINITY },
        limit: 1e-12,
        holds: count_ok && worst_sum <= 1e-12,
    }
}

/// The entries of the density's four quantities, gathered point by point.
#[derive(Default)]
struct DensityCandidates {
    /// W two ways: (where, the dual value, the `f64` value, the size).
    values: Vec<(String, f64, f64, f64)>,
    /// First derivatives against differences of `f64` values.
    first: Vec<Candidate>,
    /// Second derivatives against differences of AD gradients.
    second: Vec<Candidate>,
    /// Third derivatives against differences of AD Hessians.
    third: Vec<Candidate>,
}

impl DensityCandidates {
    /// The entries at the strain point `du` (number `p`): the value two ways (dual and
    /// hyper-hyper-dual against `f64`) and every first, second and third derivative.
    fn add_point<W: EnergyDensity>(
        &mut self,
        w: &W,
        k: &Stiffness,
        p: usize,
        du: [f64; 3],
        steps: &[f64],
    ) {
        let (v2, g, hs) = w_hessian(w, k, du);
        let v64 = w.density(du, k);
        let at = format!("[{:.3e}, {:.3e}, {:.3e}]", du[0], du[1], du[2]);
        self.values.push((
            format!("f64 vs dual2 at Δu = {at}"),
            v2,
            v64,
            v64.abs().max(v2.abs()),
        ));
        let gmax = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let hmax = hs.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for c in 0..3 {
            let fd = differences_along(w, k, du, c, steps, v64);
            self.first.push(Candidate {
                i: p,
                j: c,
                at: format!("∂W/∂{} at Δu = {at}", DU[c]),
                ad: g[c],
                fd: fd.first,
                magnitude: fd.magnitude,
                slope: gmax,
            });
            for a in 0..3 {
                self.second.push(Candidate {
                    i: p,
                    j: 3 * a + c,
                    at: format!("∂²W/∂{}∂{} at Δu = {at}", DU[a], DU[c]),
                    ad: hs[a][c],
                    fd: fd.second.iter().map(|d| Some(d[a])).collect(),
                    magnitude: gmax,
                    slope: hmax,
                });
                for b in a..3 {
                    let (_, d3) = w_third(w, k, du, a, b, c);
                    self.third.push(Candidate {
                        i: p,
                        j: 9 * a + 3 * b + c,
                        at: format!("∂³W/∂{}∂{}∂{} at Δu = {at}", DU[a], DU[b], DU[c]),
                        ad: d3,
                        fd: fd.third.iter().map(|d| Some(d[a][b])).collect(),
                        magnitude: hmax,
                        slope: 0.0,
                    });
                }
            }
        }
        // The value in the third-order number type, too.
        let (v3, _) = w_third(w, k, du, 0, 0, 0);
        self.values.push((
            format!("f64 vs hyper-hyper-dual at Δu = {at}"),
            v3,
            v64,
            v64.abs().max(v3.abs()),
        ));
    }
}

/// Central differences along $\Delta u_c$ at each step of a sweep.
struct Differences {
    /// Of the `f64` values (first derivatives).
    first: Vec<Option<f64>>,
    /// Of the AD gradients (second derivatives, row a).
    second: Vec<[f64; 3]>,
    /// Of the AD Hessians (third derivatives, entry (a, b)).
    third: Vec<[[f64; 3]; 3]>,
    /// The largest |W| among the differenced values (and at Δu itself).
    magnitude: f64,
}

/// Central differences of W, its AD gradient and its AD Hessian along strain `c` at
/// `du`, at each of `steps`; `v64` is W(Δu) in `f64`.
fn differences_along<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    du: [f64; 3],
    c: usize,
    steps: &[f64],
    v64: f64,
) -> Differences {
    // First derivatives from f64 values; second from AD gradients; third from AD
    // Hessians, all along Δu_c.
    let mut fd1 = Vec::new();
    let mut fd2 = Vec::new();
    let mut fd3 = Vec::new();
    let mut m1: f64 = v64.abs();
    for &h in steps {
        let (wp, wm) = (
            w.density(shift(du, c, h), k),
            w.density(shift(du, c, -h), k),
        );
        m1 = m1.max(wp.abs()).max(wm.abs());
        fd1.push(Some((wp - wm) / (2.0 * h)));
        let (_, gp, hp) = w_hessian(w, k, shift(du, c, h));
        let (_, gm, hm) = w_hessian(w, k, shift(du, c, -h));
        fd2.push(std::array::from_fn::<f64, 3, _>(|a| {
            (gp[a] - gm[a]) / (2.0 * h)
        }));
        fd3.push(std::array::from_fn::<[f64; 3], 3, _>(|a| {
            std::array::from_fn(|b| (hp[a][b] - hm[a][b]) / (2.0 * h))
        }));
    }
    Differences {
        first: fd1,
        second: fd2,
        third: fd3,
        magnitude: m1,
    }
}

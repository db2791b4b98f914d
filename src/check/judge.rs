//! How an entry is judged against finite differences: the step sweep ([`STEP_FACTORS`]
//! times the base step), the [`Tolerance`] and the allowance rule of the module docs of
//! [`crate::check`].

use super::report::{Entry, QuantityCheck};

/// How many worst entries are kept per quantity.
pub const KEEP_WORST: usize = 5;

/// Default finite-difference step (scaled units; θ and φ are in radians): the step sweep
/// is [`STEP_FACTORS`] times it.
pub const DEFAULT_STEP: f64 = 1e-5;

/// The step sweep, as multiples of the base step (each a quarter of the one before).
pub const STEP_FACTORS: [f64; 6] = [256.0, 64.0, 16.0, 4.0, 1.0, 0.25];

pub(crate) const EPS: f64 = f64::EPSILON;

/// How strictly entries are judged (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance $r$ on top of the finite-difference error estimates.
    pub relative: f64,
    /// Safety factor $c_\text{noise}$ on the round-off estimate $\epsilon M/s$.
    pub noise: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            relative: 1e-6,
            noise: 50.0,
        }
    }
}

/// One entry to judge: its exact value, its finite differences along the step sweep
/// (`None` where a neighbour was not admissible) and the size $M$ of the differenced terms.
pub(crate) struct Candidate {
    pub(crate) i: usize,
    pub(crate) j: usize,
    pub(crate) at: String,
    pub(crate) ad: f64,
    pub(crate) fd: Vec<Option<f64>>,
    pub(crate) magnitude: f64,
    /// The growth of the differenced terms per unit step (the terms at $x \pm s e_j$ are
    /// larger by about $s$ times it), which adds $c_\text{noise}\epsilon$ times it.
    pub(crate) slope: f64,
}

/// Judge each candidate at its best step of the sweep `steps` by the allowance rule of the
/// module docs of [`crate::check`]: the quantity `name` with its failures and the
/// [`KEEP_WORST`] worst entries.
pub(crate) fn judge(
    name: &'static str,
    cands: Vec<Candidate>,
    steps: &[f64],
    tol: Tolerance,
) -> QuantityCheck {
    let scale = cands.iter().map(|c| c.ad.abs()).fold(0.0, f64::max);
    let floor = (1e-8 * scale).max(1e-300);
    let mut all: Vec<Entry> = Vec::with_capacity(cands.len());
    let mut max_relative: f64 = 0.0;
    for c in cands {
        // (ratio, fd, step, allowance) at the best step.
        let mut best: Option<(f64, f64, f64, f64)> = None;
        for s in 1..steps.len() {
            let (Some(fd), Some(fd_coarse)) = (c.fd[s], c.fd[s - 1]) else {
                continue;
            };
            let allowance = tol.noise * EPS * (c.magnitude / steps[s] + c.slope)
                + (fd - fd_coarse).abs()
                + tol.relative * c.ad.abs().max(fd.abs())
                + EPS * scale;
            let err = (c.ad - fd).abs();
            let ratio = if !(c.ad.is_finite() && fd.is_finite()) {
                f64::INFINITY
            } else if err == 0.0 {
                0.0
            } else {
                err / allowance.max(1e-300)
            };
            if best.is_none_or(|b| ratio < b.0) {
                best = Some((ratio, fd, steps[s], allowance));
            }
        }
        let (ratio, fd, step, allowance) = best.unwrap_or((f64::INFINITY, f64::NAN, 0.0, 0.0));
        let relative_error = if c.ad.is_finite() && fd.is_finite() {
            (c.ad - fd).abs() / c.ad.abs().max(fd.abs()).max(floor)
        } else {
            f64::INFINITY
        };
        max_relative = max_relative.max(relative_error);
        all.push(Entry {
            i: c.i,
            j: c.j,
            at: c.at,
            ad: c.ad,
            fd,
            step,
            allowance,
            ratio,
            relative_error,
        });
    }
    let entries = all.len();
    let failures = all
        .iter()
        .filter(|e| e.ratio.is_nan() || e.ratio > 1.0)
        .count();
    all.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    all.truncate(KEEP_WORST);
    QuantityCheck {
        name,
        scale,
        entries,
        failures,
        max_relative,
        worst: all,
    }
}

/// A value computed two ways (no step): allowed $c_\text{noise}\epsilon M + r|v|$.
pub(crate) fn judge_values(
    name: &'static str,
    cands: Vec<(String, f64, f64, f64)>,
    tol: Tolerance,
) -> QuantityCheck {
    let cands = cands
        .into_iter()
        .enumerate()
        .map(|(i, (at, ad, other, m))| Candidate {
            i,
            j: i,
            at,
            ad,
            // Two identical "steps" give a zero truncation estimate; the step 1 makes the
            // round-off term c ε M.
            fd: vec![Some(other), Some(other)],
            magnitude: m,
            slope: 0.0,
        })
        .collect();
    let mut q = judge(name, cands, &[1.0, 1.0], tol);
    for e in &mut q.worst {
        e.step = 0.0;
    }
    q
}

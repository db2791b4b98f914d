//! Snap-through detection under force control.
//!
//! Force control minimizes $E + F(h - H_0)$; every solution it returns is a stable
//! equilibrium, but where the displacement-controlled path has a limit point (the free-φ
//! plateau, where the tangent stiffness turns negative) the next force level has no
//! equilibrium on the same branch, and the minimizer jumps to another one. That jump is
//! real (a dead load snaps), but reporting it as a continuous path would be wrong. Each new
//! level is therefore compared with the previous one in two ways:
//!
//! 1. the jump in displacement against the tangent compliances
//!    $c = \nabla h^\top K^{-1}\nabla h$ at both levels ($K$ the Hessian of $E - \lambda h$
//!    on the free unknowns): on a continuous stable branch $|\Delta\delta| \le
//!    |\Delta F|\max(c_0, c_1)$ up to curvature;
//! 2. the displacement-controlled equilibrium at the middle displacement: on a continuous
//!    branch its force lies between the two levels' forces and its tangent stiffness
//!    $1/c$ is positive.
//!
//! Either failing stops the path with [`Error::Snap`] naming the level.

use crate::assembly::BraidProblem;
use crate::continuation::PathPoint;
use crate::energy::EnergyDensity;
use crate::error::Error;
use crate::linalg::dot;
use crate::solver::{solve_constrained, ConstrainedProblem, Settings};
use crate::units::Scales;

/// Tangent compliance $d\delta/dF = \nabla h^\top K^{-1} \nabla h$ at an equilibrium `x`
/// with multiplier `lambda` (= −F), on the unknowns not held by an active bound, and the
/// number of negative eigenvalues of $K$ there. `None` if $K$ is singular or the point is
/// outside the domain.
pub fn compliance<W: EnergyDensity>(
    p: &BraidProblem<W>,
    x: &[f64],
    lambda: f64,
) -> Option<(f64, usize)> {
    let d = p.assemble(x, lambda)?;
    let (lo, hi) = p.bounds();
    let free: Vec<usize> = (0..x.len())
        .filter(|&i| {
            let g = d.grad_f[i] - lambda * d.grad_c[i];
            let span = 1e-10 * (1.0 + x[i].abs());
            let at_lo = x[i] <= lo[i] + span && g >= 0.0;
            let at_hi = x[i] >= hi[i] - span && g <= 0.0;
            !(at_lo || at_hi)
        })
        .collect();
    if free.is_empty() {
        return Some((0.0, 0));
    }
    let k = d.hess.restrict(&free);
    let gh: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
    let f = k.ldlt()?;
    let c = dot(&gh, &f.solve(&gh));
    c.is_finite().then_some((c, f.negative))
}

/// Per-path state of the snap check (see the module docs).
pub struct SnapCheck<'a, W> {
    problem: &'a BraidProblem<W>,
    settings: Settings,
    scales: Scales,
    /// Compliance at each accepted level.
    compliances: Vec<Option<f64>>,
}

impl<'a, W: EnergyDensity> SnapCheck<'a, W> {
    pub fn new(problem: &'a BraidProblem<W>, settings: &Settings, scales: &Scales) -> Self {
        SnapCheck {
            problem,
            settings: *settings,
            scales: *scales,
            compliances: Vec::new(),
        }
    }

    fn compliance_of(&self, pt: &PathPoint) -> Option<f64> {
        compliance(self.problem, &pt.x, -pt.force)
            .filter(|(_, neg)| *neg == 0)
            .map(|(c, _)| c)
    }

    /// Check a new level against the accepted ones; `Some` stops the path.
    pub fn check(&mut self, accepted: &[PathPoint], new: &PathPoint) -> Option<Error> {
        let c1 = self.compliance_of(new);
        let Some(prev) = accepted.last() else {
            self.compliances.push(c1);
            return None;
        };
        let c0 = self.compliances.last().copied().flatten();
        let p = self.problem;
        let h0 = p.disc.basis.length();
        let df = new.force - prev.force;
        let dd = new.displacement - prev.displacement;
        let mm = self.scales.length * 1e3;
        let n = self.scales.force();
        let mut reason = None;
        // 1. Jump against the tangent compliances.
        if let (Some(a), Some(b)) = (c0, c1) {
            let predicted = df.abs() * a.max(b);
            if dd.abs() > 4.0 * predicted + 1e-6 * h0 {
                reason = Some(format!(
                    "the displacement jumped by {:.4} mm where the tangent compliance predicts at most {:.4} mm",
                    dd * mm,
                    predicted * mm
                ));
            }
        }
        // 2. The displacement-controlled equilibrium halfway.
        if reason.is_none() && dd.abs() > 1e-9 * h0 {
            let dm = 0.5 * (prev.displacement + new.displacement);
            let xm: Vec<f64> = prev
                .x
                .iter()
                .zip(&new.x)
                .map(|(a, b)| 0.5 * (a + b))
                .collect();
            let lm = -0.5 * (prev.force + new.force);
            if let Ok(sol) = solve_constrained(p, &xm, lm, h0 - dm, &self.settings) {
                let fm = -sol.lambda;
                let (flo, fhi) = (prev.force.min(new.force), prev.force.max(new.force));
                let tol = 1e-6 * flo.abs().max(fhi.abs()).max(1e-12);
                let negative =
                    compliance(p, &sol.x, sol.lambda).is_some_and(|(c, neg)| c < 0.0 && neg > 0);
                if negative {
                    reason = Some(format!(
                        "the displacement-controlled equilibrium at δ = {:.4} mm has negative tangent stiffness",
                        dm * mm
                    ));
                } else if fm < flo - tol || fm > fhi + tol {
                    reason = Some(format!(
                        "the displacement-controlled force at δ = {:.4} mm is {:.6} N, outside [{:.6}, {:.6}] N",
                        dm * mm,
                        fm * n,
                        flo * n,
                        fhi * n
                    ));
                }
            }
        }
        match reason {
            Some(r) => Some(Error::Snap {
                level: new.level,
                reason: format!(
                    "between level {} (F = {:.6} N, δ = {:.4} mm) and level {} (F = {:.6} N, δ = {:.4} mm) {r}; \
                     the path has a limit point (negative stiffness) there and the force-controlled solution \
                     at level {} lies on another branch; use displacement control through this range",
                    prev.level,
                    prev.force * n,
                    prev.displacement * mm,
                    new.level,
                    new.force * n,
                    new.displacement * mm,
                    new.level
                ),
            }),
            None => {
                self.compliances.push(c1);
                None
            }
        }
    }
}

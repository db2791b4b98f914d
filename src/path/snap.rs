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
//!    on the free unknowns): on a continuous stable branch $|\Delta\delta| \lesssim
//!    |\Delta F|\max(c_0, c_1)$;
//! 2. if the jump is larger, the displacement-controlled path between the two levels is
//!    followed in a few steps: on a continuous stable branch its force rises monotonically
//!    from one level's force to the other's, with positive tangent stiffness $1/c$.
//!
//! A failure of 2. (or of its solves) stops the path with [`Error::Snap`] naming the level.

use crate::error::Error;
use crate::path::continuation::{describe, Load, PathPoint, PathProblem};
use crate::solver::kkt::BandedKkt;
use crate::solver::{active_set, solve_constrained, ConstrainedProblem, Memo, Settings};
use crate::units::Scales;

/// Tangent compliance $d\delta/dF = \nabla h^\top K^{-1} \nabla h$ at an equilibrium `x`
/// with multiplier `lambda` (= −F), on the unknowns not held by an active bound, and the
/// number of negative eigenvalues of $K$ there ([`crate::solver::kkt::BandedKkt`]; the
/// held bounds by [`crate::solver::active_set::held`] with threshold 0). `None` if $K$ is
/// singular or the point is outside the domain.
pub(crate) fn compliance<P: ConstrainedProblem>(
    p: &P,
    x: &[f64],
    lambda: f64,
) -> Option<(f64, usize)> {
    let d = p.derivatives(x, lambda)?;
    let (lo, hi) = p.bounds();
    let g: Vec<f64> = (0..x.len())
        .map(|i| d.grad_f[i] - lambda * d.grad_c[i])
        .collect();
    let free = active_set::not_held(x, lo, hi, &g, 0.0);
    if free.is_empty() {
        return Some((0.0, 0));
    }
    let k = d.hess.restrict(&free);
    let gh: Vec<f64> = free.iter().map(|&i| d.grad_c[i]).collect();
    let kkt = BandedKkt::new(&k, gh)?;
    let c = kkt.compliance();
    c.is_finite().then_some((c, kkt.negative_eigenvalues()))
}

/// Samples of the displacement-controlled path between two suspicious levels.
const SAMPLES: usize = 8;

/// How often the step to a sample that does not converge directly is halved.
const MAX_SAMPLE_HALVINGS: u32 = 5;

/// Per-path state of the snap check (see the module docs).
pub(crate) struct SnapCheck<'a, P> {
    problem: Memo<&'a P>,
    settings: Settings,
    scales: Scales,
    /// Compliance at each accepted level.
    compliances: Vec<Option<f64>>,
}

impl<'a, P: PathProblem> SnapCheck<'a, P> {
    /// A check for one force-controlled path of `problem` (`scales` word the messages in
    /// mm and N).
    pub(crate) fn new(problem: &'a P, settings: &Settings, scales: &Scales) -> Self {
        SnapCheck {
            problem: Memo::new(problem),
            settings: *settings,
            scales: *scales,
            compliances: Vec::new(),
        }
    }

    fn compliance_of(&self, pt: &PathPoint) -> Option<f64> {
        compliance(&self.problem, &pt.x, -pt.force)
            .filter(|(_, neg)| *neg == 0)
            .map(|(c, _)| c)
    }

    /// Check a new level against the accepted ones; `Some` stops the path.
    pub(crate) fn check(&mut self, accepted: &[PathPoint], new: &PathPoint) -> Option<Error> {
        let c1 = self.compliance_of(new);
        let Some(prev) = accepted.last() else {
            self.compliances.push(c1);
            return None;
        };
        let c0 = self.compliances.last().copied().flatten();
        let p = &self.problem;
        let h0 = p.reference_height();
        let df = new.force - prev.force;
        let dd = new.displacement - prev.displacement;
        let mm = self.scales.length * 1e3;
        let n = self.scales.force();
        let mut reason = None;
        // 1. Is the jump explained by the tangent compliances at both ends?
        let explained = match (c0, c1) {
            (Some(a), Some(b)) => dd.abs() <= 1.25 * df.abs() * a.max(b) + 1e-9 * h0,
            _ => false,
        };
        // 2. If not, follow the displacement-controlled path between the two levels: on a
        //    continuous stable branch its force rises monotonically from F_k to F_{k+1}.
        if !explained && dd.abs() > 1e-9 * h0 {
            let (flo, fhi) = (prev.force.min(new.force), prev.force.max(new.force));
            let tol = 1e-6 * flo.abs().max(fhi.abs()).max(1e-12);
            let mut x = prev.x.clone();
            let mut lambda = -prev.force;
            let mut last_f = prev.force;
            let mut d_at = prev.displacement;
            for j in 1..SAMPLES {
                let dj = prev.displacement + dd * j as f64 / SAMPLES as f64;
                // A sample too far from the last one for a direct solve is approached in
                // halved steps (a failed solve there is no evidence of a limit point).
                let mut solved = solve_constrained(p, &x, lambda, h0 - dj, &self.settings);
                let mut halvings = 0;
                while solved.is_err() && halvings < MAX_SAMPLE_HALVINGS {
                    halvings += 1;
                    let parts = 1usize << halvings;
                    let (mut xs, mut ls) = (x.clone(), lambda);
                    for i in 1..=parts {
                        let di = d_at + (dj - d_at) * i as f64 / parts as f64;
                        match solve_constrained(p, &xs, ls, h0 - di, &self.settings) {
                            Ok(sol) if i == parts => {
                                solved = Ok(sol);
                                break;
                            }
                            Ok(sol) => {
                                xs = sol.x;
                                ls = sol.lambda;
                            }
                            Err(_) => break,
                        }
                    }
                }
                d_at = dj;
                match solved {
                    Err(e) => {
                        reason = Some(format!(
                            "the displacement jumped by {:.4} mm, more than the tangent compliance explains, \
                             and the displacement-controlled path between could not be followed at δ = {:.4} mm ({e})",
                            dd * mm,
                            dj * mm,
                            e = describe(&e, &Load::Displacement(dj))
                        ));
                        break;
                    }
                    Ok(sol) => {
                        let fj = -sol.lambda;
                        let negative = compliance(p, &sol.x, sol.lambda)
                            .is_some_and(|(c, neg)| c < 0.0 && neg > 0);
                        let backwards = (fj - last_f) * df.signum() < -tol;
                        if negative || backwards || fj < flo - tol || fj > fhi + tol {
                            reason = Some(format!(
                                "the displacement jumped by {:.4} mm; on the displacement-controlled path between, \
                                 F = {:.6} N at δ = {:.4} mm{}",
                                dd * mm,
                                fj * n,
                                dj * mm,
                                if negative || backwards {
                                    " with negative tangent stiffness"
                                } else {
                                    ", outside the two levels' forces"
                                }
                            ));
                            break;
                        }
                        last_f = fj;
                        lambda = sol.lambda;
                        x = sol.x;
                    }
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

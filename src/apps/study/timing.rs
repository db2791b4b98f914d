//! The time of one Newton step as the study measures it, on its own (the fastest of many
//! repeats), for the cost exponent of its report.

use super::*;

/// Wall time of one Newton step at `n` coefficients and `q` points per span: the model
/// (value, gradient, banded Hessian) at a realistic state (the middle level of the path,
/// solved first), the trust-region step (banded LDLᵀ) and the trial value; fastest of
/// repeats filling `min_seconds`. `None` if the path fails before the middle level.
pub(crate) fn newton_step_seconds(
    base: &Resolved,
    n: usize,
    q: usize,
    min_seconds: f64,
) -> Result<Option<f64>> {
    use crate::solver::augmented_lagrangian::Augmented;
    use crate::solver::trust_region::{trust_region_step, BoundedObjective};
    use crate::solver::ConstrainedProblem;
    let mut r = base.clone();
    r.coefficients = n;
    r.quadrature_points = q;
    let sim = Simulation::new(&r)?;
    let loads = sim.loads();
    let k = loads.len() / 2;
    let out =
        crate::path::continuation::follow(sim.problem(), &loads[..=k], sim.settings(), |_| {});
    let Some(pt) = out.points.get(k) else {
        return Ok(None);
    };
    let p = sim.problem();
    let obj = Augmented {
        problem: p,
        lambda: -pt.force,
        mu: sim.settings().penalty,
        target: pt.height,
    };
    // start a little away from the solution so that the step is not zero
    let x: Vec<f64> = pt.x.iter().map(|v| v * (1.0 - 1e-4)).collect();
    let (lo, hi) = p.bounds();
    let mut best = f64::INFINITY;
    let mut spent = 0.0;
    let mut reps = 0;
    while (spent < min_seconds || reps < 5) && reps < 100_000 {
        let t0 = Instant::now();
        let Some(m) = obj.model(&x) else {
            return Ok(None);
        };
        let st = trust_region_step(&m.h, &m.g, sim.settings().radius);
        let trial: Vec<f64> = (0..x.len())
            .map(|i| (x[i] + st[i]).clamp(lo[i], hi[i]))
            .collect();
        std::hint::black_box(obj.value(&trial));
        let t = t0.elapsed().as_secs_f64();
        best = best.min(t);
        spent += t;
        reps += 1;
    }
    Ok(Some(best))
}

//! The AD gradient and Hessian of the assembled energy and height against central finite
//! differences, at random admissible states, for every end condition and both φ modes.

use crate::common;
use braidmesh::internals::discretization::{Ends, PhiMode};
use common::*;

const ENDS: [Ends; 4] = [Ends::Clamped, Ends::Pinned, Ends::Free, Ends::Periodic];

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let mut rng = Rng(7);
    for ends in ENDS {
        for phi in [PhiMode::Zero, PhiMode::Free] {
            let sim = paper_sim(ends, phi, 11, 2, 10.0);
            let p = sim.problem();
            for _ in 0..3 {
                let x = random_state(p, &mut rng);
                let nu = rng.uniform(-0.5, 0.5);
                let d = p.assemble(&x, nu).unwrap();
                let (e, h) = p.energy_and_height(&x).unwrap();
                assert!((d.f - e).abs() <= 1e-12 * e.abs().max(1.0));
                assert!((d.c - h).abs() <= 1e-12 * h);
                let n = x.len();
                let eps = 1e-6;
                let gscale = d
                    .grad_f
                    .iter()
                    .chain(&d.grad_c)
                    .fold(1e-3f64, |m, g| m.max(g.abs()));
                let hscale = (0..n)
                    .flat_map(|i| (0..n).map(move |j| (i, j)))
                    .fold(1e-3f64, |m, (i, j)| m.max(d.hess.get(i, j).abs()));
                for i in 0..n {
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[i] += eps;
                    xm[i] -= eps;
                    let (ep, hp) = p.energy_and_height(&xp).unwrap();
                    let (em, hm) = p.energy_and_height(&xm).unwrap();
                    let ge = (ep - em) / (2.0 * eps);
                    let gh = (hp - hm) / (2.0 * eps);
                    assert!(
                        (ge - d.grad_f[i]).abs() <= 1e-6 * gscale,
                        "{ends:?} {phi:?}: dE/dx[{i}] AD {} FD {ge}",
                        d.grad_f[i]
                    );
                    assert!(
                        (gh - d.grad_c[i]).abs() <= 1e-6 * gscale,
                        "{ends:?} {phi:?}: dh/dx[{i}] AD {} FD {gh}",
                        d.grad_c[i]
                    );
                    // Hessian column i from differences of the AD gradients.
                    let dp = p.assemble(&xp, nu).unwrap();
                    let dm = p.assemble(&xm, nu).unwrap();
                    for j in 0..n {
                        let fd = ((dp.grad_f[j] - nu * dp.grad_c[j])
                            - (dm.grad_f[j] - nu * dm.grad_c[j]))
                            / (2.0 * eps);
                        let ad = d.hess.get(i, j);
                        assert!(
                            (fd - ad).abs() <= 1e-6 * hscale,
                            "{ends:?} {phi:?}: H[{i},{j}] AD {ad} FD {fd}"
                        );
                    }
                }
            }
        }
    }
}

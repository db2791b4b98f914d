//! Results against physics and closed forms: uniform-helix energy, periodic F(h),
//! symmetry about mid-height, and force = dE/dδ.

use crate::common;
use braidmesh::internals::discretization::{Ends, PhiMode};
use braidmesh::internals::model::helix::{initial_stiffness, uniform_energy, uniform_force};
use braidmesh::internals::path::continuation::{follow, Load};
use braidmesh::internals::path::sensitivity::tangent;
use braidmesh::internals::solver::solve_constrained;
use common::*;

#[test]
fn uniform_theta_energy_equals_the_helix_energy() {
    for phi in [PhiMode::Zero, PhiMode::Free] {
        for n in [8, 43] {
            let sim = paper_sim(Ends::Free, phi, n, 2, 10.0);
            let p = sim.problem();
            let h0 = p.disc().basis().length();
            for deg in [19.0f64, 30.0, 55.0, 70.0, 71.0] {
                let th = deg.to_radians();
                let x = p.disc().uniform_state(th);
                let (e, h) = p.energy_and_height(&x).unwrap();
                let e_helix =
                    uniform_energy(p.reference(), p.stiffness(), p.density(), h0, 1.0, th);
                assert!(
                    (e - e_helix).abs() <= 1e-12 * e_helix.abs().max(1e-12),
                    "{phi:?} n={n} θ={deg}: {e} vs {e_helix}"
                );
                let h_helix = h0 * th.sin() / p.reference().sin0;
                assert!((h - h_helix).abs() <= 1e-12 * h0);
            }
        }
    }
}

#[test]
fn periodic_ends_reproduce_the_closed_form_force() {
    for phi in [PhiMode::Zero, PhiMode::Free] {
        let sim = paper_sim(Ends::Periodic, phi, 21, 9, 40.0);
        let out = sim.solve_path(|_| {});
        assert!(out.failure.is_none(), "{:?}", out.failure);
        let p = sim.problem();
        let h0 = p.disc().basis().length();
        let b = p.stiffness().b;
        for pt in &out.points {
            // uniform helix: h = H0 sinθ / sinθ0
            let th = (pt.height / h0 * p.reference().sin0).asin();
            let f = uniform_force(p.reference(), b, 1.0, th);
            assert!(
                (pt.force - f).abs() <= 1e-7 * f.abs().max(1e-3),
                "{phi:?} δ={}: F = {} vs closed form {f}",
                pt.displacement,
                pt.force
            );
            let v = p.fields_at(&pt.x, 0.3 * h0)[0];
            assert!(
                (v - th).abs() < 1e-8,
                "the periodic solution is a uniform helix"
            );
        }
        // Initial stiffness k0 from the first small step.
        let k0 = initial_stiffness(p.reference(), b, 1.0, h0);
        let small = follow(
            p,
            &[Load::Displacement(0.0), Load::Displacement(1e-5)],
            sim.settings(),
            |_| {},
        );
        let k = small.points[1].force / small.points[1].displacement;
        assert!((k - k0).abs() < 1e-3 * k0, "k = {k}, k0 = {k0}");
    }
}

/// At δ = 0 every θ coefficient sits on θmax = θ0, so the level-0 force is 0 by
/// construction and not checked here. What is checked: the unloaded level is the
/// stress-free reference, and small compressions δ = 1e-3 R0 and 2e-3 R0 give
/// F = k0 δ + k0' δ²/2 to second order, with k0 and k0' the exact tangent stiffness and its
/// rate at the reference (`path::sensitivity`).
#[test]
fn small_loads_follow_the_exact_initial_stiffness() {
    for phi in [PhiMode::Zero, PhiMode::Free] {
        let sim = paper_sim(Ends::Clamped, phi, 43, 2, 10.0);
        let out = sim.solve_path(|_| {});
        let p0 = &out.points[0];
        assert!(p0.energy.abs() < 1e-15);
        assert_eq!(p0.newton_iterations, 0);
        let p = sim.problem();
        let t0 = tangent(p, &p0.x, 0.0).expect("tangent at the reference");
        let (k0, k1) = (t0.stiffness, t0.stiffness_rate);
        for d in [1e-3, 2e-3] {
            let small = follow(
                p,
                &[Load::Displacement(0.0), Load::Displacement(d)],
                sim.settings(),
                |_| {},
            );
            let f = small.points[1].force;
            let d = small.points[1].displacement;
            let taylor = k0 * d + 0.5 * k1 * d * d;
            eprintln!(
                "{phi:?} δ = {d}: F = {f:.12e}, k0 δ + k0' δ²/2 = {taylor:.12e}, k0 δ = {:.12e}",
                k0 * d
            );
            // the quadratic term matters (it is checked) and the remainder is O(δ³)
            assert!(
                (f - k0 * d).abs() > 1e-4 * f,
                "{phi:?}: no curvature at δ = {d}"
            );
            assert!(
                (f - taylor).abs() <= 1e-5 * f,
                "{phi:?} δ = {d}: F = {f} vs {taylor}"
            );
        }
        assert!(k0 > 0.0);
    }
}

#[test]
fn solutions_are_symmetric_about_mid_height() {
    for (ends, phi) in [
        (Ends::Clamped, PhiMode::Zero),
        (Ends::Clamped, PhiMode::Free),
        (Ends::Pinned, PhiMode::Zero),
        (Ends::Pinned, PhiMode::Free),
        (Ends::Free, PhiMode::Zero),
        // Free ends with free φ are symmetric up to ~45 mm and then break symmetry
        // (a converged asymmetric equilibrium as the force starts to fall): see README.
    ] {
        let sim = paper_sim(ends, phi, 43, 11, 50.0);
        let out = sim.solve_path(|_| {});
        assert!(out.failure.is_none(), "{ends:?} {phi:?}: {:?}", out.failure);
        let p = sim.problem();
        let h0 = p.disc().basis().length();
        let mut max_phi = 0.0f64;
        for pt in &out.points {
            for k in 0..=50 {
                let v = h0 * k as f64 / 100.0;
                let a = p.fields_at(&pt.x, v);
                let b = p.fields_at(&pt.x, h0 - v);
                assert!(
                    (a[0] - b[0]).abs() < 1e-6,
                    "{ends:?} {phi:?} δ={}: θ not even",
                    pt.displacement
                );
                assert!(
                    (a[3] + b[3]).abs() < 1e-6,
                    "{ends:?} {phi:?} δ={}: φ not odd",
                    pt.displacement
                );
                max_phi = max_phi.max(a[3].abs());
            }
        }
        if phi == PhiMode::Free {
            assert!(max_phi > 0.1, "φ free must relax away from 0");
        }
    }
}

#[test]
fn force_equals_the_derivative_of_the_solved_energy() {
    for phi in [PhiMode::Zero, PhiMode::Free] {
        let sim = paper_sim(Ends::Clamped, phi, 43, 41, 50.0);
        let out = sim.solve_path(|_| {});
        assert!(out.failure.is_none());
        let p = sim.problem();
        let h0 = p.disc().basis().length();
        // one level on the plateau, one in the locked regime
        for level in [16, 38] {
            let pt = &out.points[level];
            let eps = 1e-4;
            let mut e = [0.0; 2];
            for (k, s) in [-1.0, 1.0].iter().enumerate() {
                let d = pt.displacement + s * eps;
                let sol = solve_constrained(p, &pt.x, -pt.force, h0 - d, sim.settings()).unwrap();
                // Lagrangian value: first-order correction for the residual |h − h⋆| ≤ tol.
                e[k] = sol.f - sol.lambda * (sol.c - (h0 - d));
            }
            let fd = (e[1] - e[0]) / (2.0 * eps);
            assert!(
                (fd - pt.force).abs() < 1e-5 * pt.force,
                "{phi:?} level {level}: F = {} vs dE/dδ = {fd}",
                pt.force
            );
        }
    }
}

#[test]
fn the_paper_case_has_a_plateau_and_a_locked_core_growing_from_mid_height() {
    let sim = paper_sim(Ends::Clamped, PhiMode::Zero, 43, 41, 50.0);
    let out = sim.solve_path(|_| {});
    let pts = &out.points;
    let p = sim.problem();
    let h0 = p.disc().basis().length();
    let f: Vec<f64> = pts.iter().map(|q| q.force).collect();
    let d: Vec<f64> = pts.iter().map(|q| q.displacement).collect();
    let k_initial = (f[1] - f[0]) / (d[1] - d[0]);
    let k_min = (1..f.len())
        .map(|i| (f[i] - f[i - 1]) / (d[i] - d[i - 1]))
        .fold(f64::INFINITY, f64::min);
    assert!(
        k_min < 0.05 * k_initial,
        "plateau: min secant stiffness {k_min} vs initial {k_initial}"
    );
    let tmin = p.theta_bounds().0;
    let locked = |x: &[f64]| -> Vec<bool> {
        (0..=200)
            .map(|k| p.fields_at(x, h0 * k as f64 / 200.0)[0] < tmin + 1e-3)
            .collect()
    };
    let first = pts
        .iter()
        .position(|q| locked(&q.x).iter().any(|&l| l))
        .expect("a locked core forms");
    let onset = locked(&pts[first].x);
    assert!(onset[100], "locking starts at mid-height");
    let count = |q: &braidmesh::internals::path::continuation::PathPoint| {
        locked(&q.x).iter().filter(|&&l| l).count()
    };
    for w in pts[first..].windows(2) {
        assert!(count(&w[1]) >= count(&w[0]), "the locked core grows");
    }
    assert!(count(&pts[pts.len() - 1]) > 3 * count(&pts[first]));
}

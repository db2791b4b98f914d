//! Volume control (a syringe pump): the volume held as a second constraint beside the
//! height (or under a held axial force), its multiplier the pressure; the uniform-helix
//! closed form, agreement with pressure control at the same states, the stability column,
//! the derivatives of the new constraint, and pressure control by arclength.

use crate::pressure_common;

use braidmesh::internals::assembly::WithVolume;
use braidmesh::internals::model::helix::uniform_force;
use braidmesh::internals::path::continuation::{Axial, Load, LoadStepper, PathProblem};
use braidmesh::internals::path::runner::Runner;
use braidmesh::internals::path::stability::negative_eigenvalues_multi;
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::run::RunResult;
use braidmesh::internals::scene::Scene;
use braidmesh::internals::solver::{ConstrainedProblem, MultiConstrainedProblem, Selected};
use pressure_common::{helix_volume, scene, sim};

fn run(s: &Scene) -> (Simulation, RunResult) {
    let sim = sim(s);
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    (sim, r)
}

#[test]
fn a_prescribed_volume_change_gives_the_height_and_pressure_of_the_helix_closed_form() {
    // Periodic ends, free axially (force_n = 0): V(h) = V0 + ΔV fixes h, and
    // F_helix(h) + p dV/dh = 0 the pressure. θ0 = 71° contracts under the volume
    // increase (dV/dh < 0), θ0 = 30° extends (dV/dh > 0).
    for (t0, dv_ml) in [(71.0, 0.3), (30.0, 0.05)] {
        let loading = format!(
            "control = \"volume\"\nfinal_volume_change_ml = {dv_ml}\nlevels = 3\naxial = \"force\"\nforce_n = 0.0"
        );
        let (sim, r) = run(&scene(t0, 10.0, 85.0, "ends = \"periodic\"", 6, &loading));
        let sc = sim.scene();
        let (r0, h0, th0) = (sc.radius(), sc.height(), sc.theta0());
        let reference = braidmesh::internals::model::geometry::Reference::new(r0, th0);
        let v0 = helix_volume(r0, h0, th0, h0).0;
        for (k, row) in r.rows.iter().enumerate() {
            let h = row.height_mm * 1e-3;
            let (v, dvdh) = helix_volume(r0, h0, th0, h);
            let want_v = v0 + dv_ml * 1e-6 * k as f64 / 2.0;
            assert!(
                (row.volume_ml * 1e-6 - want_v).abs() < 1e-8 * v0,
                "θ0 {t0}: V {} vs {want_v}",
                row.volume_ml * 1e-6
            );
            assert!(
                (v - want_v).abs() < 1e-8 * v0,
                "θ0 {t0}: V(h) {v} vs {want_v}"
            );
            assert!(row.force_n.abs() < 1e-12);
            let theta = (h / h0 * th0.sin()).asin();
            let fh = uniform_force(&reference, sc.stiffness(), sc.fibers() as f64, theta);
            let p = -fh / dvdh;
            let scale = 1e-6 * p.abs().max(1.0);
            assert!(
                (row.pressure_kpa * 1e3 - p).abs() < scale,
                "θ0 {t0}, level {k}: p {} kPa vs closed form {} kPa",
                row.pressure_kpa,
                p * 1e-3
            );
            assert_eq!(row.negative_eigenvalues, 0);
        }
        let last = r.rows.last().unwrap();
        let sign = if t0 > 35.27 { -1.0 } else { 1.0 };
        assert!((last.height_mm - 95.0) * sign > 0.0, "θ0 {t0}: {last:?}");
        assert!(last.pressure_kpa > 0.0);
    }
}

/// The last level of a pressure-controlled and a volume-controlled path of the clamped
/// φ-free mesh with the axial condition `axial`.
fn pressure_then_volume(axial: &str, p_kpa: f64) {
    let model = "ends = \"clamped\"\nphi = \"free\"";
    let ps = scene(
        71.0,
        19.0,
        80.0,
        model,
        13,
        &format!("control = \"pressure\"\nfinal_pressure_kpa = {p_kpa}\nlevels = 5\n{axial}"),
    );
    let (_, pr) = run(&ps);
    let (first, last) = (&pr.rows[0], pr.rows.last().unwrap());
    let dv = last.volume_ml - first.volume_ml;
    let vs = scene(
        71.0,
        19.0,
        80.0,
        model,
        13,
        &format!("control = \"volume\"\nfinal_volume_change_ml = {dv}\nlevels = 5\n{axial}"),
    );
    let (_, vr) = run(&vs);
    let end = vr.rows.last().unwrap();
    assert!(
        (end.pressure_kpa - p_kpa).abs() < 1e-6 * p_kpa,
        "{axial}: p {} vs {p_kpa}",
        end.pressure_kpa
    );
    assert!((end.volume_ml - last.volume_ml).abs() < 1e-9 * last.volume_ml);
    assert!((end.height_mm - last.height_mm).abs() < 1e-6, "{axial}");
    assert!(
        (end.force_n - last.force_n).abs() < 1e-6 * (1.0 + last.force_n.abs()),
        "{axial}: F {} vs {}",
        end.force_n,
        last.force_n
    );
    assert!(vr.rows.iter().all(|r| r.negative_eigenvalues == 0));
    // and back: the pressure of a middle volume level gives its volume under pressure control
    let mid = &vr.rows[2];
    let back = scene(
        71.0,
        19.0,
        80.0,
        model,
        13,
        &format!(
            "control = \"pressure\"\nfinal_pressure_kpa = {}\nlevels = 4\n{axial}",
            mid.pressure_kpa
        ),
    );
    let (_, br) = run(&back);
    let b = br.rows.last().unwrap();
    assert!(
        (b.volume_ml - mid.volume_ml).abs() < 1e-8 * mid.volume_ml,
        "{axial}: V {} vs {}",
        b.volume_ml,
        mid.volume_ml
    );
    assert!((b.height_mm - mid.height_mm).abs() < 1e-6);
}

#[test]
fn the_volume_controlled_path_meets_the_pressure_controlled_one_at_a_held_height() {
    pressure_then_volume("axial = \"height\"\ndisplacement_mm = 10.0", 5.0);
}

#[test]
fn the_volume_controlled_path_meets_the_pressure_controlled_one_with_free_ends() {
    pressure_then_volume("axial = \"force\"\nforce_n = 0.0", 2.0);
}

#[test]
fn each_constraint_can_only_remove_negative_eigenvalues() {
    // A state of the φ-free plateau (δ = 25 mm) where the Hessian itself has a negative
    // eigenvalue: on the tangent space of the height it is stable, and holding the volume
    // too keeps it so (interlacing: a constraint never adds a negative eigenvalue).
    let s = scene(
        71.0,
        19.0,
        71.0,
        "ends = \"clamped\"\nphi = \"free\"",
        21,
        "control = \"volume\"\nfinal_volume_change_ml = 0.05\nlevels = 3\naxial = \"height\"\ndisplacement_mm = 25.0",
    );
    let (sim, r) = run(&s);
    let q = WithVolume {
        problem: sim.problem(),
    };
    let mut seen_negative = false;
    for pt in &r.states {
        let lambda = [-pt.force, pt.pressure];
        let counts: Vec<usize> = [[false, false], [true, false], [true, true]]
            .iter()
            .map(|c| negative_eigenvalues_multi(&q, &pt.x, &lambda, c).unwrap())
            .collect();
        assert!(
            counts[0] >= counts[1] && counts[1] >= counts[2],
            "{counts:?}"
        );
        assert_eq!(Some(counts[2]), pt.negative_eigenvalues);
        seen_negative |= counts[0] > 0;
    }
    assert!(
        seen_negative,
        "the states lie on the falling part of the plateau"
    );
}

#[test]
fn the_volume_constraint_and_the_isotonic_curve_have_exact_derivatives() {
    let s = scene(
        71.0,
        19.0,
        80.0,
        "ends = \"clamped\"\nphi = \"free\"",
        9,
        "control = \"volume\"\nfinal_volume_change_ml = 0.1",
    );
    let sim = sim(&s);
    let p = sim.problem();
    let mut x = p.start_state();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.02 * (0.7 * i as f64).sin();
    }
    let q = WithVolume { problem: p };
    let iso = Selected {
        problem: &q,
        constraint: 1,
        loads: vec![-0.3, 0.0],
    };
    let d = q.parts(&x).unwrap();
    let di = iso.parts(&x).unwrap();
    assert_eq!(q.constraints(), 2);
    let (f, c) = q.eval(&x).unwrap();
    assert!((f - d.f).abs() < 1e-13 * f.abs().max(1.0));
    for (a, b) in c.iter().zip(d.values()) {
        assert!((a - b).abs() < 1e-13 * a.abs());
    }
    assert!((di.f - (f + 0.3 * c[0])).abs() < 1e-14 * f.abs().max(1.0));
    assert!((di.c - c[1]).abs() < 1e-13 * c[1]);
    let eps = 1e-6;
    for i in 0..x.len() {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[i] += eps;
        xm[i] -= eps;
        let (fp, cp) = q.eval(&xp).unwrap();
        let (fm, cm) = q.eval(&xm).unwrap();
        let close = |fd: f64, ad: f64, tol: f64| (fd - ad).abs() < tol * (1.0 + ad.abs());
        assert!(
            close((fp - fm) / (2.0 * eps), d.grad_f[i], 1e-6),
            "df/dx{i}"
        );
        for j in 0..2 {
            let fd = (cp[j] - cm[j]) / (2.0 * eps);
            assert!(close(fd, d.constraints[j].grad[i], 1e-7), "dc{j}/dx{i}");
        }
        let fi = (iso.eval(&xp).unwrap().0 - iso.eval(&xm).unwrap().0) / (2.0 * eps);
        assert!(close(fi, di.grad_f[i], 1e-6), "isotonic df/dx{i}");
        let (gp, gm) = (q.parts(&xp).unwrap(), q.parts(&xm).unwrap());
        let (ip, im) = (iso.parts(&xp).unwrap(), iso.parts(&xm).unwrap());
        for k in 0..x.len() {
            for j in 0..2 {
                let fd = (gp.constraints[j].grad[k] - gm.constraints[j].grad[k]) / (2.0 * eps);
                assert!(
                    close(fd, d.constraints[j].hess.get(i, k), 1e-6),
                    "d²c{j}/dx{i}dx{k}"
                );
            }
            let fd = (ip.grad_f[k] - im.grad_f[k]) / (2.0 * eps);
            assert!(close(fd, di.hess_f.get(i, k), 1e-5), "isotonic H{i}{k}");
            let fd = (ip.grad_c[k] - im.grad_c[k]) / (2.0 * eps);
            assert!(
                close(fd, di.hess_c.get(i, k), 1e-6),
                "isotonic d²V/dx{i}dx{k}"
            );
        }
    }
}

#[test]
fn pressure_control_by_arclength_agrees_with_level_by_level_on_a_monotone_path() {
    // The isotonic φ-free mesh (free ends axially) contracts monotonically under internal
    // pressure up to 3 kPa: no fold. Arclength (the default) and levels give the same states.
    let s = scene(
        71.0,
        19.0,
        71.0,
        "ends = \"clamped\"\nphi = \"free\"",
        21,
        "control = \"pressure\"\nfinal_pressure_kpa = 3.0\nlevels = 16\naxial = \"force\"\nforce_n = 0.0",
    );
    let (sim, r) = run(&s);
    assert!((r.rows.last().unwrap().pressure_kpa - 3.0).abs() < 1e-9);
    assert!(r.rows.iter().all(|row| row.event.is_empty()));
    for w in r.rows.windows(2) {
        assert!(w[1].pressure_kpa > w[0].pressure_kpa);
        assert!(w[1].displacement_mm > w[0].displacement_mm);
    }
    let loads: Vec<Load> = r
        .states
        .iter()
        .map(|pt| Load::Pressure {
            pressure: pt.pressure,
            axial: Axial::Force(0.0),
        })
        .collect();
    let lv = Runner::new(LoadStepper::pressure(sim.problem(), loads, sim.settings())).run();
    assert!(lv.failure.is_none(), "{:?}", lv.failure);
    for (a, b) in r.states.iter().zip(&lv.points) {
        assert!(
            (a.displacement - b.displacement).abs() < 1e-6 * (1.0 + a.displacement.abs()),
            "{} vs {}",
            a.displacement,
            b.displacement
        );
        assert!((a.volume - b.volume).abs() < 1e-8 * a.volume);
        assert_eq!(a.negative_eigenvalues, b.negative_eigenvalues);
    }
    // `continuation = "levels"` keeps the requested levels
    let mut s2 = s.clone();
    s2.loading.continuation = Some(braidmesh::internals::scene::Continuation::Levels);
    let (_, r2) = run(&s2);
    assert_eq!(r2.rows.len(), 16);
}

//! Pressure loads: the volume and its derivatives, the uniform-helix closed form under
//! pressure, the magic angle, symmetry, and the stability columns.

use crate::pressure_common;

use braidmesh::internals::model::helix::uniform_force;
use braidmesh::internals::path::continuation::PathProblem;
use braidmesh::internals::solver::ConstrainedProblem;
use pressure_common::{helix_volume, scene, sim};
use std::f64::consts::PI;

/// A smooth non-uniform state inside the bounds.
fn wavy(
    p: &braidmesh::internals::assembly::BraidProblem<braidmesh::Builtin>,
    amp: f64,
) -> Vec<f64> {
    let mut x = p.start_state();
    for (i, v) in x.iter_mut().enumerate() {
        *v += amp * (0.7 * i as f64).sin();
    }
    x
}

#[test]
fn volume_gradient_and_hessian_match_finite_differences() {
    for model in ["ends = \"clamped\"\nphi = \"free\"", "ends = \"periodic\""] {
        let s = scene(71.0, 19.0, 80.0, model, 9, "pressure_kpa = 20.0");
        let sim = sim(&s);
        let p = sim.problem();
        assert!(p.pressure().is_some_and(|v| v > 0.0));
        let x = wavy(p, 0.02);
        let (v, g, hb) = p.volume_parts(&x).unwrap();
        assert!((v - p.volume(&x).unwrap()).abs() < 1e-14 * v.abs());
        let parts = p.assemble_parts(&x).unwrap();
        let f = |y: &[f64]| p.eval(y).unwrap().0;
        let eps = 1e-6;
        for i in 0..x.len() {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[i] += eps;
            xm[i] -= eps;
            let fd = (p.volume(&xp).unwrap() - p.volume(&xm).unwrap()) / (2.0 * eps);
            assert!(
                (fd - g[i]).abs() < 1e-7 * (1.0 + g[i].abs()),
                "{model} dV/dx{i}"
            );
            let fdf = (f(&xp) - f(&xm)) / (2.0 * eps);
            assert!(
                (fdf - parts.grad_f[i]).abs() < 1e-6 * (1.0 + fdf.abs()),
                "{model} d(E − pV)/dx{i}: {fdf} vs {}",
                parts.grad_f[i]
            );
            let gp = p.volume_parts(&xp).unwrap().1;
            let gm = p.volume_parts(&xm).unwrap().1;
            let gfp = p.assemble_parts(&xp).unwrap().grad_f;
            let gfm = p.assemble_parts(&xm).unwrap().grad_f;
            for j in 0..x.len() {
                let fd = (gp[j] - gm[j]) / (2.0 * eps);
                assert!((fd - hb.get(i, j)).abs() < 1e-6 * (1.0 + fd.abs()));
                let fdf = (gfp[j] - gfm[j]) / (2.0 * eps);
                let h = parts.hess_f.get(i, j);
                assert!(
                    (fdf - h).abs() < 1e-5 * (1.0 + fdf.abs()),
                    "{model} H{i}{j}"
                );
            }
        }
        // the fused local Hessian with the pressure term against differentiating the
        // objective integrand directly
        for f in p.fields_at_quadrature(&x).iter().step_by(5) {
            let (a, ga, ha) = p.local_energy_hessian(f).unwrap();
            let (b, gb, hb) = p.local_energy_hessian_direct(f).unwrap();
            assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()));
            for i in 0..5 {
                assert!((ga[i] - gb[i]).abs() < 1e-10 * (1.0 + ga[i].abs()));
                for j in 0..5 {
                    assert!((ha[i][j] - hb[i][j]).abs() < 1e-9 * (1.0 + ha[i][j].abs()));
                }
            }
        }
    }
}

#[test]
fn periodic_ends_under_pressure_reproduce_the_helix_closed_form() {
    for (t0, p_kpa) in [(71.0, 30.0), (40.0, 50.0)] {
        let loading = format!(
            "control = \"displacement\"\nfinal_displacement_mm = 10.0\nlevels = 3\npressure_kpa = {p_kpa}"
        );
        let s = scene(t0, 10.0, 85.0, "ends = \"periodic\"", 6, &loading);
        let sim = sim(&s);
        let r = sim.run();
        assert!(r.failure.is_none(), "{:?}", r.failure);
        let sc = sim.scene();
        let (r0, h0, th0) = (sc.radius(), sc.height(), sc.theta0());
        let b = sc.stiffness();
        let reference = braidmesh::internals::model::geometry::Reference::new(r0, th0);
        for row in &r.rows {
            let h = row.height_mm * 1e-3;
            let theta = (h / h0 * th0.sin()).asin();
            let (v, dv) = helix_volume(r0, h0, th0, h);
            assert!(
                (row.volume_ml * 1e-6 - v).abs() < 1e-9 * v,
                "V {} vs {}: {row:?}",
                row.volume_ml * 1e-6,
                v
            );
            assert!((row.pressure_kpa - p_kpa).abs() < 1e-12 * p_kpa.abs());
            let want = uniform_force(&reference, b, sc.fibers() as f64, theta) + p_kpa * 1e3 * dv;
            assert!(
                (row.force_n - want).abs() < 1e-6 * want.abs(),
                "θ0 {t0}: F {} vs closed form {}",
                row.force_n,
                want
            );
            assert_eq!(row.negative_eigenvalues, 0);
            // The pressure part is the ideal McKibben law (the force at vanishing fiber
            // stiffness): a tension (π D0²/4) p (3 cos²α − 1), α = 90° − θ, D0 = 2R0/sin α0.
            let a0 = std::f64::consts::FRAC_PI_2 - th0;
            let d0 = 2.0 * r0 / a0.sin();
            let alpha = std::f64::consts::FRAC_PI_2 - theta;
            let tension = PI * d0 * d0 / 4.0 * p_kpa * 1e3 * (3.0 * alpha.cos().powi(2) - 1.0);
            let fiber = uniform_force(&reference, b, sc.fibers() as f64, theta);
            assert!((-(row.force_n - fiber) - tension).abs() < 1e-6 * tension.abs());
        }
    }
}

#[test]
fn the_height_change_under_pressure_flips_sign_at_the_magic_angle() {
    // free ends axially (axial = "force", force_n = 0), periodic: the helix extends where
    // dV/dh > 0 (θ0 < 35.26°) and contracts where dV/dh < 0.
    let magic = (1.0f64 / 3.0f64.sqrt()).asin().to_degrees();
    assert!((magic - 35.26).abs() < 0.01);
    for (t0, sign) in [(30.0, 1.0), (34.5, 1.0), (36.0, -1.0), (45.0, -1.0)] {
        let s = scene(
            t0,
            10.0,
            80.0,
            "ends = \"periodic\"",
            6,
            "control = \"pressure\"\nfinal_pressure_kpa = 5.0\nlevels = 3\naxial = \"force\"\nforce_n = 0.0",
        );
        let sim = sim(&s);
        let r = sim.run();
        assert!(r.failure.is_none(), "θ0 {t0}: {:?}", r.failure);
        let last = r.rows.last().unwrap();
        let dh = last.height_mm - 95.0;
        assert!(dh * sign > 0.0, "θ0 {t0}: Δh = {dh} mm");
        assert!(last.force_n.abs() < 1e-12);
        assert!((last.pressure_kpa - 5.0).abs() < 1e-9);
        assert!(r.rows.iter().all(|row| row.negative_eigenvalues == 0));
    }
}

#[test]
fn clamped_mesh_under_pressure_stays_symmetric_about_mid_height() {
    let s = scene(
        71.0,
        19.0,
        71.0,
        "ends = \"clamped\"\nphi = \"free\"",
        13,
        "control = \"pressure\"\nfinal_pressure_kpa = 20.0\nlevels = 3\naxial = \"height\"\ndisplacement_mm = 10.0",
    );
    let sim = sim(&s);
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let p = sim.problem();
    let h0 = p.reference_height();
    let x = &r.states.last().unwrap().x;
    let mut asym: f64 = 0.0;
    for k in 0..=20 {
        let v = h0 * k as f64 / 40.0;
        let a = p.fields_at(x, v);
        let b = p.fields_at(x, h0 - v);
        asym = asym.max((a[0] - b[0]).abs()).max((a[3] + b[3]).abs());
    }
    assert!(asym < 1e-6, "asymmetry {asym}");
    // the pressure changes the force at the held height
    let f: Vec<f64> = r.rows.iter().map(|row| row.force_n).collect();
    assert!((f[2] - f[0]).abs() > 1e-3, "{f:?}");
}

#[test]
fn pressure_keys_are_checked() {
    let bad = [
        (
            "control = \"pressure\"\nfinal_pressure_kpa = 1.0\npressure_kpa = 1.0",
            "loading.pressure_kpa",
        ),
        ("control = \"pressure\"", "loading.final_pressure_kpa"),
        ("final_pressure_kpa = 1.0", "loading.final_pressure_kpa"),
        ("axial = \"force\"", "loading.axial"),
        (
            "control = \"pressure\"\nfinal_pressure_kpa = 1.0\naxial = \"height\"\nforce_n = 1.0",
            "loading.force_n",
        ),
        (
            "control = \"pressure\"\nfinal_pressure_kpa = 1.0\ndisplacement_mm = 95.0",
            "loading.displacement_mm",
        ),
        ("control = \"volume\"", "loading.final_volume_change_ml"),
        (
            "control = \"volume\"\nfinal_volume_change_ml = 1.0\ncontinuation = \"arclength\"",
            "loading.continuation",
        ),
    ];
    for (loading, field) in bad {
        let s = scene(71.0, 19.0, 71.0, "", 9, loading);
        let e = s.resolve().unwrap_err().to_string();
        assert!(e.contains(field), "{loading}: {e}");
    }
    let s = scene(
        71.0,
        19.0,
        71.0,
        "",
        9,
        "control = \"pressure\"\nfinal_pressure_kpa = 1.0",
    );
    let text = s.with_defaults().unwrap().to_toml();
    assert!(
        text.contains("axial = \"height\"") && text.contains("displacement_mm = 0.0"),
        "{text}"
    );
}

#[test]
fn displacement_control_is_stable_on_the_constraint_tangent_space() {
    // φ free: the force falls on the plateau (dF/dδ < 0), where the Hessian itself has a
    // negative eigenvalue; on the tangent space of the held height every level is stable.
    let s = scene(
        71.0,
        19.0,
        71.0,
        "ends = \"clamped\"\nphi = \"free\"",
        21,
        "final_displacement_mm = 30.0\nlevels = 16",
    );
    // The states below are read on the uniform discretization of `sim.problem()`.
    let mut s = s;
    s.discretization.lock_front =
        braidmesh::internals::discretization::LockFront::CoefficientBounds;
    let sim = sim(&s);
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert!(r
        .rows
        .iter()
        .all(|row| row.negative_eigenvalues == 0 && row.event.is_empty()));
    let p = sim.problem();
    let mut unconstrained = Vec::new();
    for (pt, row) in r.states.iter().zip(&r.rows) {
        let n =
            braidmesh::internals::path::stability::negative_eigenvalues(p, &pt.x, -pt.force, false)
                .unwrap();
        unconstrained.push((row.stiffness_n_per_mm, n));
    }
    assert!(
        unconstrained.iter().any(|&(k, n)| k < -1e-4 && n == 1),
        "the path reaches the falling part of the plateau: {unconstrained:?}"
    );
    for &(k, n) in &unconstrained {
        if k.abs() > 1e-4 {
            assert_eq!(n, usize::from(k < 0.0), "{unconstrained:?}");
        }
    }
}

#[test]
fn pressure_arclength_at_a_held_height_meets_the_closed_form_and_the_level_by_level_path() {
    // The isometric test (axial = "height") by pseudo-arclength in the pressure, the held
    // height's multiplier (the force) an unknown beside the pressure: with periodic ends
    // every level is the closed form F(h, p) = F_helix(h) + p dV/dh at the held height;
    // with clamped ends (φ free) its last level is the level-by-level path's last level,
    // with the same stability.
    for (t0, p_kpa) in [(71.0, 30.0), (30.0, 20.0)] {
        let loading = format!(
            "control = \"pressure\"\nfinal_pressure_kpa = {p_kpa}\nlevels = 5\naxial = \"height\"\ndisplacement_mm = 10.0\ncontinuation = \"arclength\""
        );
        let s = scene(t0, 10.0, 85.0, "ends = \"periodic\"", 6, &loading);
        let sim = sim(&s);
        let r = sim.run();
        assert!(r.failure.is_none(), "θ0 {t0}: {:?}", r.failure);
        assert!(r.rows.len() >= 3, "{}", r.rows.len());
        let sc = sim.scene();
        let (r0, h0, th0) = (sc.radius(), sc.height(), sc.theta0());
        let b = sc.stiffness();
        let reference = braidmesh::internals::model::geometry::Reference::new(r0, th0);
        let last = r.rows.last().unwrap();
        assert!((last.pressure_kpa - p_kpa).abs() < 1e-9 * p_kpa);
        for row in &r.rows {
            assert!((row.height_mm - 85.0).abs() < 1e-6, "{row:?}");
            let h = row.height_mm * 1e-3;
            let theta = (h / h0 * th0.sin()).asin();
            let (v, dv) = helix_volume(r0, h0, th0, h);
            assert!((row.volume_ml * 1e-6 - v).abs() < 1e-9 * v);
            let want = uniform_force(&reference, b, sc.fibers() as f64, theta)
                + row.pressure_kpa * 1e3 * dv;
            assert!(
                (row.force_n - want).abs() < 1e-6 * want.abs(),
                "θ0 {t0}: F {} vs closed form {} at {} kPa",
                row.force_n,
                want,
                row.pressure_kpa
            );
            assert_eq!(row.negative_eigenvalues, 0);
        }
    }
    let clamped = |continuation: &str| {
        scene(
            71.0,
            19.0,
            71.0,
            "ends = \"clamped\"\nphi = \"free\"",
            13,
            &format!(
                "control = \"pressure\"\nfinal_pressure_kpa = 20.0\nlevels = 4\naxial = \"height\"\ndisplacement_mm = 10.0\ncontinuation = \"{continuation}\""
            ),
        )
    };
    let arc = sim(&clamped("arclength")).run();
    let lev = sim(&clamped("levels")).run();
    assert!(arc.failure.is_none(), "{:?}", arc.failure);
    assert!(lev.failure.is_none(), "{:?}", lev.failure);
    assert_eq!(lev.rows.len(), 4);
    let (a, l) = (arc.rows.last().unwrap(), lev.rows.last().unwrap());
    assert!((a.pressure_kpa - l.pressure_kpa).abs() < 1e-9 * l.pressure_kpa);
    assert!((a.height_mm - l.height_mm).abs() < 1e-6);
    assert!(
        (a.force_n - l.force_n).abs() < 1e-6 * l.force_n.abs(),
        "F {} vs {}",
        a.force_n,
        l.force_n
    );
    assert!((a.volume_ml - l.volume_ml).abs() < 1e-8 * l.volume_ml);
    assert_eq!(a.negative_eigenvalues, l.negative_eigenvalues);
    // the pressure changes the force, and the two paths start at the same state
    assert!((arc.rows[0].force_n - lev.rows[0].force_n).abs() < 1e-6 * lev.rows[0].force_n.abs());
    assert!((a.force_n - arc.rows[0].force_n).abs() > 1e-3);
}

#[test]
fn a_held_height_with_every_coefficient_on_a_bound_falls_back_to_levels() {
    // Clamped, θmax = θ0, held at H0: the state cannot move (every θ coefficient stays on
    // θmax), so the default arclength path is solved level by level; the force is that of
    // the locked uniform helix, F = p dV/dh at h = H0.
    let s = scene(
        71.0,
        19.0,
        71.0,
        "ends = \"clamped\"",
        13,
        "control = \"pressure\"\nfinal_pressure_kpa = 4.0\nlevels = 3\naxial = \"height\"\ndisplacement_mm = 0.0",
    );
    let sim = sim(&s);
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert_eq!(r.rows.len(), 3);
    let sc = sim.scene();
    let (_, dv) = helix_volume(sc.radius(), sc.height(), sc.theta0(), sc.height());
    for row in &r.rows {
        let want = row.pressure_kpa * 1e3 * dv;
        assert!(
            (row.force_n - want).abs() <= 1e-6 * want.abs().max(1e-9),
            "F {} vs {want} at {} kPa",
            row.force_n,
            row.pressure_kpa
        );
    }
}

/// The stiffness column under a held pressure is dF/dδ of the force column, the tangent of
/// E − pV (not of E alone): central differences of `force_N` over finely spaced levels, at
/// every interior level of a smooth stretch (before locking, clamped, φ ≡ 0, 3 kPa held),
/// judged against |k| with the differences' own O(Δδ²) error.
#[test]
fn stiffness_under_a_held_pressure_is_the_derivative_of_the_force() {
    let s = scene(
        71.0,
        19.0,
        80.0,
        "ends = \"clamped\"\nphi = \"zero\"",
        43,
        "pressure_kpa = 3.0\nfinal_displacement_mm = 10.0\nlevels = 41",
    );
    let r = sim(&s).run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let rows = &r.rows;
    for k in 1..rows.len() - 1 {
        let (a, b) = (&rows[k - 1], &rows[k + 1]);
        let fd = (b.force_n - a.force_n) / (b.displacement_mm - a.displacement_mm);
        let k_col = rows[k].stiffness_n_per_mm;
        assert!(
            (k_col - fd).abs() < 2e-3 * k_col.abs().max(1e-3),
            "level {k} (δ = {} mm): stiffness {k_col} N/mm, dF/dδ of the force column {fd}",
            rows[k].displacement_mm
        );
    }
}

/// `negative_eigenvalues` in a row is the level's inertia count, and −1 when it could not
/// be evaluated (`None`): a solved level's row through `report::level_row` with its count
/// replaced by `None` and by 2.
#[test]
fn negative_eigenvalues_column_is_the_count_or_minus_one_when_unknown() {
    let s = scene(
        71.0,
        19.0,
        80.0,
        "ends = \"clamped\"\nphi = \"zero\"",
        21,
        "pressure_kpa = 3.0\nfinal_displacement_mm = 5.0\nlevels = 3",
    );
    let sim = sim(&s);
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let mut pt = r.states.last().expect("a solved level").clone();
    let frac = sim.scene().probe_v_fraction();
    let row = |pt: &braidmesh::internals::path::continuation::PathPoint| {
        braidmesh::internals::run::report::level_row(sim.problem(), sim.scales(), frac, pt)
    };
    assert_eq!(row(&pt).negative_eigenvalues, 0);
    pt.negative_eigenvalues = None;
    assert_eq!(row(&pt).negative_eigenvalues, -1);
    pt.negative_eigenvalues = Some(2);
    assert_eq!(row(&pt).negative_eigenvalues, 2);
}

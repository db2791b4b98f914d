//! Hard cases (issue 5): each converges at every level with finite, mid-height-symmetric
//! output, or stops with an error naming the level and the reason, keeping solved levels.

mod hc_common;
use braidmesh::io::scene::Scene;
use braidmesh::model::helix::uniform_force;
use braidmesh::path::continuation::PathOutcome;
use braidmesh::run::simulation::Simulation;
use braidmesh::Error;
use hc_common::*;

const PHIFREE: &str = include_str!("../paper_cases/paper-phifree-clamped.toml");

fn mm(x: f64) -> String {
    format!("{x:?}")
}

fn expect_unreachable(out: &PathOutcome, level: usize) -> String {
    match &out.failure {
        Some(e @ Error::Unreachable { level: l, .. }) => {
            assert_eq!(*l, level, "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("level {level}")) && msg.contains("unreachable"),
                "{msg}"
            );
            assert_eq!(out.points.len(), level, "solved levels are kept");
            msg
        }
        other => panic!("expected an unreachable error at level {level}, got {other:?}"),
    }
}

#[test]
fn braid_angle_85_degrees_narrow_embeddability_band() {
    for base in [PAPER, PHIFREE] {
        let s = sim(&with(
            base,
            &[
                ("mesh.braid_angle_deg", "85.0"),
                ("mesh.theta_max_deg", "85.0"),
                ("mesh.theta_min_deg", "5.0"),
                ("loading.levels", "21"),
            ],
        ));
        assert!(s.problem().reference.max_theta_v() < 0.09);
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        let f = last_force_n(&s, &out);
        assert!(f > 0.0, "{f}");
        eprintln!("θ0 = 85°, φ {:?}: F(50 mm) = {f:.6} N", s.scene().phi());
    }
}

#[test]
fn braid_angle_30_degrees_needs_an_explicit_theta_min() {
    let toml = with(
        PAPER,
        &[
            ("mesh.braid_angle_deg", "30.0"),
            ("mesh.theta_max_deg", "30.0"),
            ("loading.final_displacement_mm", "30.0"),
            ("loading.levels", "21"),
        ],
    );
    // The paper's default θmin = 90° − θ0 = 60° is above θ0: it must be set explicitly.
    let e = Scene::from_toml(&unset(&toml, "mesh.theta_min_deg"), "t")
        .unwrap()
        .resolve()
        .unwrap_err();
    assert!(e.to_string().contains("mesh.theta_min_deg"), "{e}");
    for base in [toml.clone(), set(&toml, "model.phi", "\"free\"")] {
        let s = sim(&set(&base, "mesh.theta_min_deg", "10.0"));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        eprintln!("θ0 = 30°: F(30 mm) = {:.6} N", last_force_n(&s, &out));
    }
}

/// Free and periodic ends: the deepest state is the uniform helix at θmin, reached exactly;
/// one level step further is unreachable.
#[test]
fn deepest_compression_with_free_and_periodic_ends_and_one_step_past() {
    for ends in ["free", "periodic"] {
        let toml = with(
            PAPER,
            &[
                ("model.ends", &format!("\"{ends}\"")),
                ("discretization.coefficients", "23"),
            ],
        );
        let s0 = sim(&toml);
        let r = s0.reachable();
        let h0 = s0.problem().disc.basis.length();
        let expect = h0 * s0.scene().theta_min().sin() / s0.scene().theta0().sin();
        assert!(
            r.min_attained && (r.min - expect).abs() < 1e-12 * h0,
            "{r:?}"
        );
        let dmax = (h0 - r.min) * 4.0; // mm
        let s = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", &mm(dmax)),
                ("loading.levels", "11"),
            ],
        ));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        let last = out.points.last().unwrap();
        assert!((last.height - r.min).abs() < 1e-9 * h0);
        // Fully locked: the reported force is the least that holds the state; with periodic
        // ends that is the closed-form helix force at θmin.
        assert!(braidmesh::path::locking::locked_multipliers(s.problem(), &last.x).is_some());
        if ends == "periodic" {
            let p = s.problem();
            let f = uniform_force(&p.reference, p.stiffness.b, 1.0, s.scene().theta_min());
            assert!((f - last.force).abs() < 1e-9 * f, "{f} vs {}", last.force);
        }
        let f0 = out.points[0].force;
        assert!(
            f0 == 0.0 && f0.is_sign_positive(),
            "the unloaded state carries no force: {f0}"
        );
        eprintln!(
            "{ends} ends: deepest δ = {dmax:.6} mm, F = {:.6} N",
            last_force_n(&s, &out)
        );
        let past = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", &mm(dmax * 11.0 / 10.0)),
                ("loading.levels", "12"),
            ],
        ));
        let out = past.solve_path(|_| {});
        let msg = expect_unreachable(&out, 11);
        assert_good(&past, &out, 1e-7);
        eprintln!("{msg}");
    }
}

/// Clamped and pinned ends: the lowest height lies at the embeddability limit (flat end
/// layers). Deep locking converges; past the limit is unreachable, not a solver failure.
#[test]
fn deepest_compression_with_clamped_and_pinned_ends_and_past_the_limit() {
    for ends in ["clamped", "pinned"] {
        let toml = set(PAPER, "model.ends", &format!("\"{ends}\""));
        let s0 = sim(&toml);
        let r = s0.reachable();
        let dmax = (s0.problem().disc.basis.length() - r.min) * 4.0;
        assert!(dmax > 62.0 && dmax < 70.0, "{ends}: {dmax}");
        // 0, 20, 40, 60 mm converge (60 mm: the mesh is locked over most of its length) ...
        let s = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", "60.0"),
                ("loading.levels", "4"),
            ],
        ));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        eprintln!(
            "{ends}: limit {dmax:.3} mm; F(60 mm) = {:.4} N",
            last_force_n(&s, &out)
        );
        // ... and 80 mm, beyond the limit, is unreachable at level 4.
        let past = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", "80.0"),
                ("loading.levels", "5"),
            ],
        ));
        let out = past.solve_path(|_| {});
        eprintln!("{}", expect_unreachable(&out, 4));
        assert_good(&past, &out, 1e-7);
    }
}

#[test]
fn paper_path_in_three_levels_gives_the_41_level_answer() {
    for base in [PAPER, PHIFREE] {
        let fine = sim(base);
        let coarse = sim(&set(base, "loading.levels", "3"));
        let (a, b) = (run_ok(&fine), run_ok(&coarse));
        assert_good(&coarse, &b, 1e-7);
        let (fa, fb) = (last_force_n(&fine, &a), last_force_n(&coarse, &b));
        assert!((fa - fb).abs() <= 1e-7 * fa, "{fa} vs {fb}");
        eprintln!("F(50 mm): 41 levels {fa:.9} N, 3 levels {fb:.9} N");
    }
}

#[test]
fn three_hundred_forty_one_coefficients() {
    let s = sim(&with(
        PAPER,
        &[
            ("discretization.coefficients", "341"),
            ("loading.levels", "11"),
        ],
    ));
    assert_eq!(s.problem().disc.ndof, 337);
    let out = run_ok(&s);
    assert_good(&s, &out, 1e-7);
    let f341 = last_force_n(&s, &out);
    let base = sim(&set(PAPER, "loading.levels", "11"));
    let f43 = last_force_n(&base, &run_ok(&base));
    assert!((f341 - f43).abs() < 0.02 * f43, "{f341} vs {f43}");
    eprintln!("F(50 mm): n = 341 {f341:.5} N, n = 43 {f43:.5} N");
}

#[test]
fn eight_fibers_with_phi_free_scale_with_the_fiber_count() {
    let toml = set(PHIFREE, "loading.levels", "21");
    let s8 = sim(&set(&toml, "mesh.fibers", "8"));
    let s144 = sim(&toml);
    let (a, b) = (run_ok(&s8), run_ok(&s144));
    assert_good(&s8, &a, 1e-7);
    for (p, q) in a.points.iter().zip(&b.points) {
        let (f8, f144) = (
            p.force * s8.scales().force(),
            q.force * s144.scales().force(),
        );
        assert!((f8 * 144.0 / 8.0 - f144).abs() <= 1e-12 * f144.abs().max(1e-9));
        assert_eq!(p.newton_iterations, q.newton_iterations);
    }
}

#[test]
fn fibers_a_million_times_stiffer_or_softer_scale_forces_exactly() {
    let toml = set(PHIFREE, "loading.levels", "21");
    let base = sim(&toml);
    let ref_out = run_ok(&base);
    for factor in [1e6, 1e-6] {
        let s = sim(&set(&toml, "fiber.young_modulus_gpa", &mm(4.0 * factor)));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        for (p, q) in out.points.iter().zip(&ref_out.points) {
            let (f, f0) = (
                p.force * s.scales().force(),
                q.force * base.scales().force(),
            );
            assert!(
                (f / factor - f0).abs() <= 1e-10 * f0.abs().max(1e-9),
                "×{factor}, level {}: {f} vs {f0}",
                p.level
            );
            assert_eq!(p.newton_iterations, q.newton_iterations, "×{factor}");
        }
    }
}

#[test]
fn long_mesh_h0_200_r0_has_a_uniform_helix_middle() {
    // H0 = 800 mm = 200 R0; spans of about one R0 resolve the end layers.
    let s = sim(&with(
        PAPER,
        &[
            ("mesh.height_mm", "800.0"),
            ("discretization.coefficients", "203"),
            ("loading.final_displacement_mm", "300.0"),
            ("loading.levels", "11"),
        ],
    ));
    let out = run_ok(&s);
    assert_good(&s, &out, 1e-7);
    let last = out.points.last().unwrap();
    let mid = s
        .problem()
        .fields_at(&last.x, s.problem().disc.basis.length() / 2.0)[0];
    let helix = uniform_force(&s.problem().reference, s.problem().stiffness.b, 1.0, mid);
    assert!(
        (helix - last.force).abs() < 1e-3 * last.force,
        "{helix} vs {}",
        last.force
    );
}

#[test]
fn short_mesh_h0_2_r0() {
    for base in [PAPER, PHIFREE] {
        let s = sim(&with(
            base,
            &[
                ("mesh.height_mm", "8.0"),
                ("loading.final_displacement_mm", "2.0"),
                ("loading.levels", "11"),
            ],
        ));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        eprintln!("H0 = 2 R0: F(2 mm) = {:.4} N", last_force_n(&s, &out));
    }
}

/// Extension with θmax = 85° > θ0. Free ends: the tallest shape is the uniform helix at
/// θmax. Clamped ends: the tallest shape is an interior maximum of h, where the force to
/// hold it diverges (E* ~ −sqrt(h_max − h)). The path converges to within 1e-4 (free) or 1e-3 (clamped) of the
/// extension range; past the range is unreachable.
#[test]
fn extension_to_the_tallest_shape_and_past_it() {
    for (ends, reach_frac) in [("free", 1.0 - 1e-4), ("clamped", 1.0 - 1e-3)] {
        let toml = with(
            PAPER,
            &[
                ("mesh.theta_max_deg", "85.0"),
                ("model.ends", &format!("\"{ends}\"")),
            ],
        );
        let s0 = sim(&toml);
        let r = s0.reachable();
        let h0 = s0.problem().disc.basis.length();
        assert!(r.max_attained && r.max > h0, "{r:?}");
        let dmin = -(r.max - h0) * 4.0; // mm, negative
        let s = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", &mm(dmin * reach_frac)),
                ("loading.levels", "6"),
            ],
        ));
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        assert!(out.points.last().unwrap().force < 0.0);
        eprintln!(
            "{ends}: tallest δ = {dmin:.6} mm; F({:.6} mm) = {:.4} N",
            dmin * reach_frac,
            last_force_n(&s, &out)
        );
        let past = sim(&with(
            &toml,
            &[
                (
                    "loading.final_displacement_mm",
                    &mm(dmin * reach_frac * 1.2),
                ),
                ("loading.levels", "7"),
            ],
        ));
        let out = past.solve_path(|_| {});
        eprintln!("{}", expect_unreachable(&out, 6));
    }
    // With θmax = θ0 no extension at all is possible.
    let none = sim(&with(
        PAPER,
        &[
            ("loading.final_displacement_mm", "-1.0"),
            ("loading.levels", "3"),
        ],
    ));
    expect_unreachable(&none.solve_path(|_| {}), 1);
}

#[test]
fn force_control_through_the_phi_free_plateau_reports_the_snap() {
    let force = |base: &str| {
        with(
            &unset(base, "loading.final_displacement_mm"),
            &[
                ("loading.control", "\"force\""),
                ("loading.final_force_n", "1.5"),
                ("loading.levels", "26"),
                ("loading.continuation", "\"levels\""),
            ],
        )
    };
    let s = sim(&force(PHIFREE));
    let out = s.solve_path(|_| {});
    match &out.failure {
        Some(e @ Error::Snap { level, .. }) => {
            assert_eq!(*level, 15, "{e}");
            assert!(e.to_string().contains("level 15"), "{e}");
            assert_eq!(out.points.len(), 15);
            eprintln!("{e}");
        }
        other => panic!("expected a snap-through, got {other:?}"),
    }
    assert_good(&s, &out, 1e-7);
    // The Darboux path has no limit point: force control follows it.
    let d = sim(&force(PAPER));
    let out = run_ok(&d);
    assert_good(&d, &out, 1e-7);
    // ... and agrees with displacement control: prescribe the displacements it found.
    let last = out.points.last().unwrap();
    let disp = sim(&with(
        PAPER,
        &[
            (
                "loading.final_displacement_mm",
                &mm(last.displacement * 4.0),
            ),
            ("loading.levels", "26"),
        ],
    ));
    let dout = run_ok(&disp);
    let fd = dout.points.last().unwrap().force;
    assert!(
        (fd - last.force).abs() < 1e-6 * last.force,
        "{fd} vs {}",
        last.force
    );
}

#[test]
fn custom_density_runs_through_with_density() {
    #[derive(Clone, Copy)]
    struct Soft;
    impl braidmesh::model::energy::EnergyDensity for Soft {
        fn density<D: num_dual::DualNum<f64> + Copy>(
            &self,
            du: [D; 3],
            k: &braidmesh::model::energy::Stiffness,
        ) -> D {
            (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1] + du[2] * du[2] * k.b[2]) * 0.25
        }
        fn name(&self) -> String {
            "half quadratic".into()
        }
    }
    let r = resolve(&set(PAPER, "loading.levels", "11"));
    let s = Simulation::with_density(&r, Soft).unwrap();
    let out = run_ok(&s);
    let q = Simulation::new(&r).unwrap();
    let qo = run_ok(&q);
    for (a, b) in out.points.iter().zip(&qo.points) {
        assert!((2.0 * a.force - b.force).abs() <= 1e-6 * b.force.abs().max(1e-3));
    }
}

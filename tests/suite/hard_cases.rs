//! Hard cases (issue 5): each converges at every level with finite, mid-height-symmetric
//! output, or stops with an error naming the level and the reason, keeping solved levels.

use crate::hc_common;
use braidmesh::internals::model::helix::uniform_force;
use braidmesh::internals::path::continuation::{follow, Load, PathOutcome};
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
use braidmesh::Error;
use braidmesh::{PathError, PathErrorKind};
use hc_common::*;

const PHIFREE: &str = include_str!("../../paper_cases/paper-phifree-clamped.toml");

fn mm(x: f64) -> String {
    format!("{x:?}")
}

fn expect_unreachable(out: &PathOutcome, level: usize) -> String {
    assert!(
        matches!(
            out.failure.as_ref().map(|e| &e.kind),
            Some(PathErrorKind::Unreachable { .. } | PathErrorKind::PastElasticLimit { .. })
        ),
        "{:?}",
        out.failure
    );
    match &out.failure.as_ref().map(PathError::to_error) {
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

/// The last level's force against the same scene with `cut` times as many knot spans, to
/// `tol` relative: `tol` is set from what the coarse run achieves (printed).
fn final_force_against_finer(toml: &str, f: f64, tol: f64, cut: usize, what: &str) {
    let n = resolve(toml).coefficients();
    let fine_n = cut * (n - 3) + 3;
    let fine = sim(&set(
        toml,
        "discretization.coefficients",
        &format!("{fine_n}"),
    ));
    let out = run_ok(&fine);
    let ff = last_force_n(&fine, &out);
    eprintln!(
        "{what}: F = {f:.8} N, with {fine_n} coefficients {ff:.8} N (rel. {:.2e})",
        (f - ff) / ff
    );
    assert!(
        (f - ff).abs() <= tol * ff.abs(),
        "{what}: F = {f} N, finer run {ff} N"
    );
}

/// n = 43 against 4× (θ0 = 85°, 30°) or 2× (short mesh) finer spans: measured 7.3e-5 and
/// 1.3e-4 (85°, φ ≡ 0 and free), 7.2e-4 and 2.2e-4 (30°), 4.5e-6 and 5.5e-6 (short mesh;
/// its 4× finer run, 169 coefficients, does not converge at level 0: the projected
/// gradient of the reference state stalls at 1.3e-9 > 1e-9).
const TOL_85: f64 = 3e-4;
const TOL_30: f64 = 1.5e-3;
const TOL_SHORT: f64 = 2e-5;

#[test]
fn braid_angle_85_degrees_narrow_embeddability_band() {
    for base in [PAPER, PHIFREE] {
        let toml = with(
            base,
            &[
                ("mesh.braid_angle_deg", "85.0"),
                ("mesh.theta_max_deg", "85.0"),
                ("mesh.theta_min_deg", "5.0"),
                ("loading.levels", "21"),
            ],
        );
        let s = sim(&toml);
        assert!(s.problem().reference().max_theta_v() < 0.09);
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        let f = last_force_n(&s, &out);
        assert!(f > 0.0, "{f}");
        eprintln!("θ0 = 85°, φ {:?}: F(50 mm) = {f:.6} N", s.scene().phi());
        final_force_against_finer(&toml, f, TOL_85, 4, "θ0 = 85°");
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
        let t = set(&base, "mesh.theta_min_deg", "10.0");
        let s = sim(&t);
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        let f = last_force_n(&s, &out);
        eprintln!("θ0 = 30°: F(30 mm) = {f:.6} N");
        final_force_against_finer(&t, f, TOL_30, 4, "θ0 = 30°");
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
        let h0 = s0.problem().disc().basis().length();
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
        assert!(
            braidmesh::internals::path::locking::locked_multipliers(s.problem(), &last.x).is_some()
        );
        if ends == "periodic" {
            let p = s.problem();
            let f = uniform_force(p.reference(), p.stiffness().b, 1.0, s.scene().theta_min());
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

/// The continuum infimum of h with θ(0) = θ(H0) = θ0 (clamped or pinned ends; the
/// continuum has no θ_v condition to keep): θ leaves θ0 at the steepest embeddable slope
/// |θ_v| = a = 1/(R0 tanθ0), where z_v = 0, down to θmin, over a length
/// L = (θ0 − θmin)/a = (θ0 − θmin) R0 tanθ0 at each end, and stays at θmin between, where
/// z_v = sinθmin/sinθ0: h_inf = (H0 − 2L) sinθmin/sinθ0 (mm, paper mesh).
fn continuum_infimum_mm() -> f64 {
    let (r0, h0) = (4.0f64, 95.0f64);
    let (t0, tmin) = (71f64.to_radians(), 19f64.to_radians());
    let l = (t0 - tmin) * r0 * t0.tan();
    (h0 - 2.0 * l) * tmin.sin() / t0.sin()
}

/// The discrete infimum of h (clamped and pinned ends) converges to the continuum closed
/// form as the knot spans shrink, at an observed order near 1 (the end layers' transitions
/// take about one span), from above, and each is exact to the height tolerance (its
/// change over the last barrier weight). Measured, n = 23, 43, 83, 163: clamped errors
/// 8.30, 3.99, 1.73, 0.81 mm (orders 1.06, 1.21, 1.10); pinned 3.37, 1.59, 0.65, 0.32 mm.
#[test]
fn the_lowest_height_converges_to_the_continuum_infimum() {
    let exact = continuum_infimum_mm();
    for ends in ["clamped", "pinned"] {
        let mut errors = Vec::new();
        for n in [23, 43, 83, 163] {
            let toml = with(
                PAPER,
                &[
                    ("model.ends", &format!("\"{ends}\"")),
                    ("discretization.coefficients", &n.to_string()),
                ],
            );
            let s = sim(&toml);
            let r = s.reachable();
            let h0 = s.problem().disc().basis().length();
            assert!(
                !r.min_attained,
                "{ends} n = {n}: on the embeddability limit"
            );
            assert!(
                r.change <= s.scene().height_tolerance() * h0,
                "{ends} n = {n}: the infimum changed by {} over the last barrier weight",
                r.change
            );
            errors.push((r.min * 4.0 - exact, n));
        }
        eprintln!("{ends}: continuum {exact:.6} mm, errors {errors:?}");
        for w in errors.windows(2) {
            let ((e1, n1), (e2, n2)) = (w[0], w[1]);
            assert!(e2 > 0.0 && e2 < e1, "{ends}: {errors:?}");
            let order = (e1 / e2).ln() / (((n2 - 3) as f64) / ((n1 - 3) as f64)).ln();
            assert!(
                (0.9..1.4).contains(&order),
                "{ends}: order {order} ({errors:?})"
            );
        }
        // the error is about one knot span's worth of the ramp: below 2 spans at n = 163
        assert!(errors[3].0 < 2.0 * 95.0 / 160.0, "{ends}: {errors:?}");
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
        let dmax = (s0.problem().disc().basis().length() - r.min) * 4.0;
        // above the continuum infimum by at most 5 spans (the convergence test above)
        let to_continuum = 95.0 - continuum_infimum_mm() - dmax;
        assert!(
            to_continuum > 0.0 && to_continuum < 5.0 * 95.0 / 40.0,
            "{ends}: {dmax}"
        );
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
        // Just past the infimum (by three height tolerances) is unreachable too, and the
        // message names the infimum in mm.
        let h0 = s0.problem().disc().basis().length();
        let just_past = (h0 - r.min + 3.0 * s0.scene().height_tolerance() * h0) * 4.0;
        let past = sim(&with(
            &toml,
            &[
                ("loading.final_displacement_mm", &mm(just_past)),
                ("loading.levels", "2"),
            ],
        ));
        let msg = expect_unreachable(&past.solve_path(|_| {}), 1);
        assert!(msg.contains(&format!("{:.6} mm", r.min * 4.0)), "{msg}");
    }
}

/// Past the elastic limit δ* (short of the geometric infimum: the equilibrium's end layer
/// folds flat there, z_v → 0 with finite energy) a level is unreachable, and the error
/// names δ*, located by bisection to the height tolerance between the last solved level
/// and the failed one; the reachable range carries δ*. A path to a shortening just below
/// δ* converges. "Just below" is 0.002 mm: the boundary of convergence itself depends on
/// the steps taken to it by about 1e-3 mm (measured, docs/hard-cases.md), much more than
/// the tolerance the bisection locates it to on its own steps.
#[test]
fn past_the_elastic_limit_a_level_is_unreachable_and_just_below_converges() {
    for ends in ["clamped", "pinned"] {
        let toml = with(
            PAPER,
            &[
                ("model.ends", &format!("\"{ends}\"")),
                ("loading.final_displacement_mm", "65.0"),
                ("loading.levels", "14"),
            ],
        );
        let s = sim(&toml);
        let out = s.solve_path(|_| {});
        let msg = expect_unreachable(&out, 13);
        assert_good(&s, &out, 1e-7);
        let l = s
            .elastic_limit()
            .expect("the elastic limit is located")
            .clone();
        let tol = s.settings().constraint_tol;
        assert!(
            l.failed > l.displacement && l.failed - l.displacement <= tol,
            "{l:?}"
        );
        let last = out.points.last().unwrap().displacement;
        assert!(l.displacement > last && l.failed < 65.0 / 4.0, "{l:?}");
        let h0 = s.problem().disc().basis().length();
        assert!((l.height - (h0 - l.displacement)).abs() < 1e-14);
        assert!(l.margin > 0.0 && l.margin < 0.05 && l.force > 0.0, "{l:?}");
        let r = s.reachable_range();
        assert!(l.displacement * 4.0 < r.max_compression_mm);
        assert_eq!(r.elastic_limit_mm, Some(l.displacement * 4.0));
        for needle in [
            format!("δ* = {:.6} mm", l.displacement * 4.0),
            format!("v = {:.3} mm", l.v * 4.0),
            format!("{:.6} mm", s.reachable().min * 4.0),
            "folding flat".to_string(),
        ] {
            assert!(msg.contains(&needle), "{ends}: `{needle}` not in {msg}");
        }
        eprintln!("{ends}: δ* = {:.6} mm; {msg}", l.displacement * 4.0);
        // just below δ*: converges
        let below = sim(&with(
            &toml,
            &[
                (
                    "loading.final_displacement_mm",
                    &mm(l.displacement * 4.0 - 0.002),
                ),
                ("loading.levels", "27"),
            ],
        ));
        let ok = run_ok(&below);
        assert_good(&below, &ok, 1e-7);
        assert!(below.elastic_limit().is_none());
    }
}

/// Path independence, not accuracy: the state at 50 mm is the same minimum whether it is
/// reached in 2 steps or in 40.
#[test]
fn the_final_state_does_not_depend_on_the_number_of_levels() {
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

/// n = 341 against the finer n = 683 run of `tests/data/paper_reference.csv` (see
/// `tests/suite/si_values.rs` for the command that wrote it), at δ = 5, 10, …, 50 mm: before
/// locking to 1e-8, in the locked regime to 2e-4 (n = 341 is within 2.1e-9 and 5.6e-5
/// there: `write_reference` prints it).
#[test]
fn three_hundred_forty_one_coefficients_against_a_finer_run() {
    let s = sim(&with(
        PAPER,
        &[
            ("discretization.coefficients", "341"),
            ("loading.levels", "11"),
        ],
    ));
    assert_eq!(s.problem().disc().ndof(), 337);
    let out = run_ok(&s);
    assert_good(&s, &out, 1e-7);
    let fine: Vec<(f64, f64, f64)> = include_str!("../data/paper_reference.csv")
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("darboux,683,"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(3).map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[4])
        })
        .collect();
    assert_eq!(fine.len(), 41);
    for pt in out.points.iter().skip(1) {
        let (d, f, min_theta) = fine[4 * pt.level];
        let got = pt.force * s.scales().force();
        assert!((pt.displacement * 4.0 - d).abs() < 1e-9);
        let tol = if min_theta > 19.5 { 1e-8 } else { 2e-4 };
        assert!(
            (got - f).abs() <= tol * f,
            "δ = {d} mm: n = 341 {got} N, n = 683 {f} N (rel. {:.1e})",
            (got - f) / f
        );
    }
}

/// The scaling is exact: forces are scaled by Nf B1/R0², so 8 fibers solve the identical
/// scaled problem (same iterations) and F scales with Nf to round-off. Not a physics check.
#[test]
fn the_fiber_count_scaling_is_exact_for_8_fibers_with_phi_free() {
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

/// The scaling is exact: the scaled problem does not depend on E, so the same iterations
/// give F ∝ E to round-off. Not a physics check.
#[test]
fn the_stiffness_scaling_is_exact_for_fibers_a_million_times_stiffer_or_softer() {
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
        .fields_at(&last.x, s.problem().disc().basis().length() / 2.0)[0];
    let helix = uniform_force(s.problem().reference(), s.problem().stiffness().b, 1.0, mid);
    assert!(
        (helix - last.force).abs() < 1e-3 * last.force,
        "{helix} vs {}",
        last.force
    );
}

#[test]
fn short_mesh_h0_2_r0() {
    for base in [PAPER, PHIFREE] {
        let t = with(
            base,
            &[
                ("mesh.height_mm", "8.0"),
                ("loading.final_displacement_mm", "2.0"),
                ("loading.levels", "11"),
            ],
        );
        let s = sim(&t);
        let out = run_ok(&s);
        assert_good(&s, &out, 1e-7);
        let f = last_force_n(&s, &out);
        eprintln!("H0 = 2 R0: F(2 mm) = {f:.4} N");
        final_force_against_finer(&t, f, TOL_SHORT, 2, "H0 = 2 R0");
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
        let h0 = s0.problem().disc().basis().length();
        assert!(r.max_attained && r.max > h0, "{r:?}");
        if ends == "free" {
            // the uniform helix at θmax: H0 sinθmax / sinθ0, reached exactly
            let tallest = h0 * 85f64.to_radians().sin() / 71f64.to_radians().sin();
            assert!(
                (r.max - tallest).abs() <= 1e-12 * h0,
                "{} vs {tallest}",
                r.max
            );
        }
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
    // The independent value: the limit load is the peak of the displacement-controlled
    // φ-free path (F(δ) rises to a maximum near 24 mm, then falls), found here on 0.05 mm
    // steps; the snap is at the first force level above it (levels of 1.5/25 = 0.06 N).
    let peak = {
        let r0 = s.scales().length * 1e3;
        let mut loads: Vec<Load> = (0..16)
            .map(|k| Load::Displacement(1.25 * k as f64 / r0))
            .collect();
        loads.extend((0..=200).map(|k| Load::Displacement((20.0 + 0.05 * k as f64) / r0)));
        let path = follow(s.problem(), &loads, s.settings(), |_| {});
        assert!(path.failure.is_none());
        let f: Vec<f64> = path
            .points
            .iter()
            .map(|p| p.force * s.scales().force())
            .collect();
        // the first local maximum (the force rises again once the core locks, ≈ 29 mm)
        let i = (17..f.len() - 1)
            .find(|&i| f[i] >= f[i - 1] && f[i] >= f[i + 1])
            .expect("a peak");
        // parabola through the three levels around the largest force
        let (a, b, c) = (f[i - 1], f[i], f[i + 1]);
        b + (a - c).powi(2) / (8.0 * (2.0 * b - a - c))
    };
    let step = 1.5 / 25.0;
    let expect = (peak / step).ceil() as usize;
    assert!(
        (peak / step - (peak / step).round()).abs() > 0.05,
        "peak {peak} N too close to a force level to predict the snap level"
    );
    let out = s.solve_path(|_| {});
    match &out.failure.as_ref().map(PathError::to_error) {
        Some(e @ Error::Snap { level, .. }) => {
            eprintln!("φ-free peak force {peak:.6} N: snap expected at level {expect}");
            assert_eq!(*level, expect, "{e}");
            assert!(e.to_string().contains(&format!("level {expect}")), "{e}");
            assert_eq!(out.points.len(), expect);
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
    impl braidmesh::internals::model::energy::EnergyDensity for Soft {
        fn density<D: num_dual::DualNum<f64> + Copy>(
            &self,
            du: [D; 3],
            k: &braidmesh::internals::model::energy::Stiffness,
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

/// n = 1000 converges at the default tolerances: φ ≡ 0 here, at 0, 20 and 40 mm (40 mm is
/// in the locked regime). About 10 s in the test profile on the loaded machine. The largest
/// count validation accepts, `MAX_COEFFICIENTS` (4096; the round-off floor of the projected
/// gradient, which grows like n³, passes the default 1e-9 from n ≈ 1400, and the solver
/// stops there as converged, `src/solver/trust_region.rs`), φ free at 1000 and periodic ends
/// at their limit are in the ignored test below.
#[test]
fn the_largest_accepted_coefficient_count_converges_phi_zero() {
    largest_n_converges(PAPER, 1000, true);
}

/// φ ≡ 0 at n = `MAX_COEFFICIENTS` (4096), φ free at n = 1000 and periodic ends at n = 400
/// (their limit), each at 0, 20 and 40 mm (φ free and periodic measured 55 s and 70 s in the
/// test profile on the loaded machine; φ ≡ 0 at 4096 about 4 min, the difference of two timed filtered runs, 315 s with it and 70 s without):
/// `cargo test --test suite -- --ignored --nocapture hard_cases::the_largest_accepted`.
#[test]
#[ignore]
fn the_largest_accepted_coefficient_counts_converge_phi_free_and_periodic() {
    largest_n_converges(PAPER, braidmesh::internals::scene::MAX_COEFFICIENTS, true);
    largest_n_converges(PHIFREE, 1000, true);
    // periodic ends stay a uniform helix, unlocked until 62.29 mm
    largest_n_converges(
        &set(PAPER, "model.ends", "\"periodic\""),
        braidmesh::internals::scene::MAX_COEFFICIENTS_PERIODIC,
        false,
    );
}

fn largest_n_converges(base: &str, n: usize, locks: bool) {
    let s = sim(&with(
        base,
        &[
            ("discretization.coefficients", &n.to_string()),
            ("loading.final_displacement_mm", "40.0"),
            ("loading.levels", "3"),
        ],
    ));
    assert_eq!(s.settings().gradient_tol, 1e-9, "the default tolerance");
    let t = std::time::Instant::now();
    let out = run_ok(&s);
    assert_eq!(out.points.len(), 3);
    let last = out.points.last().unwrap();
    let h0 = s.problem().disc().basis().length();
    assert!((last.displacement * 4.0 - 40.0).abs() <= 1e-9 * 95.0);
    assert!(last.height < h0);
    // locked over part of the length at 40 mm
    let theta_min = s.scene().theta_min();
    let locked = (0..=200).any(|k| {
        let v = h0 * k as f64 / 200.0;
        (s.problem().fields_at(&last.x, v)[0] - theta_min).abs() < 1e-6
    });
    assert_eq!(
        locked, locks,
        "40 mm is in the locked regime (not with periodic ends)"
    );
    eprintln!(
        "n = {n}: F(40 mm) = {:.6} N, {:.1} s",
        last_force_n(&s, &out),
        t.elapsed().as_secs_f64()
    );
}

//! `[discretization] lock_front`: the fitted lock fronts against the coefficient bounds on
//! the paper case, both φ modes, clamped and pinned ends.

use braidmesh::internals::discretization::LockFront;
use braidmesh::{run, RunResult, Scene, PAPER_CASE};

fn scene(lock_front: &str, ends: &str, phi: &str, n: usize) -> Scene {
    let text = PAPER_CASE
        .replace("ends = \"clamped\"", &format!("ends = \"{ends}\""))
        .replace("phi = \"zero\"", &format!("phi = \"{phi}\""))
        .replace(
            "quadrature_points = 3",
            &format!("quadrature_points = 3\nlock_front = \"{lock_front}\""),
        )
        .replace("coefficients = 43", &format!("coefficients = {n}"))
        .replace("levels = 41", "levels = 21");
    Scene::from_toml(&text, "lock front").expect("the scene parses")
}

fn last_force(r: &RunResult) -> f64 {
    r.rows.last().expect("levels").force_n
}

/// The scene key selects the formulation (exactly these names), and a wrong name is an
/// error naming the key.
#[test]
fn scene_key_selects_the_formulation() {
    let f = scene("fitted", "clamped", "zero", 43).resolve().unwrap();
    assert_eq!(f.lock_front(), LockFront::Fitted);
    let b = scene("coefficient_bounds", "clamped", "zero", 43)
        .resolve()
        .unwrap();
    assert_eq!(b.lock_front(), LockFront::CoefficientBounds);
    let default = Scene::from_toml(PAPER_CASE, "paper")
        .unwrap()
        .resolve()
        .unwrap();
    assert_eq!(default.lock_front(), LockFront::Fitted);
    let err = Scene::from_toml(
        &PAPER_CASE.replace(
            "quadrature_points = 3",
            "quadrature_points = 3\nlock_front = \"knots\"",
        ),
        "bad",
    )
    .expect_err("an unknown formulation is an error")
    .to_string();
    assert!(err.contains("lock_front"), "{err}");
}

/// At n = 43 the fitted fronts give the force at 50 mm of a much finer coefficient-bound
/// run (n = 341: order-2 error about 1e-4 there), θ stays in [θmin, θmax], and the locked
/// levels are fitted, for both φ modes and clamped and pinned ends.
#[test]
fn fitted_fronts_at_n43_match_fine_coefficient_bounds() {
    for (ends, phi) in [
        ("clamped", "zero"),
        ("pinned", "zero"),
        ("clamped", "free"),
        ("pinned", "free"),
    ] {
        let fit = run(&scene("fitted", ends, phi, 43)).unwrap();
        assert!(fit.failure.is_none(), "{ends} {phi}: {:?}", fit.failure);
        assert!(
            fit.fitted.iter().filter(|d| d.is_some()).count() >= 3,
            "{ends} {phi}: the locked levels are fitted"
        );
        assert!(
            fit.unfitted_levels.is_empty(),
            "{ends} {phi}: levels left with the coefficient bounds: {:?}",
            fit.unfitted_levels
        );
        for r in &fit.rows {
            assert!(
                r.min_theta_deg >= 19.0 - 1e-9,
                "{ends} {phi}: {}",
                r.min_theta_deg
            );
        }
        let coarse = run(&scene("coefficient_bounds", ends, phi, 43)).unwrap();
        let fine = run(&scene("coefficient_bounds", ends, phi, 341)).unwrap();
        let (ff, fc, f341) = (last_force(&fit), last_force(&coarse), last_force(&fine));
        let (ef, ec) = ((ff - f341).abs() / f341, (fc - f341).abs() / f341);
        assert!(ef < 5e-4, "{ends} {phi}: fitted {ff} vs n = 341 {f341}");
        assert!(ef < 0.2 * ec, "{ends} {phi}: fitted {ef:e}, bounds {ec:e}");
    }
}

/// The locked length of the φ-free paper case at n = 43 within 0.02 mm (the goal of issue
/// 12 is 0.05 mm) of an independent fine run, where the locked interval opens (32.5 mm) and
/// at 50 mm, clamped and pinned. The reference values are the fitted fronts at n = 341,
/// q = 5, tol = 1e-10 with uniform spans in the patches (the formulation before the
/// grading toward the fronts), from
/// `braidmesh run` of `paper_cases/paper-phifree-clamped.toml` with `ends`, `coefficients
/// = 341`, `quadrature_points = 5`, `[solver] gradient_tolerance = 1e-10`,
/// `height_tolerance = 1e-11` (`locked_length_mm` of its `path.csv`). With uniform spans in
/// the free patches n = 43 was off by 0.029 to 0.065 mm at these levels.
#[test]
fn phi_free_locked_length_at_n43_is_within_0_02_mm_of_a_fine_run() {
    for (ends, at_32_5, at_50) in [
        ("clamped", 7.134710754373724, 49.481382976709504),
        ("pinned", 3.3599732514077725, 45.251777038062336),
    ] {
        let r = run(&scene("fitted", ends, "free", 43)).unwrap();
        assert!(r.failure.is_none(), "{ends}: {:?}", r.failure);
        for (mm, want) in [(32.5, at_32_5), (50.0, at_50)] {
            let row = r
                .rows
                .iter()
                .find(|x| (x.displacement_mm - mm).abs() < 1e-6)
                .expect("the level");
            let err = row.locked_length_mm - want;
            assert!(
                err.abs() < 0.02,
                "{ends} at {mm} mm: locked length {} against {want} (error {err:+.4} mm)",
                row.locked_length_mm
            );
        }
    }
}

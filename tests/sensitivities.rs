//! `[output] sensitivities`: the exact dF/dp of the path against central finite differences
//! of solved paths, for every supported key, φ ≡ 0 and φ free, at levels before and inside
//! the locked regime; the scene rules; the `path.csv` columns.

use braidmesh::io::scene::Scene;
use braidmesh::run::sensitivities::column_of;
use braidmesh::{run, RunResult, PAPER_CASE};

/// The paper case, coarse (13 coefficients), six levels to 40 mm (0, 8, …, 40 mm: the
/// lock onset of this discretization lies between 32 and 40 mm), coefficient bounds,
/// tight solver tolerances (the finite differences divide the solver's error by h).
fn base(phi: &str, extra: &str) -> Scene {
    let text = PAPER_CASE
        .replace("phi = \"zero\"", &format!("phi = \"{phi}\""))
        .replace(
            "quadrature_points = 3",
            "quadrature_points = 3\nlock_front = \"coefficient_bounds\"",
        )
        .replace("coefficients = 43", "coefficients = 13")
        .replace("levels = 41", "levels = 6")
        .replace("final_displacement_mm = 50.0", "final_displacement_mm = 40.0")
        .replace("profiles_at_mm = [0, 10, 20, 30, 40, 50]", "profiles_at_mm = []")
        + extra
        + "\n[solver]\ngradient_tolerance = 1e-12\nheight_tolerance = 1e-13\n";
    Scene::from_toml(&text, "sensitivities").expect("the scene parses")
}

/// The scene with the value of `key` moved by `dv` (in the key's unit).
fn nudge(s: &Scene, key: &str, dv: f64) -> Scene {
    let mut s = s.clone();
    let add = |v: &mut Option<f64>| *v = Some(v.expect("set") + dv);
    match key {
        "fiber.diameter_mm" => add(&mut s.fiber.diameter_mm),
        "fiber.young_modulus_gpa" => add(&mut s.fiber.young_modulus_gpa),
        "fiber.poisson_ratio" => add(&mut s.fiber.poisson_ratio),
        "fiber.bending_stiffness_nm2" => add(&mut s.fiber.bending_stiffness_nm2),
        "fiber.torsional_stiffness_nm2" => add(&mut s.fiber.torsional_stiffness_nm2),
        "mesh.fibers" => s.mesh.fibers += dv as i64,
        "mesh.radius_mm" => s.mesh.radius_mm += dv,
        "mesh.height_mm" => s.mesh.height_mm += dv,
        k => {
            let j: usize = k
                .trim_start_matches("model.superquadratic.quartic_nm4[")
                .trim_end_matches(']')
                .parse()
                .expect("a quartic key");
            s.model.superquadratic.as_mut().expect("superquadratic").quartic_nm4[j] += dv;
        }
    }
    s.output.sensitivities.clear();
    s
}

fn solved(s: &Scene) -> RunResult {
    let r = run(s).expect("the scene is valid");
    assert!(r.failure.is_none(), "{:?}", r.failure);
    r
}

/// For each key with its finite-difference step: the exact column against
/// (F(p + h) − F(p − h)) / 2h at every level, within 1e-4 of the largest |dF/dp| of the
/// path (the central difference's own error, O(h²) plus the solver's error over h, is
/// below 1e-5 of it at these steps). Returns the locked length at each level.
fn check_keys(scene: &Scene, keys: &[(&str, f64)]) -> Vec<f64> {
    let mut s = scene.clone();
    s.output.sensitivities = keys.iter().map(|(k, _)| k.to_string()).collect();
    let r = solved(&s);
    assert_eq!(r.rows.len(), 6);
    for &(key, h) in keys {
        let exact = r.column(&column_of(key)).expect("the column");
        let plus = solved(&nudge(scene, key, h));
        let minus = solved(&nudge(scene, key, -h));
        let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0, "{key}: dF/dp vanishes along the path");
        for (i, e) in exact.iter().enumerate() {
            let fd = (plus.rows[i].force_n - minus.rows[i].force_n) / (2.0 * h);
            eprintln!("DBG {key} {} mm locked {}: exact {e:e} fd {fd:e} rel {:e}", r.rows[i].displacement_mm, r.rows[i].locked_length_mm, (e - fd).abs() / scale);
            assert!(
                (e - fd).abs() <= 1e-4 * scale,
                "{key} at {} mm: exact {e:e}, central difference {fd:e} (scale {scale:e})",
                r.rows[i].displacement_mm
            );
        }
    }
    r.rows.iter().map(|row| row.locked_length_mm).collect()
}

const SECTION_KEYS: [(&str, f64); 6] = [
    ("fiber.diameter_mm", 1e-4),
    ("fiber.young_modulus_gpa", 1e-3),
    ("fiber.poisson_ratio", 1e-4),
    ("mesh.fibers", 2.0),
    ("mesh.radius_mm", 1e-3),
    ("mesh.height_mm", 1e-2),
];

#[test]
fn section_keys_match_finite_differences_phi_zero() {
    let locked = check_keys(&base("zero", ""), &SECTION_KEYS);
    // Levels before the locked regime and inside it are both checked.
    assert!(locked[1] == 0.0 && *locked.last().unwrap() > 0.0, "{locked:?}");
}

#[test]
fn section_keys_match_finite_differences_phi_free() {
    let locked = check_keys(&base("free", ""), &SECTION_KEYS);
    assert!(locked[1] == 0.0 && *locked.last().unwrap() > 0.0, "{locked:?}");
}

#[test]
fn stiffness_and_quartic_keys_match_finite_differences() {
    let mut s = base(
        "zero",
        "\n[model.superquadratic]\nquartic_nm4 = [2e-11, 3e-11, 1e-11]\n",
    );
    s.model.energy = "superquadratic".to_string().into();
    s.fiber.diameter_mm = None;
    s.fiber.young_modulus_gpa = None;
    s.fiber.poisson_ratio = None;
    s.fiber.bending_stiffness_nm2 = Some(1.12e-6);
    s.fiber.torsional_stiffness_nm2 = Some(7.85e-7);
    check_keys(
        &s,
        &[
            ("fiber.bending_stiffness_nm2", 1e-10),
            ("fiber.torsional_stiffness_nm2", 1e-10),
            ("model.superquadratic.quartic_nm4[0]", 1e-14),
            ("model.superquadratic.quartic_nm4[1]", 1e-14),
            ("model.superquadratic.quartic_nm4[2]", 1e-14),
        ],
    );
}

/// Without `[output] sensitivities` nothing is computed and no column is written.
#[test]
fn only_computed_when_requested() {
    let r = solved(&base("zero", ""));
    assert!(r.sensitivity_keys.is_empty() && r.sensitivities.is_empty());
    let csv = braidmesh::io::output::path_csv(&r).unwrap();
    assert!(!csv.contains("dforce_d_"));
}

/// Unknown and unsupported keys and combinations are errors naming
/// `output.sensitivities` (and, for an unknown key, listing the allowed ones).
#[test]
fn scene_rules() {
    let err = |s: &Scene| s.resolve().expect_err("refused").to_string();
    let mut s = base("zero", "");
    s.output.sensitivities = vec!["mesh.colour".into()];
    let e = err(&s);
    assert!(
        e.contains("output.sensitivities") && e.contains("mesh.radius_mm"),
        "{e}"
    );
    s.output.sensitivities = vec!["mesh.braid_angle_deg".into()];
    assert!(err(&s).contains("not supported"), "{}", err(&s));
    s.output.sensitivities = vec!["mesh.height_mm".into(), "mesh.height_mm".into()];
    assert!(err(&s).contains("twice"));
    s.output.sensitivities = vec!["fiber.bending_stiffness_nm2".into()];
    assert!(err(&s).contains("stiffnesses"));
    s.output.sensitivities = vec!["model.superquadratic.quartic_nm4[0]".into()];
    assert!(err(&s).contains("superquadratic"));
    // The default formulation (fitted fronts) is refused, naming the key to change.
    let mut d = Scene::from_toml(PAPER_CASE, "paper").unwrap();
    d.output.sensitivities = vec!["mesh.height_mm".into()];
    let e = err(&d);
    assert!(
        e.contains("output.sensitivities") && e.contains("coefficient_bounds"),
        "{e}"
    );
}

//! Bad input: every out-of-range field, wrong types, unknown keys, a missing scene file and
//! an unwritable output folder make `braidmesh run` exit non-zero with one line naming the
//! field (or file) and what is allowed, leaving no output. The scene reader is fuzzed.

use crate::hc_common;
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
use hc_common::*;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::scratch;
use scratch::BIN;

/// Run the binary on `toml`; return its one stderr line. Asserts the exit code, the single
/// line, and that the output folder was not created.
fn run_bad(tag: &str, toml: &str) -> String {
    let dir = scratch::scratch("bad", tag);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, toml).unwrap();
    let out = dir.join("out");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{tag}: exit status {:?}", o.status);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{tag}: not one line:\n{err}"
    );
    assert!(err.starts_with("error: "), "{tag}: {err}");
    assert!(!out.exists(), "{tag}: output folder was created");
    err.trim_end().to_string()
}

fn expect(tag: &str, toml: &str, needles: &[&str]) {
    let line = run_bad(tag, toml);
    for n in needles {
        assert!(line.contains(n), "{tag}: `{n}` not in: {line}");
    }
    // The library says the same.
    let lib = Scene::from_toml(toml, "scene.toml").and_then(|s| {
        let r = s.resolve()?;
        Simulation::new(&r).map(|_| ())
    });
    let e = lib.expect_err(tag).to_string();
    for n in needles {
        assert!(e.contains(n), "{tag} (library): `{n}` not in: {e}");
    }
}

macro_rules! bad {
    ($name:ident, $changes:expr, $needles:expr) => {
        #[test]
        fn $name() {
            expect(stringify!($name), &with(PAPER, &$changes), &$needles);
        }
    };
}

// θ0 outside (0°, 90°)
bad!(
    braid_angle_zero,
    [("mesh.braid_angle_deg", "0.0")],
    ["mesh.braid_angle_deg", "(0, 90)"]
);
bad!(
    braid_angle_90,
    [("mesh.braid_angle_deg", "90.0")],
    ["mesh.braid_angle_deg", "(0, 90)"]
);
bad!(
    braid_angle_negative,
    [("mesh.braid_angle_deg", "-10.0")],
    ["mesh.braid_angle_deg", "(0, 90)"]
);
bad!(
    braid_angle_above_90,
    [("mesh.braid_angle_deg", "120.0")],
    ["mesh.braid_angle_deg", "(0, 90)"]
);
// θmin ≥ θ0, θmax < θ0, θmax ≥ 90°
bad!(
    theta_min_equal_theta0,
    [("mesh.theta_min_deg", "71.0")],
    ["mesh.theta_min_deg", "(0, braid_angle_deg = 71)"]
);
bad!(
    theta_min_above_theta0,
    [("mesh.theta_min_deg", "80.0")],
    ["mesh.theta_min_deg", "(0, braid_angle_deg = 71)"]
);
bad!(
    theta_min_zero,
    [("mesh.theta_min_deg", "0.0")],
    ["mesh.theta_min_deg", "(0, braid_angle_deg = 71)"]
);
bad!(
    theta_max_below_theta0,
    [("mesh.theta_max_deg", "70.0")],
    ["mesh.theta_max_deg", "[braid_angle_deg = 71, 90)"]
);
bad!(
    theta_max_90,
    [("mesh.theta_max_deg", "90.0")],
    ["mesh.theta_max_deg", "[braid_angle_deg = 71, 90)"]
);
// non-positive sizes and stiffnesses
bad!(
    radius_zero,
    [("mesh.radius_mm", "0.0")],
    ["mesh.radius_mm", "> 0"]
);
bad!(
    radius_negative,
    [("mesh.radius_mm", "-4.0")],
    ["mesh.radius_mm", "> 0"]
);
bad!(
    height_zero,
    [("mesh.height_mm", "0.0")],
    ["mesh.height_mm", "> 0"]
);
bad!(
    diameter_negative,
    [("fiber.diameter_mm", "-0.1")],
    ["fiber.diameter_mm", "> 0"]
);
bad!(
    young_modulus_zero,
    [("fiber.young_modulus_gpa", "0.0")],
    ["fiber.young_modulus_gpa", "> 0"]
);
bad!(
    poisson_ratio_half,
    [("fiber.poisson_ratio", "0.5")],
    ["fiber.poisson_ratio", "(-1, 0.5)"]
);
bad!(
    poisson_ratio_minus_one,
    [("fiber.poisson_ratio", "-1.0")],
    ["fiber.poisson_ratio", "(-1, 0.5)"]
);
#[test]
fn bending_stiffness_zero() {
    let t = direct_stiffness("0.0", "7.8e-7");
    expect(
        "bending_stiffness_zero",
        &t,
        &["fiber.bending_stiffness_nm2", "> 0"],
    );
}
#[test]
fn torsional_stiffness_negative() {
    let t = direct_stiffness("1.1e-6", "-7.8e-7");
    expect(
        "torsional_stiffness_negative",
        &t,
        &["fiber.torsional_stiffness_nm2", "> 0"],
    );
}
#[test]
fn section_and_stiffness_both_given() {
    let t = set(PAPER, "fiber.bending_stiffness_nm2", "1e-6");
    expect(
        "section_and_stiffness_both_given",
        &t,
        &["fiber", "not both"],
    );
}
fn direct_stiffness(b: &str, t: &str) -> String {
    let s = unset(
        &unset(
            &unset(PAPER, "fiber.diameter_mm"),
            "fiber.young_modulus_gpa",
        ),
        "fiber.poisson_ratio",
    );
    with(
        &s,
        &[
            ("fiber.bending_stiffness_nm2", b),
            ("fiber.torsional_stiffness_nm2", t),
        ],
    )
}
// fibers < 2 or odd
bad!(
    fibers_zero,
    [("mesh.fibers", "0")],
    ["mesh.fibers", "even number ≥ 2"]
);
bad!(
    fibers_one,
    [("mesh.fibers", "1")],
    ["mesh.fibers", "even number ≥ 2"]
);
bad!(
    fibers_odd,
    [("mesh.fibers", "143")],
    ["mesh.fibers", "even number ≥ 2"]
);
bad!(
    fibers_negative,
    [("mesh.fibers", "-2")],
    ["mesh.fibers", "even number ≥ 2"]
);
// too few coefficients for the end conditions
bad!(
    coefficients_clamped_4,
    [("discretization.coefficients", "4")],
    ["discretization.coefficients", "5..=4096", "clamped"]
);
bad!(
    coefficients_pinned_3,
    [
        ("discretization.coefficients", "3"),
        ("model.ends", "\"pinned\"")
    ],
    ["discretization.coefficients", "4..=4096", "pinned"]
);
bad!(
    coefficients_periodic_2,
    [
        ("discretization.coefficients", "2"),
        ("model.ends", "\"periodic\"")
    ],
    ["discretization.coefficients", "4..=400"]
);
bad!(
    coefficients_negative,
    [("discretization.coefficients", "-43")],
    ["discretization.coefficients", "5..=4096"]
);
// quadrature points out of range
bad!(
    quadrature_zero,
    [("discretization.quadrature_points", "0")],
    ["discretization.quadrature_points", "2..=16"]
);
bad!(
    quadrature_too_many,
    [("discretization.quadrature_points", "17")],
    ["discretization.quadrature_points", "2..=16"]
);
// NaN and infinite values
bad!(
    radius_nan,
    [("mesh.radius_mm", "nan")],
    ["mesh.radius_mm", "finite"]
);
bad!(
    height_inf,
    [("mesh.height_mm", "inf")],
    ["mesh.height_mm", "finite"]
);
bad!(
    braid_angle_nan,
    [("mesh.braid_angle_deg", "nan")],
    ["mesh.braid_angle_deg", "finite"]
);
bad!(
    theta_min_minus_inf,
    [("mesh.theta_min_deg", "-inf")],
    ["mesh.theta_min_deg", "finite"]
);
bad!(
    theta_max_nan,
    [("mesh.theta_max_deg", "nan")],
    ["mesh.theta_max_deg", "finite"]
);
bad!(
    diameter_inf,
    [("fiber.diameter_mm", "inf")],
    ["fiber.diameter_mm", "finite"]
);
bad!(
    poisson_nan,
    [("fiber.poisson_ratio", "nan")],
    ["fiber.poisson_ratio", "finite"]
);
bad!(
    displacement_nan,
    [("loading.final_displacement_mm", "nan")],
    ["loading.final_displacement_mm", "finite"]
);
bad!(
    probe_inf,
    [("output.probe_v_fraction", "inf")],
    ["output.probe_v_fraction", "finite"]
);
bad!(
    profile_nan,
    [("output.profiles_at_mm", "[0.0, nan]")],
    ["output.profiles_at_mm[1]", "finite"]
);
bad!(
    gradient_tolerance_inf,
    [("solver.gradient_tolerance", "inf")],
    ["solver.gradient_tolerance", "finite"]
);
bad!(
    quartic_nan,
    [
        ("model.energy", "\"superquadratic\""),
        ("model.superquadratic.quartic_nm4", "[0.0, nan, 0.0]")
    ],
    ["model.superquadratic.quartic_nm4[1]", "finite"]
);
// other ranges
bad!(
    quartic_negative,
    [
        ("model.energy", "\"superquadratic\""),
        ("model.superquadratic.quartic_nm4", "[0.0, -1.0, 0.0]")
    ],
    ["model.superquadratic.quartic_nm4[1]", "≥ 0"]
);
bad!(
    superquadratic_without_table,
    [("model.energy", "\"superquadratic\"")],
    ["model.superquadratic", "quartic_nm4"]
);
bad!(
    unknown_energy,
    [("model.energy", "\"cubic\"")],
    ["model.energy", "\"quadratic\", \"superquadratic\""]
);
bad!(
    levels_one,
    [("loading.levels", "1")],
    ["loading.levels", "2..=1000000"]
);
bad!(
    displacement_beyond_height,
    [("loading.final_displacement_mm", "95.0")],
    ["loading.final_displacement_mm", "below the height 95"]
);
bad!(
    probe_above_one,
    [("output.probe_v_fraction", "1.5")],
    ["output.probe_v_fraction", "[0, 1]"]
);
bad!(
    profile_points_one,
    [("output.profile_points", "1")],
    ["output.profile_points", "2..=1000000"]
);
bad!(
    gradient_tolerance_negative,
    [("solver.gradient_tolerance", "-1e-9")],
    ["solver.gradient_tolerance", "> 0"]
);
bad!(
    height_tolerance_zero,
    [("solver.height_tolerance", "0.0")],
    ["solver.height_tolerance", "> 0"]
);
bad!(
    front_tolerance_zero,
    [("solver.front_tolerance", "0.0")],
    ["solver.front_tolerance", "> 0"]
);
bad!(
    front_tolerance_too_large,
    [("solver.front_tolerance", "0.01")],
    ["solver.front_tolerance", "at most"]
);
bad!(
    max_newton_zero,
    [("solver.max_newton_iterations", "0")],
    ["solver.max_newton_iterations", "≥ 1"]
);
bad!(
    name_empty,
    [("name", "\"\"")],
    ["name", "must not be empty"]
);
bad!(
    name_with_slash,
    [("name", "\"a/b\"")],
    ["name", "folder name"]
);
bad!(
    force_with_displacement_control,
    [("loading.final_force_n", "1.0")],
    ["loading.final_force_n", "control = \"force\""]
);
// wrong types
bad!(
    type_string_for_number,
    [("mesh.radius_mm", "\"four\"")],
    ["mesh.radius_mm", "expected a number"]
);
bad!(
    type_float_for_integer,
    [("mesh.fibers", "144.5")],
    ["mesh.fibers", "expected an integer"]
);
bad!(
    type_bool_for_integer,
    [("loading.levels", "true")],
    ["loading.levels", "expected an integer"]
);
bad!(
    type_number_for_enum,
    [("model.phi", "3")],
    ["model.phi", "\"zero\", \"free\""]
);
bad!(
    type_number_for_control,
    [("loading.control", "1")],
    ["loading.control", "\"displacement\", \"force\""]
);
bad!(
    unknown_variant,
    [("model.ends", "\"glued\"")],
    ["model.ends", "clamped", "pinned", "free", "periodic"]
);
bad!(
    type_array_element,
    [("output.profiles_at_mm", "[0, \"x\"]")],
    ["output.profiles_at_mm", "expected a number"]
);
bad!(
    type_table_for_number,
    [("mesh.height_mm", "{ value = 95 }")],
    ["mesh.height_mm"]
);
// unknown keys
bad!(
    unknown_key_in_table,
    [("mesh.radius_in", "3.0")],
    ["mesh.radius_in", "expected one of", "radius_mm"]
);
bad!(
    unknown_table,
    [("solverr.x", "1")],
    ["solverr", "expected one of"]
);
bad!(
    unknown_top_level_key,
    [("colour", "\"red\"")],
    ["colour", "expected one of"]
);
#[test]
fn missing_required_field() {
    expect(
        "missing_required_field",
        &unset(PAPER, "mesh.radius_mm"),
        &["mesh", "missing field `radius_mm`"],
    );
}
#[test]
fn syntax_error_is_one_line() {
    let t = PAPER.replace("radius_mm = 4.0", "radius_mm = ");
    let line = run_bad("syntax_error_is_one_line", &t);
    assert!(
        line.contains("mesh.radius_mm") && line.contains("line 5"),
        "{line}"
    );
}
#[test]
fn not_utf8() {
    let dir = scratch::scratch("bad", "not_utf8");
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, [0xffu8, 0xfe, 0x00]).unwrap();
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("scene.toml"), "{err}");
    assert!(!dir.join("out").exists());
}

// files
#[test]
fn missing_scene_file() {
    let dir = scratch::scratch("bad", "missing_scene_file");
    let o = Command::new(BIN)
        .arg("run")
        .arg(dir.join("nope.toml"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("nope.toml") && err.contains("No such file"),
        "{err}"
    );
    assert!(!dir.join("out").exists());
}
#[test]
fn scene_path_is_a_directory() {
    let dir = scratch::scratch("bad", "scene_path_is_a_directory");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&*dir)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(&*dir.to_string_lossy()), "{err}");
}
fn fast_scene(dir: &Path) -> PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(
        &p,
        with(
            PAPER,
            &[
                ("loading.levels", "3"),
                ("discretization.coefficients", "12"),
            ],
        ),
    )
    .unwrap();
    p
}
#[test]
fn unwritable_output_folder() {
    // A folder below a regular file cannot be created (root can write anywhere else).
    let dir = scratch::scratch("bad", "unwritable_output_folder");
    let scene = fast_scene(&dir);
    let blocker = dir.join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("results");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(&*out.to_string_lossy()), "{err}");
    assert_eq!(std::fs::read_to_string(&blocker).unwrap(), "x");
}
#[test]
fn non_empty_output_folder_without_force() {
    let dir = scratch::scratch("bad", "non_empty_output_folder_without_force");
    let scene = fast_scene(&dir);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("--force") && err.contains(&*out.to_string_lossy()),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("notes.txt")]);
}

#[test]
fn writers_refuse_non_finite_values() {
    let dir = scratch::scratch("bad", "writers_refuse_non_finite_values");
    for bad in ["NaN", "inf", "-inf", ""] {
        let csv = format!("a,b\n1,2\n3,{bad}\n");
        let e = braidmesh::internals::output::write_atomic(&dir, "path.csv", &csv).unwrap_err();
        assert!(
            e.to_string().contains("path.csv") && e.to_string().contains("column b"),
            "{e}"
        );
        assert!(!dir.join("path.csv").exists());
        assert!(!dir.join(".path.csv.tmp").exists());
    }
    braidmesh::internals::output::write_atomic(&dir, "path.csv", "a,b\n1,2.5e-3\n").unwrap();
    assert!(dir.join("path.csv").exists());
}

// ---- fuzzing the scene reader: no panic on any input ----

/// One line that names a scene field or the scene.
fn assert_one_line_field_error(e: &braidmesh::Error) {
    let m = e.to_string();
    assert!(!m.contains('\n'), "multi-line error: {m}");
    assert!(
        m.starts_with("scene field `") || m.starts_with("scene "),
        "error names no field: {m}"
    );
}

/// Parse, resolve and build the problem; must never panic, and every error is one line
/// naming a field. (Running the solver on fuzzed scenes is `tests/suite/fuzz_pipeline.rs`.)
/// Scenes of more than 2000 coefficients are resolved but not built, to keep the fuzz fast.
fn read_anything(text: &str) {
    match Scene::from_toml(text, "fuzz") {
        Ok(scene) => {
            let _ = scene.to_toml();
            let _ = scene.with_defaults();
            match scene.resolve() {
                Ok(r) => {
                    if r.coefficients() <= 2000 {
                        if let Err(e) = Simulation::new(&r) {
                            assert_one_line_field_error(&e);
                        }
                    }
                }
                Err(e) => assert_one_line_field_error(&e),
            }
        }
        Err(e) => assert_one_line_field_error(&e),
    }
}

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "3",
    "4",
    "5",
    "17",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "0.5",
    "89.9999",
    "90",
    "\"\"",
    "\"x\"",
    "\"free\"",
    "\"periodic\"",
    "\"force\"",
    "\"superquadratic\"",
    "true",
    "[]",
    "[1, 2, 3]",
    "[nan, 0, 0]",
    "{}",
    "{ a = 1 }",
    "1979-05-27",
    "'''\n'''",
    "\"\\u00e9\"",
];

fn mutated_paper() -> impl Strategy<Value = String> {
    let lines: Vec<String> = PAPER.lines().map(str::to_string).collect();
    let n = lines.len();
    proptest::collection::vec((0..n, 0..VALUES.len(), 0..4u8), 1..6).prop_map(move |edits| {
        let mut l = lines.clone();
        for (i, v, op) in edits {
            let i = i % l.len().max(1);
            match op {
                0 => {
                    if let Some((k, _)) = l[i].split_once('=') {
                        l[i] = format!("{k}= {}", VALUES[v]);
                    }
                }
                1 => {
                    l.remove(i);
                    if l.is_empty() {
                        l.push(String::new());
                    }
                }
                2 => {
                    let d = l[i].clone();
                    l.insert(i, d);
                }
                _ => l.insert(i, format!("k{v} = {}", VALUES[v])),
            }
        }
        l.join("\n")
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: Some(Box::new(proptest::test_runner::FileFailurePersistence::Direct("tests/bad_input.proptest-regressions"))), ..ProptestConfig::default() })]
    #[test]
    fn fuzz_mutated_paper_scene(text in mutated_paper()) {
        read_anything(&text);
    }
    #[test]
    fn fuzz_arbitrary_text(text in ".{0,300}") {
        read_anything(&text);
    }
    #[test]
    fn fuzz_toml_like_text(text in "(\\[[a-z.]{0,12}\\]\n|[a-z_]{1,12} = [-+0-9.einaf\"\\[\\],{} ]{0,12}\n|#.{0,5}\n){0,12}") {
        read_anything(&text);
    }
}

/// Inputs kept from fuzzing and from review (regressions): each must be read without a
/// panic and, where it is an error, give one line.
#[test]
fn replay_fuzz_inputs() {
    let cases = [
        "",
        "\n",
        "=",
        "[",
        "[[mesh]]",
        "name = \"x\"\n[mesh]\nradius_mm = 4\n",
        "name = \"x\"\n[mesh]\nradius_mm = 4.0\nheight_mm = 95.0\nfibers = 144\nbraid_angle_deg = 71.0\n[fiber]\nbending_stiffness_nm2 = 1e-6\ntorsional_stiffness_nm2 = 1e-6\n",
        "name = \"é\"\n[mesh]\nradius_mm = \"ü\"",
        "name = 1979-05-27",
        "a.b.c = 1",
        "name = \"x\"\n[mesh]\nradius_mm = { value = 95 }",
        "\u{feff}name = \"x\"",
        "name = \"x\" # é\n[mesh] # ü\nfibers = 1e3",
        "name = '''\n'''",
        "[mesh]\nradius_mm = 4.0\n[mesh]\nradius_mm = 4.0",
    ];
    for c in cases {
        read_anything(c);
    }
    // Extreme but valid numbers in an otherwise good scene.
    for (k, v) in [
        ("discretization.coefficients", "100000"),
        ("mesh.radius_mm", "1e-300"),
        ("mesh.height_mm", "1e300"),
        ("fiber.young_modulus_gpa", "1e-300"),
        ("mesh.fibers", "9223372036854775806"),
    ] {
        read_anything(&set(PAPER, k, v));
    }
}

//! Registered densities in every command: the two densities of `examples/custom_cli.rs`
//! through `cli::main_with_args` (`run`, `sweep`, `design`, `check`) and the study command,
//! on small scenes; the library's scaling against the built-in quadratic; the errors.

use crate::custom_cli_example as custom_cli;

use braidmesh::cli::main_with_args;
use braidmesh::{Scene, Simulation};
use std::path::{Path, PathBuf};

/// A small version of a committed custom scene (few coefficients and levels).
fn small(name: &str) -> String {
    let text = std::fs::read_to_string(format!("paper_cases/custom-{name}.toml")).unwrap();
    text.replace("coefficients = 43", "coefficients = 11")
        .replace("levels = 21", "levels = 4")
        .replace(
            "final_displacement_mm = 50.0",
            "final_displacement_mm = 20.0",
        )
        .replace(
            "profiles_at_mm = [0, 10, 20, 30, 40, 50]",
            "profiles_at_mm = [0, 20]",
        )
}

fn dir(test: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("custom_cli")
        .join(test);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cli(args: &[&str]) -> braidmesh::Result<()> {
    let mut v = vec!["custom_cli"];
    v.extend_from_slice(args);
    main_with_args(custom_cli::registry().unwrap(), v)
}

fn install() {
    custom_cli::registry().unwrap().install();
}

#[test]
fn run_and_check_both_densities() {
    for name in ["coupled", "cosh"] {
        let d = dir(&format!("run-{name}"));
        let scene = d.join("scene.toml");
        std::fs::write(&scene, small(name)).unwrap();
        let out = d.join("out");
        cli(&[
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .unwrap();
        let path = std::fs::read_to_string(out.join("path.csv")).unwrap();
        let header = path.lines().next().unwrap();
        assert!(header.contains("energy_bend1_J"), "{header}");
        assert_eq!(
            header.contains("energy_coupling_J"),
            name == "coupled",
            "{header}"
        );
        assert!(path.lines().count() >= 5, "{path}");
        cli(&["check", scene.to_str().unwrap()]).unwrap();
    }
}

/// The density the pipeline holds (`Builtin::Custom` around the registered one) reports
/// the registered density's own parameters, by name and in the scene's SI value; the
/// built-in quadratic has none.
#[test]
fn the_pipelines_density_reports_the_registered_parameters() {
    use braidmesh::internals::model::energy::EnergyDensity;
    install();
    let params = |text: &str| {
        let r = Scene::from_toml(text, "t").unwrap().resolve().unwrap();
        Simulation::new(&r)
            .unwrap()
            .problem()
            .density()
            .parameters()
    };
    let coupled = small("coupled").replace("coupling_nm2 = 3.0e-7", "coupling_nm2 = 4.5e-7");
    assert_eq!(params(&coupled), vec![("coupling_nm2".to_string(), 4.5e-7)]);
    assert_eq!(
        params(&small("cosh")),
        vec![("kappa_m".to_string(), 2.0e-3)]
    );
    let quadratic = small("cosh")
        .replace("energy = \"cosh\"", "")
        .replace("[model.cosh]\nkappa_m = 2.0e-3", "");
    assert_eq!(params(&quadratic), vec![]);
}

/// The parts of the registered densities sum to E, the coupling is a part of its own and
/// changes the force, and cosh stiffens.
#[test]
fn parts_sum_and_physics() {
    install();
    let run = |text: &str| {
        let r = Scene::from_toml(text, "t").unwrap().resolve().unwrap();
        Simulation::new(&r).unwrap().run()
    };
    let quadratic = run(&small("cosh")
        .replace("energy = \"cosh\"", "")
        .replace("[model.cosh]\nkappa_m = 2.0e-3", ""));
    for name in ["coupled", "cosh"] {
        let res = run(&small(name));
        assert!(res.failure.is_none(), "{name}: {:?}", res.failure);
        let emax = res.rows.iter().fold(0.0f64, |m, r| m.max(r.energy_j.abs()));
        for (row, parts) in res.rows.iter().zip(&res.part_energies) {
            let sum: f64 = parts.iter().sum();
            assert!(
                (sum - row.energy_j).abs() <= 1e-12 * emax,
                "{name}: {sum} vs {}",
                row.energy_j
            );
        }
        let (f, f0) = (
            res.rows.last().unwrap().force_n,
            quadratic.rows.last().unwrap().force_n,
        );
        if name == "cosh" {
            assert!(f > f0 * (1.0 + 1e-4), "cosh stiffens: {f} vs {f0}");
        } else {
            let k = res.part_names.iter().position(|n| n == "coupling").unwrap();
            assert!(res.part_energies.last().unwrap()[k].abs() > 0.0);
            assert!((f - f0).abs() > 1e-6 * f0.abs(), "{f} vs {f0}");
        }
    }
}

/// The library's scaling and dispatch: a registered coupled density with C = 0 is the
/// built-in quadratic (forces agree to round-off), in SI parameters.
#[test]
fn registered_quadratic_matches_builtin() {
    install();
    let text = small("coupled");
    let run = |t: &str| {
        let r = Scene::from_toml(t, "t").unwrap().resolve().unwrap();
        Simulation::new(&r).unwrap().run()
    };
    let zero = run(&text.replace("coupling_nm2 = 3.0e-7", "coupling_nm2 = 0.0"));
    let builtin = run(&text
        .replace("energy = \"coupled\"", "")
        .replace("[model.coupled]\ncoupling_nm2 = 3.0e-7", ""));
    for (a, b) in zero.rows.iter().zip(&builtin.rows) {
        assert!(
            (a.force_n - b.force_n).abs() <= 1e-8 * (1.0 + b.force_n.abs()),
            "{} vs {}",
            a.force_n,
            b.force_n
        );
        assert!((a.energy_j - b.energy_j).abs() <= 1e-10 * b.energy_j.abs());
    }
}

#[test]
fn sweep_and_design() {
    let d = dir("sweep-design");
    std::fs::write(d.join("cosh.toml"), small("cosh")).unwrap();
    std::fs::write(
        d.join("sweep.toml"),
        "name = \"kappa\"\nbase = \"cosh.toml\"\n\n[grid]\n\"model.cosh.kappa_m\" = [1.0e-3, 3.0e-3]\n",
    )
    .unwrap();
    let out = d.join("sweep-out");
    cli(&[
        "sweep",
        d.join("sweep.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ])
    .unwrap();
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(points.lines().count(), 3, "{points}");
    assert!(!points.contains("invalid"), "{points}");
    std::fs::write(
        d.join("design.toml"),
        "name = \"cosh-design\"\nbase = \"cosh.toml\"\n\n[target]\nplateau_force_n = 1.0\nplateau_width_mm = 10.0\n\n[vary]\n\"model.cosh.kappa_m\" = { min = 1.0e-3, max = 3.0e-3, start = 2.0e-3 }\n\n[search]\nmax_evaluations = 3\n",
    )
    .unwrap();
    let out = d.join("design-out");
    cli(&[
        "design",
        d.join("design.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    assert!(out.join("evaluations.csv").exists() && out.join("path.csv").exists());
    // The gradient search with the density's own parameter: its exact sensitivities.
    std::fs::write(
        d.join("design-gradient.toml"),
        std::fs::read_to_string(d.join("design.toml"))
            .unwrap()
            .replace(
                "max_evaluations = 3",
                "max_evaluations = 3\nmethod = \"gradient\"",
            ),
    )
    .unwrap();
    let out = d.join("design-gradient-out");
    cli(&[
        "design",
        d.join("design-gradient.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let evals = std::fs::read_to_string(out.join("evaluations.csv")).unwrap();
    assert!(evals.lines().count() >= 2, "{evals}");
}

#[test]
fn study_with_a_registered_density() {
    install();
    let r = Scene::from_toml(&small("coupled"), "t")
        .unwrap()
        .resolve()
        .unwrap();
    let design = braidmesh::internals::apps::study::Design {
        ns: vec![5, 11],
        qs: vec![2, 3],
        tols: vec![1e-6, 1e-8],
        grid_q: 3,
        q_sweep_ns: vec![11],
        min_timing_seconds: 0.0,
        max_repeats: 1,
        ..Default::default()
    };
    let d = dir("study");
    braidmesh::cli::study_accuracy_command(&r, &d, design).unwrap();
    assert!(d.join("accuracy.csv").exists());
}

#[test]
fn errors_name_the_field() {
    install();
    let err = |t: String| {
        Scene::from_toml(&t, "t")
            .and_then(|s| s.resolve())
            .unwrap_err()
            .to_string()
    };
    let e = err(small("cosh").replace("energy = \"cosh\"", "energy = \"cubic\""));
    assert!(
        e.contains("model.energy")
            && e.contains("\"cosh\", \"coupled\", \"quadratic\", \"superquadratic\""),
        "{e}"
    );
    let e = err(small("cosh").replace("kappa_m = 2.0e-3", "kappa = 2.0e-3"));
    assert!(e.contains("model.cosh") && e.contains("kappa"), "{e}");
    let e = err(small("cosh").replace("kappa_m = 2.0e-3", "kappa_m = -1.0"));
    assert!(e.contains("model.cosh.kappa_m"), "{e}");
    let e = err(small("cosh").replace("[model.cosh]", "[model.coupled]"));
    assert!(e.contains("model.coupled"), "{e}");
    let e = err(small("cosh").replace("energy = \"cosh\"", "energy = \"cosh\"\nphii = 1"));
    assert!(e.contains("model.phii"), "{e}");
}

/// `[output] sensitivities` with a registered density through the command line: its own
/// parameter is the `path.csv` column `dforce_d_model_coupled_coupling_nm2`. The coupled W
/// is homogeneous of degree 1 in (B₁, B₂, B₃, C) and B ∝ E, so row by row
/// E dF/dE + C dF/dC = F (an identity the two exact columns must meet).
#[test]
fn run_writes_the_sensitivities_of_a_registered_parameter() {
    let d = dir("sensitivities");
    let scene = d.join("scene.toml");
    let text = small("coupled").replace(
        "profiles_at_mm = [0, 20]",
        "profiles_at_mm = []\nsensitivities = [\"model.coupled.coupling_nm2\", \"fiber.young_modulus_gpa\"]",
    );
    std::fs::write(&scene, text).unwrap();
    let out = d.join("out");
    cli(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let csv = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).expect(name);
    let (f, dc, de) = (
        col("force_N"),
        col("dforce_d_model_coupled_coupling_nm2"),
        col("dforce_d_fiber_young_modulus_gpa"),
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 4);
    let fmax = rows.iter().fold(0.0f64, |m, r| m.max(r[f].abs()));
    for (i, r) in rows.iter().enumerate() {
        let sum = 4.0 * r[de] + 3.0e-7 * r[dc];
        assert!(
            (sum - r[f]).abs() <= 1e-8 * fmax,
            "level {i}: E dF/dE + C dF/dC = {sum:e}, F = {:e}",
            r[f]
        );
        if i > 0 {
            assert!(r[dc].abs() > 0.0, "level {i}");
        }
    }
}

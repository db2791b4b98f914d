//! The derivative check can be trusted: the built-in densities pass at solved states of both
//! paper cases for every end condition, and four deliberately broken densities are caught,
//! each by the part of the check that names its fault.

use crate::scratch;

use braidmesh::check::{self, SceneCheck};
use braidmesh::internals::model::energy::{EnergyDensity, Quadratic, Stiffness, Superquadratic};
use braidmesh::Builtin;
use braidmesh::{Ends, Scene, Simulation};
use num_dual::DualNum;

const DARBOUX: &str = include_str!("../../paper_cases/paper-darboux-clamped.toml");
const PHIFREE: &str = include_str!("../../paper_cases/paper-phifree-clamped.toml");

fn scene(text: &str, ends: &str, n: usize, levels: usize, final_mm: f64) -> braidmesh::Resolved {
    let mut s = Scene::from_toml(text, "test").unwrap();
    s.model.ends = match ends {
        "clamped" => Ends::Clamped,
        "pinned" => Ends::Pinned,
        "free" => Ends::Free,
        _ => Ends::Periodic,
    };
    s.discretization.coefficients = n as i64;
    s.loading.levels = levels as i64;
    s.loading.final_displacement_mm = Some(final_mm);
    s.resolve().unwrap()
}

fn quadratic<D: DualNum<f64> + Copy>(du: [D; 3], k: &Stiffness) -> D {
    (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1] + du[2] * du[2] * k.b[2]) * 0.5
}

/// A separate `f64` path that disagrees with the dual one (1 % stiffer).
struct F64Path;
impl EnergyDensity for F64Path {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let w = quadratic(du, k);
        if std::any::type_name::<D>() == "f64" {
            w * 1.01
        } else {
            w
        }
    }
    fn name(&self) -> String {
        "broken: f64 path".into()
    }
}

/// The twist term's derivatives dropped through `.re()`.
struct DroppedRe;
impl EnergyDensity for DroppedRe {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let t = du[2].re();
        (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1]) * 0.5 + D::from(0.5 * k.b[2] * t * t)
    }
    fn name(&self) -> String {
        "broken: twist through re()".into()
    }
}

/// A linear term: ∇W(0) ≠ 0 (a force at zero load).
struct Linear;
impl EnergyDensity for Linear {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        quadratic(du, k) + du[1] * (0.01 * k.b[1])
    }
    fn name(&self) -> String {
        "broken: linear term".into()
    }
}

/// Right value, gradient and Hessian, wrong third derivatives: (Δu₂ − re Δu₂)³ vanishes
/// to second order in every number type but has a third derivative 6.
struct WrongThird;
impl EnergyDensity for WrongThird {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let e = du[1] - D::from(du[1].re());
        quadratic(du, k) + e * e * e * k.b[1]
    }
    fn name(&self) -> String {
        "broken: third derivatives".into()
    }
}

fn check_with<W: EnergyDensity>(w: W) -> SceneCheck {
    let s = scene(DARBOUX, "clamped", 11, 3, 10.0);
    check::simulation(&Simulation::with_density(&s, w).unwrap())
}

fn failing_problem_quantities(c: &SceneCheck) -> Vec<&'static str> {
    let mut v: Vec<&str> = c
        .states
        .iter()
        .flat_map(|(_, r)| r.failing().into_iter().map(|q| q.name))
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The superquadratic density of the scaled quartic coefficients `c` = C/(B1 R0²) of
/// scene `s` (its `c` in N m⁴).
fn quartic_of(s: &braidmesh::Resolved, c: [f64; 3]) -> Superquadratic {
    let sc = braidmesh::internals::run::simulation::scales_of(s);
    Superquadratic {
        c: c.map(|c| c * sc.stiffness * sc.length * sc.length),
    }
}

fn failing_density_quantities(c: &SceneCheck) -> Vec<&'static str> {
    c.density
        .quantities
        .iter()
        .filter(|q| !q.passed())
        .map(|q| q.name)
        .collect()
}

#[test]
fn builtin_densities_pass_at_solved_states_of_both_paper_cases_and_every_end() {
    for text in [DARBOUX, PHIFREE] {
        for ends in ["clamped", "pinned", "free", "periodic"] {
            let s = scene(text, ends, 11, 4, 15.0);
            let quartic = quartic_of(&s, [0.7, 0.4, 1.3]);
            for w in [
                Builtin::Quadratic(Quadratic),
                Builtin::Superquadratic(quartic),
            ] {
                let sim = Simulation::with_density(&s, w.clone()).unwrap();
                let c = check::simulation(&sim);
                assert!(c.passed(), "{} {ends} {}:\n{c:#}", s.name(), w.name());
                // Reference, random and two solved states.
                assert_eq!(c.states.len(), 4, "{c}");
                assert!(c.notes.is_empty(), "{c}");
            }
        }
    }
}

/// The false alarm: the paper's W at a solved φ-free state at 25 mm, full
/// discretization. Entries that are zero up to round-off must not fail.
#[test]
fn no_false_alarm_at_a_solved_phi_free_state_at_25_mm() {
    let s = scene(PHIFREE, "clamped", 43, 6, 25.0);
    let sim = Simulation::new(&s).unwrap();
    let out = sim.solve_path(|_| {});
    assert!(out.failure.is_none());
    let x = &out.points.last().unwrap().x;
    let r = check::derivatives(sim.problem(), x).unwrap();
    assert!(r.passed(), "{r:#}");
    assert!(r.worst_ratio() < 0.5, "{r:#}");
}

#[test]
fn a_separate_f64_path_is_caught_by_the_values() {
    let c = check_with(F64Path);
    assert!(!c.passed());
    let q = failing_problem_quantities(&c);
    assert!(q.contains(&"E") && q.contains(&"grad E"), "{q:?}\n{c}");
    assert!(failing_density_quantities(&c).contains(&"W"), "{c}");
}

#[test]
fn a_derivative_dropped_through_re_is_caught_and_located() {
    let c = check_with(DroppedRe);
    assert!(!c.passed());
    assert!(failing_problem_quantities(&c).contains(&"grad E"), "{c}");
    assert!(failing_density_quantities(&c).contains(&"dW"), "{c}");
    // The report says which unknown.
    let (_, r) = c.states.iter().find(|(_, r)| !r.passed()).unwrap();
    let g = &r.quantities[0];
    assert_eq!(g.name, "grad E");
    let e = &g.worst[0];
    assert!(e.at.starts_with("θ_"), "{}", e.at);
    assert!(
        e.ratio > 1e3 && (e.ad - e.fd).abs() > 1e-3 * e.fd.abs(),
        "{e:?}"
    );
    assert!(c.to_string().contains("← fails"));
}

#[test]
fn a_linear_term_is_caught_by_the_contract() {
    let c = check_with(Linear);
    assert!(!c.passed());
    let failed: Vec<&str> = c
        .density
        .contract
        .iter()
        .filter(|k| !k.holds)
        .map(|k| k.what.as_str())
        .collect();
    assert_eq!(failed.len(), 1, "{c}");
    assert!(failed[0].starts_with("∇W(0) = 0"), "{c}");
    // Its derivatives are right: only the contract fails.
    assert!(failing_density_quantities(&c).is_empty(), "{c}");
}

#[test]
fn wrong_third_derivatives_are_caught_by_the_density_check() {
    let c = check_with(WrongThird);
    assert!(!c.passed());
    assert_eq!(failing_density_quantities(&c), vec!["d3W"], "{c}");
    // E, h and their first and second derivatives are right: the assembled check alone
    // could not see it.
    assert!(failing_problem_quantities(&c).is_empty(), "{c}");
    let d3 = &c.density.quantities[3];
    assert!(d3.worst[0].at.contains("Δu2∂Δu2∂Δu2"), "{}", d3.worst[0].at);
}

#[test]
fn the_density_check_passes_the_builtin_densities_at_large_strains() {
    let k = Stiffness {
        b: [1.0, 1.0, 1.0 / 1.43],
    };
    let pts: Vec<[f64; 3]> = check::sample_strains()
        .into_iter()
        .map(|p| p.map(|v| 4.0 * v))
        .collect();
    for w in [
        Builtin::Quadratic(Quadratic),
        Builtin::Superquadratic(Superquadratic { c: [2.0, 0.5, 1.0] }),
    ] {
        let r = check::density(&w, &k, &pts);
        assert!(r.passed(), "{r:#}");
        // The five conditions of every density and the one of its parametric form.
        assert_eq!(r.contract.len(), 6);
    }
}

/// A density that couples bending about d1 with twist and names its own parts.
struct Coupled;
impl EnergyDensity for Coupled {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        quadratic(du, k) + du[0] * du[2] * (0.2 * k.b[2])
    }
    fn name(&self) -> String {
        "coupled".into()
    }
    fn part_names(&self) -> Vec<String> {
        ["bend1", "bend2", "twist", "coupling"]
            .map(String::from)
            .to_vec()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        let mut p = Quadratic.parts(du, k);
        p.push(du[0] * du[2] * (0.2 * k.b[2]));
        p
    }
}

#[test]
fn energy_parts_sum_to_the_energy_and_name_the_columns() {
    let s = scene(PHIFREE, "clamped", 11, 4, 15.0);
    let sum_ok = |r: &braidmesh::RunResult| {
        assert!(r.failure.is_none());
        for (row, parts) in r.rows.iter().zip(&r.part_energies).skip(1) {
            let sum: f64 = parts.iter().sum();
            assert!(
                (sum - row.energy_j).abs() <= 1e-12 * row.energy_j,
                "{sum} vs {}",
                row.energy_j
            );
        }
    };
    let quartic = quartic_of(&s, [0.7, 0.4, 1.3]);
    for w in [
        Builtin::Quadratic(Quadratic),
        Builtin::Superquadratic(quartic),
    ] {
        let r = Simulation::with_density(&s, w).unwrap().run();
        sum_ok(&r);
        assert_eq!(r.part_names, ["bend1", "bend2", "twist"]);
        let last = r.rows.last().unwrap();
        assert_eq!(
            [
                last.energy_bend1_j,
                last.energy_bend2_j,
                last.energy_twist_j
            ],
            r.part_energies.last().unwrap()[..]
        );
        let csv = braidmesh::internals::output::path_csv(&r).unwrap();
        assert!(csv.starts_with(braidmesh::internals::run::report::PATH_COLUMNS));
    }
    // The quadratic density's parts are ½Bᵢ Δuᵢ², the superquadratic's larger.
    let c = Simulation::with_density(&s, Coupled).unwrap().run();
    sum_ok(&c);
    assert!(c.part_energies.last().unwrap()[3] != 0.0);
    let csv = braidmesh::internals::output::path_csv(&c).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        &header[4..9],
        [
            "energy_J",
            "energy_bend1_J",
            "energy_bend2_J",
            "energy_twist_J",
            "energy_coupling_J"
        ]
    );
    let coupling = c.column("energy_coupling_J").unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap_or(f64::NAN)) // the text column `event` is empty
        .collect();
    // The file writes 12 significant digits.
    let written: f64 = format!("{:.11e}", coupling.last().unwrap())
        .parse()
        .unwrap();
    assert_eq!(last[8], written);
    assert_eq!(last.len(), header.len());
    // The sensitivity's part curvatures use the same parts and sum to the total.
    let sim = Simulation::with_density(&s, Coupled).unwrap();
    let pt = c.states.last().unwrap();
    let t =
        braidmesh::internals::path::sensitivity::tangent(sim.problem(), &pt.x, -pt.force).unwrap();
    assert_eq!(t.part_names.len(), 4);
    let sum: f64 = t.part_curvatures.iter().sum();
    assert!((sum - t.energy_curvature).abs() <= 1e-9 * t.energy_curvature.abs());
    // And the coupled density passes its check (the parts sum to W).
    assert!(check_with(Coupled).passed());
}

#[test]
fn check_command_exits_zero_on_the_paper_case_and_reports() {
    let d = scratch::scratch("check", "command");
    let p = scratch::write(
        &d,
        "scene.toml",
        &DARBOUX
            .replace("coefficients = 43", "coefficients = 11")
            .replace("levels = 41", "levels = 4")
            .replace(
                "final_displacement_mm = 50.0",
                "final_displacement_mm = 15.0",
            ),
    );
    let out = std::process::Command::new(scratch::BIN)
        .arg("check")
        .arg(&p)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("density check of W = quadratic") && text.contains("Hess E"));
    assert!(text.contains("derivative check passed"), "{text}");
}

/// A density's own parts on fitted levels too: in the locked regime the rows come from the
/// fitted discretization, whose problem wraps the density (`path::fronts::SharedDensity`);
/// the parts there are the density's (four for `Coupled`, with its coupling term) and sum
/// to the energy.
#[test]
fn energy_parts_of_a_density_on_fitted_levels() {
    let s = scene(PHIFREE, "clamped", 21, 5, 40.0);
    let r = Simulation::with_density(&s, Coupled).unwrap().run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let fitted: Vec<usize> = (0..r.rows.len())
        .filter(|&i| r.fitted.get(i).is_some_and(|f| f.is_some()))
        .collect();
    assert!(!fitted.is_empty(), "no level was fitted");
    for &i in &fitted {
        let parts = &r.part_energies[i];
        assert_eq!(parts.len(), 4, "level {i}: {parts:?}");
        let sum: f64 = parts.iter().sum();
        let e = r.rows[i].energy_j;
        assert!((sum - e).abs() <= 1e-12 * e, "level {i}: {sum} vs {e}");
        assert!(parts[3] != 0.0, "level {i}: no coupling part");
    }
}

/// A stiffening density whose parametric form (the opt-in to the sensitivities) is W with
/// its quartic term scaled by `slip`: 1 is W written once, 1.01 a second copy that
/// disagrees.
struct Parametric {
    slip: f64,
}
impl EnergyDensity for Parametric {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        quadratic(du, k) + du[1].powi(4) * 0.2
    }
    fn name(&self) -> String {
        format!("parametric (slip {})", self.slip)
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        vec![("quartic".into(), 0.2)]
    }
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        let q = (du[0] * du[0] * b[0] + du[1] * du[1] * b[1] + du[2] * du[2] * b[2]) * 0.5;
        Some(q + du[1].powi(4) * (c[0] * self.slip))
    }
}

#[test]
fn a_parametric_density_that_is_not_w_is_caught() {
    let k = Stiffness { b: [1.0, 1.0, 0.7] };
    let pts = [[0.1, -0.2, 0.05], [0.3, 0.1, -0.4]];
    let is_parametric = |c: &&check::Condition| c.what.starts_with("parametric_density");
    let good = check::density(&Parametric { slip: 1.0 }, &k, &pts);
    assert!(good.passed(), "{good:#}");
    assert_eq!(good.contract.iter().filter(is_parametric).count(), 1);
    let bad = check::density(&Parametric { slip: 1.01 }, &k, &pts);
    assert!(!bad.passed());
    let c = bad.contract.iter().find(is_parametric).unwrap();
    assert!(!c.holds && c.value > 1e-5, "{c:?}");
    // Every other part of the check passes: the parametric condition alone catches it.
    assert!(bad.quantities.iter().all(|q| q.passed()));
}

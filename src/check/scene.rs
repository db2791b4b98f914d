//! The scene-level check that `braidmesh check SCENE` runs ([`simulation`]): both checks at
//! the reference state, a random admissible state and solved states of the scene's path.

use super::density::{density, sample_strains};
use super::problem::derivatives;
use super::report::SceneCheck;
use crate::assembly::{to_local, BraidProblem};
use crate::model::energy::EnergyDensity;
use crate::run::Simulation;

/// The strain deviations Δu at the quadrature points of a state (every `every`-th point).
pub fn strains_of<W: EnergyDensity>(p: &BraidProblem<W>, x: &[f64], every: usize) -> Vec<[f64; 3]> {
    p.fields_at_quadrature(x)
        .iter()
        .step_by(every.max(1))
        .filter_map(|f| {
            let u = p.reference.strains(&to_local(f))?;
            Some([u[0] - p.u0[0], u[1] - p.u0[1], u[2] - p.u0[2]])
        })
        .collect()
}

/// Run both checks on a simulation (see [`SceneCheck`]); the path is solved first (a
/// failed level is a note, the levels before it are still checked).
pub fn simulation<W: EnergyDensity>(sim: &Simulation<W>) -> SceneCheck {
    let p = sim.problem();
    let mut notes = Vec::new();
    let outcome = sim.solve_path(|_| {});
    if let Some(e) = &outcome.failure {
        notes.push(format!("the path stopped early: {e}"));
    }
    let x0 = p.disc.uniform_state(sim.scene().theta0);
    // A random admissible state near the reference one (θ and φ perturbed by up to 0.02
    // rad, halved until embeddable).
    let mut s: u64 = 12345;
    let mut amp = 0.02;
    let mut random = None;
    for _ in 0..10 {
        let x: Vec<f64> = x0
            .iter()
            .map(|v| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                v + amp * (((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0)
            })
            .collect();
        if p.energy_and_height(&x).is_some() {
            random = Some(x);
            break;
        }
        amp *= 0.5;
    }
    let mut states: Vec<(String, Vec<f64>)> = vec![("the reference state".into(), x0)];
    if let Some(x) = random {
        states.push((
            format!("a random state (θ, φ within {amp} rad of the reference)"),
            x,
        ));
    }
    let pts = &outcome.points;
    let mut picks: Vec<usize> = Vec::new();
    if pts.len() > 1 {
        picks.push(pts.len() / 2);
    }
    if pts.len() > 2 {
        picks.push(pts.len() - 1);
    }
    let mm = sim.scales().length * 1e3;
    for &i in &picks {
        let pt = &pts[i];
        states.push((
            format!(
                "the solved level {} (δ = {:.4} mm)",
                pt.level,
                pt.displacement * mm
            ),
            pt.x.clone(),
        ));
    }
    let mut strains = sample_strains();
    for (_, x) in &states {
        let every = (p.disc.quad.len() / 8).max(1);
        strains.extend(strains_of(p, x, every));
    }
    // The density in the solver's units; a density that gives a parametric form (the
    // opt-in to the sensitivities) has it checked against itself there too.
    let density = density(&p.density, &p.stiffness, &strains);
    let mut reports = Vec::new();
    for (what, x) in states {
        match derivatives(p, &x) {
            Ok(r) => reports.push((what, r)),
            Err(e) => notes.push(format!("{what} not checked: {e}")),
        }
    }
    SceneCheck {
        density,
        states: reports,
        notes,
    }
}

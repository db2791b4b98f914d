//! Shared helpers for the integration tests.
#![allow(dead_code)]

use braidmesh::internals::assembly::BraidProblem;
use braidmesh::internals::discretization::{Ends, PhiMode};
use braidmesh::internals::model::energy::Builtin;
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;

pub const PAPER: &str = include_str!("../../../paper_cases/paper-darboux-clamped.toml");

/// The paper scene with edits applied to its TOML text.
pub fn paper_scene(edits: &[(&str, &str)]) -> Scene {
    let mut text = PAPER.to_string();
    for (from, to) in edits {
        assert!(
            text.contains(from),
            "edit target `{from}` not in the paper scene"
        );
        text = text.replace(from, to);
    }
    Scene::from_toml(&text, "test").expect("scene parses")
}

pub fn ends_str(e: Ends) -> &'static str {
    e.as_str()
}

/// Simulation of the paper case with the given ends, φ mode, coefficients and levels.
pub fn paper_sim(
    ends: Ends,
    phi: PhiMode,
    n: usize,
    levels: usize,
    final_mm: f64,
) -> Simulation<Builtin> {
    let phi_s = match phi {
        PhiMode::Zero => "zero",
        PhiMode::Free => "free",
    };
    let s = paper_scene(&[
        (
            "ends = \"clamped\"",
            &format!("ends = \"{}\"", ends.as_str()),
        ),
        ("phi = \"zero\"", &format!("phi = \"{phi_s}\"")),
        ("coefficients = 43", &format!("coefficients = {n}")),
        ("levels = 41", &format!("levels = {levels}")),
        (
            "final_displacement_mm = 50.0",
            &format!("final_displacement_mm = {final_mm}"),
        ),
    ]);
    Simulation::new(&s.resolve().unwrap()).unwrap()
}

/// A small deterministic generator (SplitMix64) for reproducible random states.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b].
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next_f64()
    }
}

/// A random admissible state: smooth random θ inside the bounds and embeddable, random φ.
pub fn random_state<W: braidmesh::internals::model::energy::EnergyDensity>(
    p: &BraidProblem<W>,
    rng: &mut Rng,
) -> Vec<f64> {
    let (lo, hi) = p.theta_bounds();
    let n = p.disc().coefficients();
    let h0 = p.disc().basis().length();
    // Centred a little below θmax (θ0 at fixed ends) so that the end spans stay embeddable.
    let mid = (hi - 0.12).max(0.5 * (lo + hi));
    let amp = 0.06f64.min(0.25 * (hi - lo));
    let (a1, a2, a3) = (
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(0.0, std::f64::consts::TAU),
    );
    let mut x = vec![0.0; p.disc().ndof()];
    for k in 0..n {
        let s = k as f64 / (n - 1) as f64;
        let t = mid
            + amp * (a1 * (2.0 * std::f64::consts::PI * s + a3).sin() + 0.3 * a2 * (6.0 * s).cos())
            + 0.01 * rng.uniform(-1.0, 1.0);
        if let Some(i) = p.disc().theta().dof[k] {
            x[i] = t.clamp(lo, hi);
        }
        if let Some(ph) = p.disc().phi() {
            if let Some(i) = ph.dof[k] {
                x[i] = 0.3 * (3.0 * s + a3).sin() + 0.05 * rng.uniform(-1.0, 1.0);
            }
        }
    }
    let _ = h0;
    assert!(
        p.energy_and_height(&x).is_some(),
        "random state must be embeddable"
    );
    x
}

//! What pressure and arclength add: the assembly of one Newton step with and without the
//! pressure term −pV, and the φ-free force-controlled path through its folds
//! (pseudo-arclength) against the displacement-controlled path with the same number of
//! levels over the same displacements.
//!
//! Run with `cargo bench --bench pressure`.

use braidmesh::io::scene::Scene;
use braidmesh::path::arclength::follow_arclength;
use braidmesh::path::continuation::{follow, Load, PathPoint};
use braidmesh::run::simulation::Simulation;
use divan::{black_box, Bencher};
use std::sync::OnceLock;

const DARBOUX: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");
const PHIFREE: &str = include_str!("../paper_cases/paper-phifree-clamped.toml");

fn main() {
    divan::main();
}

fn sim(text: &str) -> Simulation {
    Simulation::new(&Scene::from_toml(text, "bench").unwrap().resolve().unwrap()).unwrap()
}

/// The φ-free simulation and its force-controlled path (1.5 N, 26 requested levels).
fn phifree() -> &'static (Simulation, Vec<PathPoint>) {
    static C: OnceLock<(Simulation, Vec<PathPoint>)> = OnceLock::new();
    C.get_or_init(|| {
        let s = sim(PHIFREE);
        let f = 1.5 / s.scales().force();
        let out = follow_arclength(s.problem(), f, 26, s.settings(), |_| {});
        assert!(out.failure.is_none(), "{:?}", out.failure);
        (s, out.points)
    })
}

/// The Hessian assembly of one Newton step at δ ≈ 25 mm of the φ-free path, without and
/// with a pressure (2 kPa) in the objective.
#[divan::bench(args = [false, true])]
fn assembly_phifree(bencher: Bencher, pressure: bool) {
    let (s, pts) = phifree();
    let x = pts[pts.len() / 2].x.clone();
    let p = pressure.then(|| 2e3 / s.scales().pressure());
    bencher.bench(|| s.problem().assemble_parts_at(black_box(&x), p));
}

/// The same for φ ≡ 0 at its reference state.
#[divan::bench(args = [false, true])]
fn assembly_darboux(bencher: Bencher, pressure: bool) {
    let s = sim(DARBOUX);
    let x = s.problem().disc.uniform_state(s.scene().theta0());
    let p = pressure.then(|| 2e3 / s.scales().pressure());
    bencher.bench(|| s.problem().assemble_parts_at(black_box(&x), p));
}

/// The φ-free force-controlled path through both folds (pseudo-arclength, 26 requested
/// levels; the steps adapt).
#[divan::bench(sample_count = 10)]
fn force_path_arclength(bencher: Bencher) {
    let (s, _) = phifree();
    let f = 1.5 / s.scales().force();
    bencher.bench(|| {
        let out = follow_arclength(s.problem(), f, 26, s.settings(), |_| {});
        assert!(out.failure.is_none());
        out.points.len()
    });
}

/// The displacement-controlled path through the displacements the arclength path found
/// (the same number of levels).
#[divan::bench(sample_count = 10)]
fn displacement_path_same_levels(bencher: Bencher) {
    let (s, pts) = phifree();
    let loads: Vec<Load> = pts
        .iter()
        .map(|p| Load::Displacement(p.displacement))
        .collect();
    bencher.bench(|| {
        let out = follow(s.problem(), &loads, s.settings(), |_| {});
        assert!(out.failure.is_none());
        out.points.len()
    });
}

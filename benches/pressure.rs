//! What pressure and arclength add: the assembly of one Newton step with and without the
//! pressure term −pV, and the φ-free force-controlled path through its folds
//! (pseudo-arclength) against the displacement-controlled path with the same number of
//! levels over the same displacements.
//!
//! Run with `cargo bench --bench pressure`.

use braidmesh::internals::path::arclength::force_arclength;
use braidmesh::internals::path::continuation::{follow, Load, PathPoint};
use braidmesh::internals::path::runner::Runner;
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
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
        let out = Runner::new(force_arclength(s.problem(), f, 26, s.settings())).run();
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
    let x = s.problem().disc().uniform_state(s.scene().theta0());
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
        let out = Runner::new(force_arclength(s.problem(), f, 26, s.settings())).run();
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

/// The plain paper path (φ ≡ 0, displacement control, 11 levels to 50 mm) without and with
/// a held pressure of 2 kPa. The time per Newton step is this time over the Newton
/// iterations of the path, printed once per variant.
#[divan::bench(args = [false, true], sample_count = 10)]
fn paper_path(bencher: Bencher, pressure: bool) {
    let text = DARBOUX.replace(
        "levels = 41",
        if pressure {
            "levels = 11\npressure_kpa = 2.0"
        } else {
            "levels = 11"
        },
    );
    let s = sim(&text);
    let loads = s.loads();
    let iterations = |out: &braidmesh::internals::path::continuation::PathOutcome| {
        out.points.iter().map(|p| p.newton_iterations).sum::<u64>()
    };
    let once = follow(s.problem(), &loads, s.settings(), |_| {});
    assert!(once.failure.is_none(), "{:?}", once.failure);
    eprintln!(
        "paper_path (pressure {pressure}): {} Newton iterations",
        iterations(&once)
    );
    bencher.bench(|| {
        let out = follow(s.problem(), &loads, s.settings(), |_| {});
        assert!(out.failure.is_none());
        iterations(&out)
    });
}

/// The clamped φ-free paper mesh held 10 mm shorter, brought to 2 kPa: pressure control
/// (one multiplier, the force) against volume control to the same final volume (two
/// multipliers, the force and the pressure), 6 levels each (pressure control level by
/// level, `continuation = "levels"`, so that both solve the same 6 levels).
#[divan::bench(args = ["pressure", "volume"], sample_count = 10)]
fn isometric_path(bencher: Bencher, control: &str) {
    let base = PHIFREE.replace("coefficients = 43", "coefficients = 21");
    let pressure = base.replace(
        "control = \"displacement\"\nfinal_displacement_mm = 50.0\nlevels = 41",
        "control = \"pressure\"\nfinal_pressure_kpa = 2.0\naxial = \"height\"\ndisplacement_mm = 10.0\nlevels = 6\ncontinuation = \"levels\"",
    );
    let text = if control == "pressure" {
        pressure
    } else {
        let r = sim(&pressure).run();
        assert!(r.failure.is_none(), "{:?}", r.failure);
        let dv = r.rows.last().unwrap().volume_ml - r.rows[0].volume_ml;
        base.replace(
            "control = \"displacement\"\nfinal_displacement_mm = 50.0\nlevels = 41",
            &format!("control = \"volume\"\nfinal_volume_change_ml = {dv}\naxial = \"height\"\ndisplacement_mm = 10.0\nlevels = 6"),
        )
    };
    let s = sim(&text);
    let first = s.solve_path(|_| {});
    assert!(first.failure.is_none(), "{:?}", first.failure);
    eprintln!(
        "isometric_path ({control}): {} Newton iterations",
        first
            .points
            .iter()
            .map(|p| p.newton_iterations)
            .sum::<u64>()
    );
    bencher.bench(|| {
        let out = s.solve_path(|_| {});
        assert!(out.failure.is_none());
        out.points.len()
    });
}

//! Benchmarks of the paper case (Section 3): integrand, assembly, Newton step, one level,
//! and the whole 41-level path, for φ ≡ 0 and φ free.
//!
//! Run with `cargo bench --bench paper` (divan runs each benchmark on one thread).

use braidmesh::internals::assembly::{to_local, BraidProblem};
use braidmesh::internals::model::energy::Builtin;
use braidmesh::internals::path::continuation::PathPoint;
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
use braidmesh::internals::solver::augmented_lagrangian::Augmented;
use braidmesh::internals::solver::trust_region::{trust_region_step, BoundedObjective};
use braidmesh::internals::solver::{solve_constrained, ConstrainedProblem, Memo};
use divan::{black_box, Bencher};
use std::sync::OnceLock;

const DARBOUX: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");
const PHIFREE: &str = include_str!("../paper_cases/paper-phifree-clamped.toml");

fn main() {
    divan::main();
}

/// A simulation and its solved path (to start single-level and single-step benchmarks
/// from realistic states).
struct Case {
    sim: Simulation,
    path: Vec<PathPoint>,
}

fn case(phi_free: bool) -> &'static Case {
    static D: OnceLock<Case> = OnceLock::new();
    static P: OnceLock<Case> = OnceLock::new();
    let (cell, text) = if phi_free {
        (&P, PHIFREE)
    } else {
        (&D, DARBOUX)
    };
    cell.get_or_init(|| {
        let scene = Scene::from_toml(text, "bench").unwrap();
        let sim = Simulation::new(&scene.resolve().unwrap()).unwrap();
        let out = sim.solve_path(|_| {});
        assert!(out.failure.is_none());
        Case {
            sim,
            path: out.points,
        }
    })
}

/// The level at which single-level and single-step benchmarks start (δ = 25 mm, before
/// locking).
const LEVEL: usize = 20;

fn fields(c: &Case) -> [f64; 5] {
    let p = c.sim.problem();
    p.fields_at_quadrature(&c.path[LEVEL].x)[60]
}

#[divan::bench(args = [false, true])]
fn integrand_f64(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    let l = to_local(&fields(c));
    bencher.bench(|| c.sim.problem().energy_integrand(black_box(&l)));
}

#[divan::bench(args = [false, true])]
fn integrand_dual_hessian(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    let f = fields(c);
    bencher.bench(|| c.sim.problem().local_energy_hessian(black_box(&f)));
}

#[divan::bench(args = [false, true])]
fn hessian_assembly(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    let x = c.path[LEVEL].x.clone();
    let nu = -c.path[LEVEL].force;
    bencher.bench(|| c.sim.problem().assemble(black_box(&x), nu)); // not memoized
}

/// One Newton iteration of the inner solve: model (value, gradient, Hessian) at the
/// predicted point, the trust-region step (Moré–Sorensen on the banded LDLᵀ; without the
/// bound handling of the full solver), and the trial value.
#[divan::bench(args = [false, true])]
fn newton_step(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    let p: &BraidProblem<Builtin> = c.sim.problem();
    let h0 = p.disc().basis().length();
    let (x0, lambda0, target) = predicted(c, LEVEL);
    let obj = Augmented {
        problem: p,
        lambda: lambda0,
        mu: c.sim.settings().penalty,
        target: h0 - target,
    };
    let (lo, hi) = p.bounds();
    bencher.bench(|| {
        // `p` keeps no memo (the path wraps it in a `solver::Memo`): every model assembles.
        let m = obj.model(black_box(&x0)).unwrap();
        let s = trust_region_step(&m.h, &m.g, c.sim.settings().radius);
        let trial: Vec<f64> = x0
            .iter()
            .zip(&s)
            .enumerate()
            .map(|(i, (x, d))| (x + d).clamp(lo[i], hi[i]))
            .collect();
        obj.value(&trial)
    });
}

/// Secant prediction of level `k` from levels k − 1, k − 2 (as the path does).
fn predicted(c: &Case, k: usize) -> (Vec<f64>, f64, f64) {
    let (a, b) = (&c.path[k - 1], &c.path[k - 2]);
    let x = a.x.iter().zip(&b.x).map(|(u, v)| 2.0 * u - v).collect();
    let lambda = -(2.0 * a.force - b.force);
    (x, lambda, c.path[k].displacement)
}

/// One whole level (δ = 25 mm) from the secant predictor, memoized as the path does
/// (a fresh `Memo` per solve).
#[divan::bench(args = [false, true])]
fn one_level(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    let p = c.sim.problem();
    let h0 = p.disc().basis().length();
    let (x0, lambda0, d) = predicted(c, LEVEL);
    bencher.bench(|| {
        let m = Memo::new(p);
        solve_constrained(&m, black_box(&x0), lambda0, h0 - d, c.sim.settings()).unwrap()
    });
}

/// The whole 41-level paper path (0 to 50 mm), default accuracy (n = 43, q = 3).
#[divan::bench(args = [false, true], sample_count = 30)]
fn paper_path(bencher: Bencher, phi_free: bool) {
    let c = case(phi_free);
    bencher.bench(|| {
        let out = c.sim.solve_path(|_| {});
        assert!(out.failure.is_none());
        out.points.len()
    });
}

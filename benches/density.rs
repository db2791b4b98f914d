//! A density registered by name against the same density built in: the whole 41-level
//! paper path through the default pipeline (`Simulation::run_with`, as `benches/pipeline.rs`
//! times it), once with the built-in quadratic (`energy = "quadratic"`) and once with the
//! same `Quadratic` registered as `"registered-quadratic"` and named by the scene, for
//! φ ≡ 0 and φ free. Both give bitwise the same forces (asserted).
//!
//! Run with `cargo bench --bench density`: divan times each case, then the benchmark runs
//! the two interleaved (so that a change of the machine's load falls on both alike) and
//! prints the ratio of their medians, registered / built-in, which issue 23 bounds by 1.2.

use braidmesh::{Quadratic, Registry, RunOptions, Scene, Simulation};
use divan::Bencher;
use std::time::Instant;

const DARBOUX: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");
const PHIFREE: &str = include_str!("../paper_cases/paper-phifree-clamped.toml");

/// The name the quadratic density is registered under.
const NAME: &str = "registered-quadratic";

/// `[model.registered-quadratic]`: no parameters.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParameters {}

/// The paper case's simulation, with the built-in quadratic or the registered one.
fn simulation(phi_free: bool, registered: bool) -> Simulation {
    let text = if phi_free { PHIFREE } else { DARBOUX };
    let mut scene = Scene::from_toml(text, "bench").expect("the paper case parses");
    let mut registry = Registry::new();
    registry
        .register(NAME, |_: NoParameters| Ok(Quadratic))
        .expect("a new name");
    if registered {
        scene.set("model.energy", NAME).expect("a scene key");
    }
    let resolved = scene
        .resolve_with(&registry)
        .expect("the paper case resolves");
    Simulation::new(&resolved).expect("the paper case builds")
}

/// The default pipeline without profiles: the forces of the path.
fn forces(sim: &Simulation) -> Vec<f64> {
    let options = RunOptions {
        profiles: false,
        ..RunOptions::default()
    };
    let r = sim.run_with(&options, |_| {});
    assert!(r.failure.is_none());
    r.rows.iter().map(|row| row.force_n).collect()
}

#[divan::bench(args = [false, true], sample_count = 20)]
fn builtin(bencher: Bencher, phi_free: bool) {
    let sim = simulation(phi_free, false);
    bencher.bench(|| forces(&sim).len());
}

#[divan::bench(args = [false, true], sample_count = 20)]
fn registered(bencher: Bencher, phi_free: bool) {
    let sim = simulation(phi_free, true);
    bencher.bench(|| forces(&sim).len());
}

/// The median of `v` (ms).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    divan::main();
    const RUNS: usize = 15;
    for phi_free in [false, true] {
        let (b, r) = (simulation(phi_free, false), simulation(phi_free, true));
        let bits = |f: Vec<f64>| f.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(forces(&b)),
            bits(forces(&r)),
            "the same W, the same forces"
        );
        let (mut tb, mut tr) = (Vec::new(), Vec::new());
        for _ in 0..RUNS {
            for (sim, t) in [(&b, &mut tb), (&r, &mut tr)] {
                let t0 = Instant::now();
                forces(sim);
                t.push(t0.elapsed().as_secs_f64() * 1e3);
            }
        }
        let (mb, mr) = (median(tb), median(tr));
        println!(
            "paper path, φ {}: built-in {mb:.2} ms, registered {mr:.2} ms (medians of {RUNS} interleaved runs): registered / built-in = {:.3}",
            if phi_free { "free" } else { "≡ 0" },
            mr / mb
        );
    }
}

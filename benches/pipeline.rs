//! The whole 41-level paper path through the library's default pipeline
//! (`Simulation::run_with`: fitted lock fronts, every row with its exact tangent stiffness, no
//! profiles, no files), as `braidmesh run` solves it, for φ ≡ 0 and φ free.
//!
//! Run with `cargo bench --bench pipeline`. It is a binary of its own: in the binary of
//! `benches/paper.rs` this benchmark's extra code changed the inlining of the assembly under
//! LTO and made `paper_path` and `hessian_assembly` there about 30 % slower.

use braidmesh::{RunOptions, Scene, Simulation};
use divan::Bencher;

const DARBOUX: &str = include_str!("../paper_cases/paper-darboux-clamped.toml");
const PHIFREE: &str = include_str!("../paper_cases/paper-phifree-clamped.toml");

fn main() {
    divan::main();
}

/// The default pipeline on the paper case (`paper_path` of `benches/paper.rs` is the
/// continuation alone, on the paper's discretization with coefficient bounds).
#[divan::bench(args = [false, true], sample_count = 30)]
fn paper_run(bencher: Bencher, phi_free: bool) {
    let text = if phi_free { PHIFREE } else { DARBOUX };
    let scene = Scene::from_toml(text, "bench").expect("the paper case parses");
    let sim = Simulation::new(&scene.resolve().expect("the paper case resolves"))
        .expect("the paper case builds");
    let options = RunOptions {
        profiles: false,
        ..RunOptions::default()
    };
    bencher.bench(|| {
        let r = sim.run_with(&options, |_| {});
        assert!(r.failure.is_none());
        r.rows.len()
    });
}

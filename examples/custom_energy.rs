//! A researcher's own energy density, in a few lines of Rust.
//!
//! W below stiffens the bending about d2 (the one that dominates the plateau) with a
//! log-type law, W₂ = B₂ ε² (cosh(Δu₂/ε) − 1), which is ½ B₂ Δu₂² for small strains. The
//! density is written once, generic over dual numbers, in SI units (Δuᵢ and ε in 1/m, Bᵢ
//! in N m², W in J/m), as every density is, whether handed to `Simulation::with_density`
//! or registered by name (`examples/custom_cli.rs`): braidmesh scales it and
//! differentiates it exactly.
//! The example runs the paper's case (Darboux hypothesis, clamped ends) with it, compares
//! with the paper's quadratic W, and checks the AD derivatives against finite differences.
//!
//! Run: `cargo run --release --example custom_energy`

use braidmesh::{EnergyDensity, Scene, Simulation, Stiffness, PAPER_CASE};
use num_dual::DualNum;

/// W = ½ B₁ Δu₁² + B₂ ε² (cosh(Δu₂/ε) − 1) + ½ B₃ Δu₃² (SI: ε in 1/m).
struct CoshBending {
    /// ε (1/m): the bending strain where the stiffening sets in.
    eps: f64,
}

impl EnergyDensity for CoshBending {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let e = self.eps;
        let bend2 = ((du[1] / e).cosh() - 1.0) * (k.b[1] * e * e);
        (du[0] * du[0] * k.b[0] + du[2] * du[2] * k.b[2]) * 0.5 + bend2
    }
    fn name(&self) -> String {
        format!("cosh bending (ε = {} 1/m)", self.eps)
    }
}

fn main() -> braidmesh::Result<()> {
    let scene = Scene::from_toml(PAPER_CASE, "paper case")?.resolve()?;
    // ε = 125 1/m: half the inverse radius R0 = 4 mm of the paper case.
    let custom = Simulation::with_density(&scene, CoshBending { eps: 125.0 })?;
    let paper = Simulation::new(&scene)?;
    println!("{}", custom.describe());

    // Both paths through the library's pipeline (results in SI units).
    let p = paper.run();
    let c = custom.run();

    // The derivative check at a compressed, non-uniform state of the paper path.
    let state = &p.states[p.states.len() / 2].x;
    let report = braidmesh::check::derivatives(custom.problem(), state)?;
    print!("{report}");
    assert!(report.passed(), "AD and finite differences disagree");

    if let Some(e) = &c.failure {
        eprintln!("custom W stopped: {e}");
    }
    println!(
        "{:>8} {:>12} {:>12}",
        "δ [mm]", "F paper [N]", "F custom [N]"
    );
    for (a, b) in p.rows.iter().zip(&c.rows).step_by(5) {
        println!(
            "{:>8.2} {:>12.5} {:>12.5}",
            a.displacement_mm, a.force_n, b.force_n
        );
    }
    match c.failure {
        Some(e) => Err(e.to_error()),
        None => Ok(()),
    }
}

//! A researcher's own energy density, in a few lines of Rust.
//!
//! W below stiffens the bending about d2 (the one that dominates the plateau) with a
//! log-type law, W₂ = B₂ ε² (cosh(Δu₂/ε) − 1), which is ½ B₂ Δu₂² for small strains. The
//! density is written once, generic over dual numbers: braidmesh differentiates it exactly.
//! The example runs the paper's case (Darboux hypothesis, clamped ends) with it, compares
//! with the paper's quadratic W, and checks the AD derivatives against finite differences.
//!
//! Run: `cargo run --release --example custom_energy`

use braidmesh::io::scene::Scene;
use braidmesh::model::energy::{EnergyDensity, Stiffness};
use braidmesh::run::simulation::Simulation;
use num_dual::DualNum;

/// W = ½ B₁ Δu₁² + B₂ ε² (cosh(Δu₂/ε) − 1) + ½ B₃ Δu₃² (scaled units: strains × R0).
struct CoshBending {
    eps: f64,
}

impl EnergyDensity for CoshBending {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let e = self.eps;
        let bend2 = ((du[1] / e).cosh() - 1.0) * (k.b[1] * e * e);
        (du[0] * du[0] * k.b[0] + du[2] * du[2] * k.b[2]) * 0.5 + bend2
    }
    fn name(&self) -> String {
        format!("cosh bending (ε = {})", self.eps)
    }
}

fn main() -> braidmesh::Result<()> {
    let scene = Scene::from_toml(
        include_str!("../paper_cases/paper-darboux-clamped.toml"),
        "paper case",
    )?
    .resolve()?;
    let custom = Simulation::with_density(&scene, CoshBending { eps: 0.5 })?;
    let paper = Simulation::new(&scene)?;
    println!("{}", custom.describe());

    // The derivative check at a compressed, non-uniform state of the paper path.
    let mid = paper.solve_path(|_| {});
    let state = &mid.points[mid.points.len() / 2].x;
    let report = braidmesh::check::derivatives(custom.problem(), state)?;
    print!("{report}");
    assert!(report.passes(1e-5), "AD and finite differences disagree");

    let a = custom.solve_path(|_| {});
    if let Some(e) = &a.failure {
        eprintln!("custom W stopped: {e}");
    }
    println!(
        "{:>8} {:>12} {:>12}",
        "δ [mm]", "F paper [N]", "F custom [N]"
    );
    for (p, q) in mid.points.iter().zip(&a.points).step_by(5) {
        println!(
            "{:>8.2} {:>12.5} {:>12.5}",
            p.displacement * paper.scales().length * 1e3,
            p.force * paper.scales().force(),
            q.force * custom.scales().force()
        );
    }
    match a.failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

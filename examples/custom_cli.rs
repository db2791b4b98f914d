//! A researcher's own `braidmesh` command line: two densities registered by name, and the
//! whole command line (`run`, `sweep`, `design`, `study accuracy`, `check`) with them.
//!
//! - `coupled`: the paper's quadratic W plus a bending–twist coupling,
//!   W = ½ Σ Bᵢ Δuᵢ² + C Δu₁ Δu₃ (`[model.coupled] coupling_nm2 = C`, N m², with
//!   C² < B₁ B₃ so that W is convex); its energy parts are bend1, bend2, twist and coupling.
//! - `cosh`: strain stiffening, W = Σ Bᵢ/κ² (cosh κΔuᵢ − 1) (`[model.cosh] kappa_m = κ`,
//!   metres), which is the quadratic W for κΔu ≪ 1.
//!
//! Both are written in SI units (Δu in 1/m, Bᵢ in N m², W in J/m); braidmesh scales them.
//! Both opt in to exact sensitivities (`[output] sensitivities`, e.g. `"model.cosh.kappa_m"`
//! or `"fiber.diameter_mm"`): each W is written once, in a function generic over the number
//! type of the strains, the stiffnesses and its parameter, which `density` calls with the
//! fixed values and `parametric_density` with dual numbers.
//!
//! Run: `cargo run --release --example custom_cli -- run paper_cases/custom-cosh.toml`
//! (or `check`, `sweep`, `design`, `study accuracy` with their files).

use braidmesh::internals::model::registry::Registry;
use braidmesh::{EnergyDensity, Error, Stiffness};
use num_dual::DualNum;
use serde::Deserialize;

/// W = ½ Σ Bᵢ Δuᵢ² + C Δu₁ Δu₃ (SI).
pub struct Coupled {
    /// C (N m²).
    pub c: f64,
}

impl Coupled {
    /// The energy parts (bend1, bend2, twist, coupling) with the stiffnesses and C as
    /// numbers of any type: W is written once, here.
    fn parts_of<D: DualNum<f64> + Copy>(du: [D; 3], b: [D; 3], c: D) -> Vec<D> {
        let mut p: Vec<D> = (0..3).map(|i| du[i] * du[i] * (b[i] * 0.5)).collect();
        p.push(du[0] * du[2] * c);
        p
    }
}

impl EnergyDensity for Coupled {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let p = self.parts(du, k);
        p[0] + p[1] + p[2] + p[3]
    }
    fn name(&self) -> String {
        format!("coupled (C = {:e} N m²)", self.c)
    }
    fn part_names(&self) -> Vec<String> {
        ["bend1", "bend2", "twist", "coupling"]
            .map(String::from)
            .to_vec()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        Coupled::parts_of(du, k.b.map(D::from), D::from(self.c))
    }
    /// The opt-in to `[output] sensitivities`: its parameter, by its `[model.coupled]` key…
    fn parameters(&self) -> Vec<(String, f64)> {
        vec![("coupling_nm2".into(), self.c)]
    }
    /// …and W with the stiffnesses and C as dual numbers.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        let p = Coupled::parts_of(du, b, *c.first()?);
        Some(p[0] + p[1] + p[2] + p[3])
    }
}

/// `[model.coupled]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoupledSpec {
    /// C (N m²).
    pub coupling_nm2: f64,
}

/// W = Σ Bᵢ/κ² (cosh κΔuᵢ − 1) (SI).
pub struct Cosh {
    /// κ (m).
    pub kappa: f64,
}

impl Cosh {
    /// W with the stiffnesses and κ as numbers of any type: W is written once, here.
    fn w<D: DualNum<f64> + Copy>(du: [D; 3], b: [D; 3], kappa: D) -> D {
        (0..3).fold(D::zero(), |w, i| {
            w + ((du[i] * kappa).cosh() - 1.0) * (b[i] / (kappa * kappa))
        })
    }
}

impl EnergyDensity for Cosh {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        Cosh::w(du, k.b.map(D::from), D::from(self.kappa))
    }
    fn name(&self) -> String {
        format!("cosh (κ = {:e} m)", self.kappa)
    }
    /// The opt-in to `[output] sensitivities`: κ by its `[model.cosh]` key…
    fn parameters(&self) -> Vec<(String, f64)> {
        vec![("kappa_m".into(), self.kappa)]
    }
    /// …and W with the stiffnesses and κ as dual numbers.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        Some(Cosh::w(du, b, *c.first()?))
    }
}

/// `[model.cosh]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoshSpec {
    /// κ (m).
    pub kappa_m: f64,
}

/// The two densities by name.
pub fn registry() -> braidmesh::Result<Registry> {
    let mut r = Registry::new();
    r.register("coupled", |s: CoupledSpec| {
        if !s.coupling_nm2.is_finite() {
            return Err(Error::field("model.coupled.coupling_nm2", "must be finite"));
        }
        Ok(Coupled { c: s.coupling_nm2 })
    })?;
    r.register("cosh", |s: CoshSpec| {
        if !(s.kappa_m.is_finite() && s.kappa_m > 0.0) {
            return Err(Error::field(
                "model.cosh.kappa_m",
                format!("must be finite and > 0, got {}", s.kappa_m),
            ));
        }
        Ok(Cosh { kappa: s.kappa_m })
    })?;
    Ok(r)
}

#[allow(dead_code)]
fn main() {
    match registry() {
        Ok(r) => braidmesh::cli::main_with(r),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}

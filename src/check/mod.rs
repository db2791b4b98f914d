//! Derivative checks for researchers who write their own [`EnergyDensity`]; the solver
//! itself never uses finite differences.
//!
//! Two checks, both run by `braidmesh check SCENE` ([`simulation`]):
//!
//! - **The density's contract** ([`density`]): $W(0) = 0$, $\nabla W(0) = 0$, the Hessian
//!   at 0 symmetric positive definite, the energy parts summing to W, and at sample
//!   strains the value in `f64` equal to the
//!   value in dual numbers, and the first, second and third derivatives (the third ones
//!   feed the exact stiffness and the energy curvatures of `crate::path::sensitivity`)
//!   against central differences of the next lower order.
//! - **The assembled problem** ([`derivatives`]): the energy E and the height h as the
//!   solver sees them (values from the `f64` path against the dual path; gradients against
//!   central differences of the `f64` values; Hessians against central differences of the
//!   AD gradients, column by column).
//!
//! **How an entry is judged.** A central difference with step $s$ has a truncation error
//! $O(s^2)$ and a round-off error of about $\epsilon M/s$, where $M$ is the size of the
//! terms that were summed into the differenced values (for the gradient of E, the sum of
//! $|w_q W_q|$ over the quadrature points; for a Hessian row, the same sum of the terms of
//! that gradient entry). The check sweeps the step over [`STEP_FACTORS`] × `step`; at each
//! step it allows
//! $$\text{allowance} = c_\text{noise}\\,\epsilon (M/s + M') + |\mathrm{FD}_s - \mathrm{FD}_{4s}| + r\\,\max(|\mathrm{AD}|, |\mathrm{FD}_s|)$$
//! (round-off, with $M'$ the growth of the terms per unit step, so that the terms at the
//! neighbours $x \pm s e_j$ count; a bound of the truncation error from the step four
//! times larger; and the relative tolerance $r$ of [`Tolerance`]). An entry passes when
//! $|\mathrm{AD} - \mathrm{FD}_s|$ is within the allowance at one step of the sweep. Its
//! ratio $|\mathrm{AD} - \mathrm{FD}_s|/\text{allowance}$ at the best step is what the report
//! ranks by; a ratio above 1 is a failure. An entry whose exact value is a round-off zero
//! (AD = −2e-16 against FD = 8e-12 from differences of values of size 1) is therefore
//! not an alarm, while a dropped derivative, a different `f64` path or a wrong third
//! derivative is off by many allowances at every step.
//!
//! At a solved, compressed state of the paper case (a short path at a coarse
//! discretization, so that the check runs in a moment):
//!
//! ```
//! use braidmesh::{Scene, Simulation, PAPER_CASE};
//!
//! let mut scene = Scene::from_toml(PAPER_CASE, "paper case")?;
//! scene.discretization.coefficients = 11;
//! scene.loading.levels = 5;
//! scene.loading.final_displacement_mm = Some(20.0);
//! let sim = Simulation::new(&scene.resolve()?)?;
//! let result = sim.run();
//! let x = &result.states.last().unwrap().x;
//! let report = braidmesh::check::derivatives(sim.problem(), x)?;
//! println!("{report}");
//! assert!(report.passed(), "{report}");
//! // The density on its own: contract at 0 and derivatives up to the third.
//! let p = sim.problem();
//! let w = braidmesh::check::density(p.density(), p.stiffness(), &[[0.1, -0.2, 0.05]]);
//! assert!(w.passed(), "{w}");
//! # Ok::<(), braidmesh::Error>(())
//! ```

// The module docs link to it; nothing else here names it.
#[cfg(doc)]
use crate::model::energy::EnergyDensity;

mod density;
mod judge;
mod problem;
mod report;
mod scene;

pub use density::{density, density_with, sample_strains};
pub use judge::{Tolerance, DEFAULT_STEP, KEEP_WORST, STEP_FACTORS};
pub use problem::{derivatives, derivatives_with, derivatives_with_step, unknown_names};
pub use report::{Condition, DensityReport, DerivativeReport, Entry, QuantityCheck, SceneCheck};
pub use scene::{simulation, strains_of};

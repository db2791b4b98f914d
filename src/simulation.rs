//! From a resolved scene to a scaled [`BraidProblem`] and back to SI results.

use crate::assembly::BraidProblem;
use crate::continuation::{follow, ramp, Load, PathOutcome, PathPoint};
use crate::discretization::{Discretization, PhiMode};
use crate::energy::{Builtin, Quadratic, Stiffness, Superquadratic};
use crate::error::Result;
use crate::geometry::Reference;
use crate::helix::initial_stiffness;
use crate::scene::{Control, Resolved};
use crate::solver::Settings;
use crate::units::Scales;

/// A ready-to-run simulation: the scene, its scales, and the scaled problem.
#[derive(Clone, Debug)]
pub struct Simulation<W = Builtin> {
    pub scene: Resolved,
    pub scales: Scales,
    pub problem: BraidProblem<W>,
    pub settings: Settings,
}

impl Simulation<Builtin> {
    /// Build the problem of a resolved scene with its built-in density.
    pub fn new(scene: &Resolved) -> Result<Self> {
        let scales = scales_of(scene);
        let density = match scene.quartic {
            None => Builtin::Quadratic(Quadratic),
            Some(c) => {
                let s = scales.stiffness * scales.length * scales.length;
                Builtin::Superquadratic(Superquadratic {
                    c: [c[0] / s, c[1] / s, c[2] / s],
                })
            }
        };
        Simulation::with_density(scene, density)
    }
}

/// The scales of a scene: R0, B1, Nf.
pub fn scales_of(scene: &Resolved) -> Scales {
    Scales {
        length: scene.radius,
        stiffness: scene.stiffness[0],
        fibers: scene.fibers as f64,
    }
}

impl<W: crate::energy::EnergyDensity> Simulation<W> {
    /// Build the problem of a scene with a user-supplied density (in scaled units).
    pub fn with_density(scene: &Resolved, density: W) -> Result<Self> {
        let scales = scales_of(scene);
        let h0 = scene.height / scales.length;
        let reference = Reference::new(1.0, scene.theta0);
        let b = scene.stiffness.map(|b| b / scales.stiffness);
        let disc = Discretization::new(
            scene.coefficients,
            scene.quadrature_points,
            h0,
            scene.ends,
            scene.phi,
            scene.theta0,
        )?;
        let problem = BraidProblem::new(
            reference,
            Stiffness { b },
            density,
            disc,
            (scene.theta_min, scene.theta_max),
        );
        let k0 = initial_stiffness(&reference, b, 1.0, h0);
        let settings = Settings {
            gradient_tol: scene.gradient_tolerance,
            constraint_tol: scene.height_tolerance * h0,
            penalty: 1e3 * k0,
            max_newton: scene.max_newton,
            ..Settings::default()
        };
        Ok(Simulation {
            scene: scene.clone(),
            scales,
            problem,
            settings,
        })
    }

    /// The scaled loads of the scene's path.
    pub fn loads(&self) -> Vec<Load> {
        let s = &self.scene;
        match s.control {
            Control::Displacement => ramp(s.final_load / self.scales.length, s.levels)
                .into_iter()
                .map(Load::Displacement)
                .collect(),
            Control::Force => ramp(s.final_load / self.scales.force(), s.levels)
                .into_iter()
                .map(Load::Force)
                .collect(),
        }
    }

    /// Run the whole path; `on_level` sees each solved level.
    pub fn run(&self, on_level: impl FnMut(&PathPoint)) -> PathOutcome {
        follow(&self.problem, &self.loads(), &self.settings, on_level)
    }

    /// One line on the problem size and the effects simulated.
    pub fn describe(&self) -> String {
        let d = &self.problem.disc;
        let s = &self.scene;
        let nfree_theta = d.theta.dof.iter().flatten().count();
        let phi = match (&d.phi, s.phi) {
            (Some(p), _) => format!("φ free ({} unknowns)", p.dof.iter().flatten().count()),
            (None, PhiMode::Zero) | (None, PhiMode::Free) => {
                "φ ≡ 0 (Darboux hypothesis: no φ unknowns)".into()
            }
        };
        format!(
            "{} unknowns: θ {} of {} coefficients, {}; {} ends; {} quadrature points ({} per span); \
             θ bounds [{:.2}°, {:.2}°]; W {}; Hessian half-bandwidth {}",
            d.ndof,
            nfree_theta,
            d.coefficients(),
            phi,
            s.ends.as_str(),
            d.quad.len(),
            d.points_per_span,
            s.theta_min.to_degrees(),
            s.theta_max.to_degrees(),
            self.problem.density.name(),
            d.bandwidth
        )
    }
}

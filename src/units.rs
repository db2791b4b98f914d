//! Nondimensionalization: lengths by $R_0$, rod stiffnesses by $B_\mathrm{ref} = B_1$,
//! energies by $N_f B_\mathrm{ref}/R_0$ and forces by $N_f B_\mathrm{ref}/R_0^2$.
//!
//! With this scaling the scaled energy is $\tilde E = \frac{1}{\sin\theta_0}\int_0^{\tilde H_0}
//! \tilde W\\,d\tilde v$, forces of the paper case are O(0.1), and solver tolerances mean
//! the same for any mesh.

use num_dual::DualNum;

/// Conversion factors between SI and the solver's scaled units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// Length scale $R_0$ (m).
    pub length: f64,
    /// Stiffness scale $B_\mathrm{ref}$ (N m²).
    pub stiffness: f64,
    /// Number of fibers $N_f$.
    pub fibers: f64,
}

impl Scales {
    /// Energy scale $N_f B_\mathrm{ref}/R_0$ (J).
    pub fn energy(&self) -> f64 {
        self.fibers * self.stiffness / self.length
    }
    /// Force scale $N_f B_\mathrm{ref}/R_0^2$ (N).
    pub fn force(&self) -> f64 {
        force_scale(self.fibers, self.stiffness, self.length)
    }
    /// Pressure scale $N_f B_\mathrm{ref}/R_0^4$ (Pa): energy per volume $R_0^3$.
    pub fn pressure(&self) -> f64 {
        pressure_scale(self.fibers, self.stiffness, self.length)
    }
    /// Volume scale $R_0^3$ (m³).
    pub fn volume(&self) -> f64 {
        self.length.powi(3)
    }
}

/// The force scale $N_f B_\mathrm{ref}/R_0^2$ (N), generic over dual numbers so that the
/// sensitivities to the design parameters differentiate the same expression
/// ([`crate::run::sensitivities`]).
pub(crate) fn force_scale<D: DualNum<f64> + Copy>(fibers: D, stiffness: D, length: D) -> D {
    fibers * stiffness / length / length
}

/// The pressure scale $N_f B_\mathrm{ref}/R_0^4$ (Pa), energy per volume $R_0^3$, generic over
/// dual numbers like [`force_scale`].
pub(crate) fn pressure_scale<D: DualNum<f64> + Copy>(fibers: D, stiffness: D, length: D) -> D {
    fibers * stiffness / length / length.powi(3)
}

/// The SI data of a scene that the scaled problem depends on, generic over dual numbers
/// (a design parameter carried as a dual number moves them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Inputs<D> {
    /// $R_0$ (m): the length scale.
    pub radius: D,
    /// $H_0$ (m).
    pub height: D,
    /// $N_f$ (a real number here).
    pub fibers: D,
    /// $B_1, B_2, B_3$ (N m²); $B_1$ is the stiffness scale.
    pub stiffness: [D; 3],
    /// Quartic coefficients $C_1, C_2, C_3$ (N m⁴) of the superquadratic density (0 otherwise).
    pub quartic: [D; 3],
}

/// The scaled problem data of [`Inputs`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScaledData<D> {
    /// Force scale $N_f B_1/R_0^2$ (N).
    pub force: D,
    /// $\tilde H_0 = H_0/R_0$.
    pub height: D,
    /// $b_i = B_i/B_1$.
    pub stiffness: [D; 3],
    /// $c_i = C_i/(B_1 R_0^2)$.
    pub quartic: [D; 3],
}

impl<D: DualNum<f64> + Copy> Inputs<D> {
    /// The scaled data: the one place where the scene's SI data are nondimensionalized.
    pub(crate) fn scaled(&self) -> ScaledData<D> {
        let b1 = self.stiffness[0];
        let c = b1 * self.radius * self.radius;
        ScaledData {
            force: force_scale(self.fibers, b1, self.radius),
            height: self.height / self.radius,
            stiffness: self.stiffness.map(|b| b / b1),
            quartic: self.quartic.map(|q| q / c),
        }
    }
    /// A shortening `delta` (m) in units of $R_0$.
    pub(crate) fn scaled_length(&self, delta: f64) -> D {
        self.radius.recip() * delta
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// A shortening in units of $R_0$: δ/R0 for any δ (the sensitivities call it with
    /// δ = 1 m and use only its derivative, where `* δ`, `/ δ` and `+ δ` agree), and its
    /// derivative in R0 is −δ/R0².
    #[test]
    fn scaled_length_is_the_shortening_over_the_radius() {
        let inputs = |radius| Inputs {
            radius,
            height: Dual64::from(0.095),
            fibers: Dual64::from(24.0),
            stiffness: [Dual64::from(1e-5); 3],
            quartic: [Dual64::from(0.0); 3],
        };
        let r0 = 4e-3;
        for delta in [0.05, 2.5e-3, 1.0] {
            let s = inputs(Dual64::new(r0, 1.0)).scaled_length(delta);
            assert!(
                (s.re - delta / r0).abs() < 1e-12 * (delta / r0),
                "δ = {delta}: {}",
                s.re
            );
            let ds = -delta / (r0 * r0);
            assert!(
                (s.eps - ds).abs() < 1e-12 * ds.abs(),
                "δ = {delta}: {}",
                s.eps
            );
        }
    }
}

//! Nondimensionalization: lengths by $R_0$, rod stiffnesses by $B_\mathrm{ref} = B_1$,
//! energies by $N_f B_\mathrm{ref}/R_0$ and forces by $N_f B_\mathrm{ref}/R_0^2$.
//!
//! With this scaling the scaled energy is $\tilde E = \frac{1}{\sin\theta_0}\int_0^{\tilde H_0}
//! \tilde W\\,d\tilde v$, forces of the paper case are O(0.1), and solver tolerances mean
//! the same for any mesh.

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
        self.energy() / self.length
    }
    /// Pressure scale $N_f B_\mathrm{ref}/R_0^4$ (Pa): energy per volume $R_0^3$.
    pub fn pressure(&self) -> f64 {
        self.energy() / self.length.powi(3)
    }
    /// Volume scale $R_0^3$ (m³).
    pub fn volume(&self) -> f64 {
        self.length.powi(3)
    }
}

//! Elastic energy density $W$ of one fiber per unit length (paper §2.5).
//!
//! A density is a function of the strain deviations $\Delta u_i = u_i - u_{i0}$, written
//! once generic over [`DualNum<f64>`]; the assembly differentiates it exactly. To use
//! another constitutive law, implement [`EnergyDensity`] (see `examples/custom_energy.rs`).
//!
//! Units: inside the solver lengths are scaled by $R_0$ and energies per length by
//! $B_\mathrm{ref}/R_0^2$ (see [`crate::units::Scales`]); the stiffnesses handed to a
//! density are therefore dimensionless ($b_i = B_i/B_\mathrm{ref}$).
//!
//! A density of one's own, written once over dual numbers and run through the whole
//! pipeline:
//!
//! ```
//! use braidmesh::{EnergyDensity, Scene, Simulation, Stiffness, PAPER_CASE};
//! use num_dual::DualNum;
//!
//! /// The paper's W plus a quartic stiffening of the bending about d2 (scaled units).
//! struct Stiffer {
//!     c2: f64,
//! }
//! impl EnergyDensity for Stiffer {
//!     fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
//!         let quadratic = (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1] + du[2] * du[2] * k.b[2]) * 0.5;
//!         quadratic + du[1].powi(4) * (0.25 * self.c2)
//!     }
//!     fn name(&self) -> String {
//!         format!("stiffer (c2 = {})", self.c2)
//!     }
//! }
//!
//! let mut scene = Scene::from_toml(PAPER_CASE, "paper case")?;
//! scene.loading.levels = 6;
//! scene.loading.final_displacement_mm = Some(20.0);
//! let resolved = scene.resolve()?;
//! let custom = Simulation::with_density(&resolved, Stiffer { c2: 10.0 })?.run();
//! let paper = Simulation::new(&resolved)?.run();
//! let (f, f0) = (custom.rows.last().unwrap().force_n, paper.rows.last().unwrap().force_n);
//! assert!(custom.failure.is_none() && f > f0);
//! # Ok::<(), braidmesh::Error>(())
//! ```

use num_dual::DualNum;

/// Scaled rod stiffnesses $b_i = B_i / B_\mathrm{ref}$: bending about $d_1$, $d_2$, twist.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stiffness {
    /// $[b_1, b_2, b_3]$: the paper's $B_1, B_2$ (bending about $d_1$, $d_2$) and $B_3$
    /// (torsion about $d_3$), divided by $B_\mathrm{ref}$.
    pub b: [f64; 3],
}

/// The stiffnesses of a round fiber section: $B_1 = B_2 = E\pi d^4/64$, $B_3 = B_1/(1 + \nu)$
/// (N m², from the diameter in m and Young's modulus in Pa), generic over dual numbers for
/// the sensitivities to `fiber.diameter_mm`, `fiber.young_modulus_gpa`, `fiber.poisson_ratio`.
pub(crate) fn section_stiffness<D: DualNum<f64> + Copy>(
    diameter: D,
    young: D,
    poisson: D,
) -> [D; 3] {
    let b = young * std::f64::consts::PI * diameter.powi(4) / 64.0;
    [b, b, b / (poisson + 1.0)]
}

/// The names of the default energy parts (bending about $d_1$, about $d_2$, twist): the
/// `path.csv` columns `energy_bend1_J`, `energy_bend2_J`, `energy_twist_J`.
pub(crate) const DEFAULT_PARTS: [&str; 3] = ["bend1", "bend2", "twist"];

/// A strain-energy density of an inextensible Kirchhoff rod.
///
/// **Send + Sync**: a [`crate::Simulation`] owns its density, and sweeps and the design
/// search solve scenes on several threads at once (rayon, feature `parallel`), each reading
/// the density; a density is a pure function of its parameters, so this costs nothing.
///
/// **Not a trait object**: [`EnergyDensity::density`] is generic over the number type (it
/// runs on `f64`, second-order duals for the Hessians, hyper-hyper-duals for the third
/// derivatives), and a generic method has no single entry in a vtable, so
/// `dyn EnergyDensity` does not exist. To choose a density at run time, use an enum that
/// forwards to its variants, as [`Builtin`] does, and `Simulation<YourEnum>`.
///
/// `braidmesh check` tests the contract: $W(0) = 0$, $\nabla W(0) = 0$, a positive definite
/// Hessian at 0, [`EnergyDensity::parts`] summing to W, and exact derivatives up to the
/// third ([`crate::check::density`]).
pub trait EnergyDensity: Send + Sync {
    /// $W(\Delta u)$ in scaled units; must vanish with zero gradient at $\Delta u = 0$.
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D;

    /// Short name for logs and metadata.
    fn name(&self) -> String;

    /// Names of the energy parts, in the order of [`EnergyDensity::parts`]; `path.csv`
    /// writes part `name` as the column `energy_<name>_J`. Default `DEFAULT_PARTS`.
    fn part_names(&self) -> Vec<String> {
        DEFAULT_PARTS.iter().map(|s| s.to_string()).collect()
    }

    /// The energy parts at $\Delta u$, one per [`EnergyDensity::part_names`]; they must
    /// sum to $W(\Delta u)$ (`braidmesh check` tests it).
    ///
    /// Default: W along each strain alone, $W(\Delta u_1, 0, 0)$, $W(0, \Delta u_2, 0)$,
    /// $W(0, 0, \Delta u_3)$: the bend 1, bend 2 and twist parts of a W that is a sum of one
    /// function of each strain (the quadratic, superquadratic and cosh densities). A W
    /// that couples the strains overrides it, e.g. with a coupling part.
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        let z = D::zero();
        vec![
            self.density([du[0], z, z], k),
            self.density([z, du[1], z], k),
            self.density([z, z, du[2]], k),
        ]
    }

    /// $\partial W/\partial b_i$ at $\Delta u$, exactly, for the sensitivities of the path to
    /// the fiber stiffnesses (`crate::path::parameters`); `None` (the default): the density
    /// does not give it, and a scene asking for a sensitivity that needs it is refused.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        _i: usize,
        _du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        None
    }

    /// $\partial W/\partial c_j$ at $\Delta u$ for the density's own parameter $c_j$
    /// (scaled for the built-in superquadratic; for a registered density the SI parameter of
    /// [`EnergyDensity::parameters`]), exactly; `None` (the default): not available.
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        _j: usize,
        _du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        None
    }

    /// $\partial W/\partial s$ for a scale $s$ of the solver's units that the scaled density
    /// itself depends on: only a density written in SI units and scaled by the library (a
    /// registered one, `crate::model::registry::Custom`), $\tilde W(\Delta\tilde u) =
    /// W(\Delta\tilde u/R_0;\ b B_\mathrm{ref})\\,R_0^2/B_\mathrm{ref}$, depends on
    /// $R_0$ and $B_\mathrm{ref}$ at fixed scaled strains and stiffnesses. `None` (the
    /// default): not available (the sensitivities ask only a registered density for it).
    fn scale_derivative<D: DualNum<f64> + Copy>(
        &self,
        _s: SolverScale,
        _du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        None
    }

    /// The density's own parameters, by name and value, in the order in which
    /// [`EnergyDensity::parametric_density`] takes them. For a registered density
    /// ([`crate::model::registry::Registry`]) the names are the keys of its
    /// `[model.<name>]` table and the values are in the table's units: `[output]
    /// sensitivities` may then name `model.<name>.<parameter>`. Default: none.
    fn parameters(&self) -> Vec<(String, f64)> {
        Vec::new()
    }

    /// W at $\Delta u$ with the stiffnesses `b` and the parameters `c` (those of
    /// [`EnergyDensity::parameters`], in its order) given as numbers of type `D`, so that
    /// they can be dual numbers: the opt-in of a registered density to exact sensitivities
    /// in the fiber keys (which move its stiffnesses and its scale $B_\mathrm{ref}$) and in
    /// its own parameters. At `b = k.b` and the values of [`EnergyDensity::parameters`] it
    /// must equal [`EnergyDensity::density`] (write W once, in a function both call;
    /// `braidmesh check` tests it). `None` (the default): not available, and a scene asking
    /// for such a sensitivity is refused naming `output.sensitivities`.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        _du: [D; 3],
        _b: [D; 3],
        _c: &[D],
    ) -> Option<D> {
        None
    }
}

/// A scale of the solver's units ([`crate::units::Scales`]) that a density written in SI
/// units depends on once scaled ([`EnergyDensity::scale_derivative`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverScale {
    /// The length scale $R_0$ (m).
    Length,
    /// The stiffness scale $B_\mathrm{ref} = B_1$ (N m²).
    Stiffness,
}

/// The unit stiffness $b = e_i$ (for densities linear in $b$: $\partial W/\partial b_i$ is
/// $W$ at $b = e_i$ with its other parameters zero).
fn unit_stiffness(i: usize) -> Option<Stiffness> {
    let mut b = [0.0; 3];
    *b.get_mut(i)? = 1.0;
    Some(Stiffness { b })
}

/// The paper's quadratic density
/// $W = \tfrac12\left[B_1\Delta u_1^2 + B_2\Delta u_2^2 + B_3\Delta u_3^2\right]$.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Quadratic;

impl EnergyDensity for Quadratic {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1] + du[2] * du[2] * k.b[2]) * 0.5
    }
    fn name(&self) -> String {
        "quadratic".into()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        (0..3).map(|i| du[i] * du[i] * (0.5 * k.b[i])).collect()
    }
    /// W is linear in $b$: $\partial W/\partial b_i = \tfrac12\Delta u_i^2$, W itself at $b = e_i$.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        Some(self.density(du, &unit_stiffness(i)?))
    }
}

/// The three quadratic parts $\tfrac12 B_i \Delta u_i^2$ (bend 1, bend 2, twist), the
/// parts of [`Quadratic`].
pub fn quadratic_parts(du: [f64; 3], k: &Stiffness) -> [f64; 3] {
    [
        0.5 * k.b[0] * du[0] * du[0],
        0.5 * k.b[1] * du[1] * du[1],
        0.5 * k.b[2] * du[2] * du[2],
    ]
}

/// A stiffening density
/// $W = \sum_i \left[\tfrac12 B_i\Delta u_i^2 + \tfrac14 C_i\Delta u_i^4\right]$
/// (the paper's outlook: "energy densities growing faster than quadratically").
/// `c` holds the scaled quartic coefficients $C_i/(B_\mathrm{ref} R_0^2)$; with $C_i = 0$
/// it is [`Quadratic`] exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Superquadratic {
    /// Scaled quartic coefficients $[c_1, c_2, c_3] = C_i/(B_\mathrm{ref} R_0^2)$.
    pub c: [f64; 3],
}

impl EnergyDensity for Superquadratic {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        // The quadratic part is Quadratic's own expression, so that with C = 0 (quartic
        // terms exactly +0, also in every derivative) the results are bitwise identical.
        let mut w = Quadratic.density(du, k);
        for i in 0..3 {
            let d2 = du[i] * du[i];
            w += d2 * d2 * (0.25 * self.c[i]);
        }
        w
    }
    fn name(&self) -> String {
        format!("superquadratic (c = {:?})", self.c)
    }
    /// The quartic terms do not depend on $b$: the quadratic's $\partial W/\partial b_i$.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        Quadratic.stiffness_derivative(i, du, k)
    }
    /// W is linear in $c$: $\partial W/\partial c_j = \tfrac14\Delta u_j^4$, W at
    /// $c = e_j$, $b = 0$.
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        let mut c = [0.0; 3];
        *c.get_mut(j)? = 1.0;
        Some(Superquadratic { c }.density(du, &Stiffness { b: [0.0; 3] }))
    }
}

/// The densities selectable from a scene file (`[model] energy`).
#[derive(Clone, Debug, PartialEq)]
pub enum Builtin {
    /// `energy = "quadratic"`: the paper's density.
    Quadratic(Quadratic),
    /// `energy = "superquadratic"`, with the coefficients of `[model.superquadratic]`.
    Superquadratic(Superquadratic),
    /// `energy = "<name>"` of a density registered by name
    /// ([`crate::model::registry::Registry`]), with the parameters of `[model.<name>]`.
    Custom(crate::model::registry::Custom),
}

impl EnergyDensity for Builtin {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        match self {
            Builtin::Quadratic(w) => w.density(du, k),
            Builtin::Superquadratic(w) => w.density(du, k),
            Builtin::Custom(w) => w.density(du, k),
        }
    }
    fn name(&self) -> String {
        match self {
            Builtin::Quadratic(w) => w.name(),
            Builtin::Superquadratic(w) => w.name(),
            Builtin::Custom(w) => w.name(),
        }
    }
    fn part_names(&self) -> Vec<String> {
        match self {
            Builtin::Quadratic(w) => w.part_names(),
            Builtin::Superquadratic(w) => w.part_names(),
            Builtin::Custom(w) => w.part_names(),
        }
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        match self {
            Builtin::Quadratic(w) => w.parts(du, k),
            Builtin::Superquadratic(w) => w.parts(du, k),
            Builtin::Custom(w) => w.parts(du, k),
        }
    }
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        match self {
            Builtin::Quadratic(w) => w.stiffness_derivative(i, du, k),
            Builtin::Superquadratic(w) => w.stiffness_derivative(i, du, k),
            Builtin::Custom(w) => w.stiffness_derivative(i, du, k),
        }
    }
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        match self {
            Builtin::Quadratic(w) => w.parameter_derivative(j, du, k),
            Builtin::Superquadratic(w) => w.parameter_derivative(j, du, k),
            Builtin::Custom(w) => w.parameter_derivative(j, du, k),
        }
    }
    fn scale_derivative<D: DualNum<f64> + Copy>(
        &self,
        s: SolverScale,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        match self {
            Builtin::Quadratic(w) => w.scale_derivative(s, du, k),
            Builtin::Superquadratic(w) => w.scale_derivative(s, du, k),
            Builtin::Custom(w) => w.scale_derivative(s, du, k),
        }
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        match self {
            Builtin::Quadratic(w) => w.parameters(),
            Builtin::Superquadratic(w) => w.parameters(),
            Builtin::Custom(w) => w.parameters(),
        }
    }
}

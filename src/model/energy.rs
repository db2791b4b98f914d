//! Elastic energy density $W$ of one fiber per unit length (paper §2.5).
//!
//! A density is a function of the strain deviations $\Delta u_i = u_i - u_{i0}$, written
//! once generic over [`DualNum<f64>`]; the assembly differentiates it exactly. To use
//! another constitutive law, implement [`EnergyDensity`] (see `examples/custom_energy.rs`).
//!
//! **Units: SI, everywhere.** A density is written in SI units: $\Delta u_i$ in 1/m, the
//! stiffnesses $B_i$ of [`Stiffness`] in N m², $W$ in J/m, its own parameters in the units
//! it names them in. That holds for the built-in densities ([`Quadratic`],
//! [`Superquadratic`]), for a density handed to `Simulation::with_density` and for one
//! registered by name (`model::registry`). The solver works in units scaled by $R_0$ and
//! $B_\mathrm{ref}$ ([`crate::units::Scales`]); the library wraps the density once in
//! [`Scaled`](super::scaled::Scaled), which evaluates
//! $\tilde W(\Delta\tilde u) = W(\Delta\tilde u/R_0;\ b B_\mathrm{ref})\,R_0^2/B_\mathrm{ref}$.
//!
//! A density of one's own, written once over dual numbers and run through the whole
//! pipeline:
//!
//! ```
//! use braidmesh::{EnergyDensity, Scene, Simulation, Stiffness, PAPER_CASE};
//! use num_dual::DualNum;
//!
//! /// The paper's W plus a quartic stiffening of the bending about d2 (SI: C2 in N m⁴).
//! struct Stiffer {
//!     c2: f64,
//! }
//! impl EnergyDensity for Stiffer {
//!     fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
//!         let quadratic = (du[0] * du[0] * k.b[0] + du[1] * du[1] * k.b[1] + du[2] * du[2] * k.b[2]) * 0.5;
//!         quadratic + du[1].powi(4) * (0.25 * self.c2)
//!     }
//!     fn name(&self) -> String {
//!         format!("stiffer (C2 = {} N m⁴)", self.c2)
//!     }
//! }
//!
//! let mut scene = Scene::from_toml(PAPER_CASE, "paper case")?;
//! scene.loading.levels = 6;
//! scene.loading.final_displacement_mm = Some(20.0);
//! let resolved = scene.resolve()?;
//! let custom = Simulation::with_density(&resolved, Stiffer { c2: 2e-10 })?.run();
//! let paper = Simulation::new(&resolved)?.run();
//! let (f, f0) = (custom.rows.last().unwrap().force_n, paper.rows.last().unwrap().force_n);
//! assert!(custom.failure.is_none() && f > f0);
//! # Ok::<(), braidmesh::Error>(())
//! ```

use num_dual::{Dual, DualNum};

/// Rod stiffnesses: bending about $d_1$, $d_2$, twist. In SI units (N m²) for a density
/// written by a user; inside the solver ([`Scaled`](super::scaled::Scaled)) the scaled $b_i = B_i/B_\mathrm{ref}$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stiffness {
    /// $[B_1, B_2, B_3]$: the paper's $B_1, B_2$ (bending about $d_1$, $d_2$) and $B_3$
    /// (torsion about $d_3$), N m².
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

/// A strain-energy density of an inextensible Kirchhoff rod, in SI units: $W$ in J/m of the
/// strain deviations $\Delta u_i$ in 1/m, with the stiffnesses $B_i$ in N m² (the module
/// docs; the library evaluates it in its own units through [`Scaled`](super::scaled::Scaled)).
///
/// **Send + Sync**: a `Simulation` (run layer) owns its density, and sweeps and the design
/// search solve scenes on several threads at once (rayon, feature `parallel`), each reading
/// the density; a density is a pure function of its parameters, so this costs nothing.
///
/// **Not a trait object**: [`EnergyDensity::density`] is generic over the number type (it
/// runs on `f64`, second-order duals for the Hessians, hyper-hyper-duals for the third
/// derivatives), and a generic method has no single entry in a vtable, so
/// `dyn EnergyDensity` does not exist. To choose a density at run time, use an enum that
/// forwards to its variants (as the registry's `Builtin` does) and `Simulation<YourEnum>`.
///
/// **Registered at built-in speed**: [`DualNum`] is `'static`, so a density registered by
/// name runs monomorphized for the number types the pipeline uses (`model::registry`).
///
/// `braidmesh check` tests the contract: $W(0) = 0$, $\nabla W(0) = 0$, a positive definite
/// Hessian at 0, [`EnergyDensity::parts`] summing to W, and exact derivatives up to the
/// third.
pub trait EnergyDensity: Send + Sync {
    /// $W(\Delta u)$ (J/m) with $\Delta u$ in 1/m and `k` in N m²; must vanish with zero
    /// gradient at $\Delta u = 0$.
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

    /// $\partial W/\partial B_i$ at $\Delta u$ (SI), exactly, for the sensitivities of the
    /// path to the fiber stiffnesses (`path::parameters`).
    ///
    /// Default: from [`EnergyDensity::parametric_density`] with $B_i$ a dual number; `None`
    /// when the density gives no parametric form (a scene asking for a sensitivity that
    /// needs it is refused) or `i` is not 0, 1 or 2.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        if i >= 3 {
            return None;
        }
        let b = std::array::from_fn(|a| seeded(k.b[a], a == i));
        let c: Vec<Dual<D, f64>> = self
            .parameters()
            .iter()
            .map(|(_, v)| seeded(*v, false))
            .collect();
        Some(self.parametric_density(du.map(Dual::from_re), b, &c)?.eps)
    }

    /// $\partial W/\partial c_j$ at $\Delta u$ for the density's own parameter $c_j$ of
    /// [`EnergyDensity::parameters`] (in its units there), exactly.
    ///
    /// Default: from [`EnergyDensity::parametric_density`] with $c_j$ a dual number; `None`
    /// without a parametric form or for an index out of range.
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        let params = self.parameters();
        if j >= params.len() {
            return None;
        }
        let b = k.b.map(|v| seeded(v, false));
        let c: Vec<Dual<D, f64>> = params
            .iter()
            .enumerate()
            .map(|(a, (_, v))| seeded(*v, a == j))
            .collect();
        Some(self.parametric_density(du.map(Dual::from_re), b, &c)?.eps)
    }

    /// $\partial W/\partial s$ for a scale $s$ of the solver's units at fixed scaled strains
    /// and stiffnesses: only the library's [`Scaled`](super::scaled::Scaled) view gives it (a density in the
    /// solver's units depends on $R_0$ and $B_\mathrm{ref}$). A density written in SI
    /// units leaves the default, `None`.
    fn scale_derivative<D: DualNum<f64> + Copy>(
        &self,
        _s: SolverScale,
        _du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        None
    }

    /// The density's own parameters, by name and value, in the order in which
    /// [`EnergyDensity::parametric_density`] takes them. For a registered density the
    /// names are the keys of its `[model.<name>]` table and the values are in the table's
    /// units: `[output] sensitivities` may then name `model.<name>.<parameter>`. Default:
    /// none.
    fn parameters(&self) -> Vec<(String, f64)> {
        Vec::new()
    }

    /// W at $\Delta u$ with the stiffnesses `b` (N m²) and the parameters `c` (those of
    /// [`EnergyDensity::parameters`], in its order) given as numbers of type `D`, so that
    /// they can be dual numbers: the opt-in of a density to exact sensitivities in the
    /// fiber keys (which move its stiffnesses and the scale $B_\mathrm{ref}$) and in its own
    /// parameters ([`EnergyDensity::stiffness_derivative`] and
    /// [`EnergyDensity::parameter_derivative`] derive from it). At `b = k.b` and the values
    /// of [`EnergyDensity::parameters`] it must equal [`EnergyDensity::density`] (write W
    /// once, in a function both call; `braidmesh check` tests it). `None` (the default): not
    /// available, and a scene asking for such a sensitivity is refused naming
    /// `output.sensitivities`.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        _du: [D; 3],
        _b: [D; 3],
        _c: &[D],
    ) -> Option<D> {
        None
    }
}

/// `v` as a dual number around numbers of type `D`, with derivative 1 when `on`.
fn seeded<D: DualNum<f64> + Copy>(v: f64, on: bool) -> Dual<D, f64> {
    Dual::new(D::from(v), if on { D::one() } else { D::zero() })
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

/// $\tfrac12\left[B_1\Delta u_1^2 + B_2\Delta u_2^2 + B_3\Delta u_3^2\right]$ with the
/// stiffnesses as numbers of any type: [`Quadratic`]'s W, written once.
fn quadratic<D, B: Copy>(du: [D; 3], b: [B; 3]) -> D
where
    D: DualNum<f64> + Copy + std::ops::Mul<B, Output = D>,
{
    (du[0] * du[0] * b[0] + du[1] * du[1] * b[1] + du[2] * du[2] * b[2]) * 0.5
}

/// The paper's quadratic density
/// $W = \tfrac12\left[B_1\Delta u_1^2 + B_2\Delta u_2^2 + B_3\Delta u_3^2\right]$.
///
/// It is homogeneous in the units: scaled by [`Scaled`](super::scaled::Scaled) it is the same expression in the
/// scaled strains and stiffnesses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Quadratic;

impl EnergyDensity for Quadratic {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        quadratic(du, k.b)
    }
    fn name(&self) -> String {
        "quadratic".into()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        (0..3).map(|i| du[i] * du[i] * (0.5 * k.b[i])).collect()
    }
    /// W is linear in $B$: $\partial W/\partial B_i = \tfrac12\Delta u_i^2$.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        du.get(i).map(|d| *d * *d * 0.5)
    }
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        _c: &[D],
    ) -> Option<D> {
        Some(quadratic(du, b))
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

/// The names of [`Superquadratic`]'s parameters, as `[model.superquadratic]` gives them.
pub(crate) const QUARTIC_NAMES: [&str; 3] = ["quartic_nm4[0]", "quartic_nm4[1]", "quartic_nm4[2]"];

/// A stiffening density
/// $W = \sum_i \left[\tfrac12 B_i\Delta u_i^2 + \tfrac14 C_i\Delta u_i^4\right]$
/// (the paper's outlook: "energy densities growing faster than quadratically"), with the
/// quartic coefficients $C_i$ in N m⁴ (`[model.superquadratic] quartic_nm4`); with
/// $C_i = 0$ it is [`Quadratic`] exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Superquadratic {
    /// Quartic coefficients $[C_1, C_2, C_3]$ (N m⁴).
    pub c: [f64; 3],
}

impl Superquadratic {
    /// W with the stiffnesses and the quartic coefficients as numbers of any type.
    fn w<D, B: Copy>(du: [D; 3], b: [B; 3], c: [B; 3]) -> D
    where
        D: DualNum<f64> + Copy + std::ops::Mul<B, Output = D>,
    {
        // The quadratic part is Quadratic's own expression, so that with C = 0 (quartic
        // terms exactly +0, also in every derivative) the results are bitwise identical.
        let mut w = quadratic(du, b);
        for i in 0..3 {
            let d2 = du[i] * du[i];
            w += d2 * d2 * 0.25 * c[i];
        }
        w
    }
}

impl EnergyDensity for Superquadratic {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        Superquadratic::w(du, k.b, self.c)
    }
    fn name(&self) -> String {
        format!("superquadratic (C = {:?} N m⁴)", self.c)
    }
    /// The quartic terms do not depend on $B$: the quadratic's $\partial W/\partial B_i$.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        Quadratic.stiffness_derivative(i, du, k)
    }
    /// W is linear in $C$: $\partial W/\partial C_j = \tfrac14\Delta u_j^4$.
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        _k: &Stiffness,
    ) -> Option<D> {
        du.get(j).map(|d| {
            let d2 = *d * *d;
            d2 * d2 * 0.25
        })
    }
    /// $C_1, C_2, C_3$ by their `[model.superquadratic]` names (`QUARTIC_NAMES`).
    fn parameters(&self) -> Vec<(String, f64)> {
        QUARTIC_NAMES
            .iter()
            .zip(self.c)
            .map(|(n, c)| (n.to_string(), c))
            .collect()
    }
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        Some(Superquadratic::w(
            du,
            b,
            [*c.first()?, *c.get(1)?, *c.get(2)?],
        ))
    }
}

/// What a density's contract at $\Delta u = 0$ measures: $|W(0)|$, the largest
/// $|\partial W/\partial\Delta u_i|$, the Hessian's asymmetry and its extreme eigenvalues
/// (from second-order dual numbers, in the density's own units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ZeroState {
    /// $|W(0)|$ (the larger of the dual and the plain `f64` evaluation).
    pub w0: f64,
    /// The largest $|\partial W/\partial\Delta u_i|$ at 0.
    pub grad: f64,
    /// The largest $|H_{ab} - H_{ba}|$ at 0.
    pub asym: f64,
    /// The largest $|H_{ab}|$ at 0.
    pub hmax: f64,
    /// The smallest eigenvalue of the symmetric part of the Hessian at 0.
    pub lmin: f64,
    /// The largest one.
    pub lmax: f64,
    /// The largest $|B_i|$ (the scale of the limits).
    pub bmax: f64,
}

/// Value, gradient and Hessian of W at Δu from second-order dual numbers.
pub(crate) fn w_hessian<W: EnergyDensity>(
    w: &W,
    k: &Stiffness,
    du: [f64; 3],
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    use nalgebra::SVector;
    use num_dual::{hessian, Dual2SVec64};
    let x = SVector::<f64, 3>::from(du);
    let (v, g, h) = hessian(
        |y: SVector<Dual2SVec64<3>, 3>| w.density([y[0], y[1], y[2]], k),
        &x,
    );
    (
        v,
        [g[0], g[1], g[2]],
        std::array::from_fn(|a| std::array::from_fn(|b| h[(a, b)])),
    )
}

impl ZeroState {
    /// The density `w` at $\Delta u = 0$ with stiffnesses `k`.
    pub(crate) fn of<W: EnergyDensity>(w: &W, k: &Stiffness) -> Self {
        let (w0, g0, h0) = w_hessian(w, k, [0.0; 3]);
        let w0_64 = w.density([0.0; 3], k);
        let hmax = h0.iter().flatten().fold(0.0f64, |m, h| m.max(h.abs()));
        let asym = (0..3)
            .flat_map(|a| (0..3).map(move |b| (a, b)))
            .fold(0.0f64, |m, (a, b)| m.max((h0[a][b] - h0[b][a]).abs()));
        let sym = nalgebra::Matrix3::from_fn(|a, b| 0.5 * (h0[a][b] + h0[b][a]));
        let eig = sym.symmetric_eigenvalues();
        ZeroState {
            w0: w0.abs().max(w0_64.abs()),
            grad: g0.iter().fold(0.0f64, |m, g| m.max(g.abs())),
            asym,
            hmax,
            lmin: eig.iter().copied().fold(f64::INFINITY, f64::min),
            lmax: eig.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            bmax: k.b.iter().fold(0.0f64, |m, b| m.max(b.abs())).max(1e-300),
        }
    }

    /// The four conditions of the contract, each as (what is required, the measured
    /// value, its limit, whether it holds): W(0) = 0 and ∇W(0) = 0 to $10^{-12}$ times
    /// the largest stiffness, the Hessian symmetric and positive definite to $10^{-12}$
    /// times its size.
    pub(crate) fn conditions(&self) -> [(&'static str, f64, f64, bool); 4] {
        let lim = 1e-12 * self.bmax;
        let asym_lim = 1e-12 * self.hmax.max(self.bmax);
        let pd_lim = 1e-12 * self.lmax.abs().max(self.bmax);
        [
            ("W(0) = 0", self.w0, lim, self.w0 <= lim),
            (
                "∇W(0) = 0 (largest |∂W/∂Δu_i|)",
                self.grad,
                lim,
                self.grad <= lim,
            ),
            (
                "Hessian at 0 symmetric (largest |H_ab − H_ba|)",
                self.asym,
                asym_lim,
                self.asym <= asym_lim,
            ),
            (
                "Hessian at 0 positive definite (smallest eigenvalue)",
                self.lmin,
                pd_lim,
                self.lmin.is_finite() && self.lmin > pd_lim,
            ),
        ]
    }
}

/// The density's contract at $\Delta u = 0$ (the unstrained helix is the stress-free
/// reference: W(0) = 0, ∇W(0) = 0, a positive-definite Hessian), as `braidmesh check`
/// states it ([`ZeroState::conditions`]): an error naming the first condition that fails,
/// with its value and limit. Run when a scene is resolved and when a density is handed to
/// a simulation, so that a density that breaks it is refused before a path is solved.
pub(crate) fn check_zero_state<W: EnergyDensity>(w: &W, k: &Stiffness) -> crate::error::Result<()> {
    let z = ZeroState::of(w, k);
    match z.conditions().into_iter().find(|c| !c.3) {
        None => Ok(()),
        Some((what, value, limit, _)) => Err(crate::error::Error::field(
            "model.energy",
            format!(
                "the density `{}` breaks its contract at Δu = 0: {what} fails ({value:e} against the limit {limit:e}); \
                 the unstrained helix must be its stress-free, stable reference (`braidmesh check SCENE` reports \
                 every condition)",
                w.name()
            ),
        )),
    }
}

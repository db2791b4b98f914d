//! Energy densities by name: what a scene's `[model] energy = "<name>"` may say, and
//! [`Builtin`], the density the pipeline runs a scene with.
//!
//! A [`Registry`] maps a name to a constructor that builds a density from the scene's
//! `[model.<name>]` table. The density is written **in SI units**, like every density
//! ([`crate::model::energy`]): $W$ in J/m as a function of the strain deviations
//! $\Delta u_i$ in 1/m, handed the stiffnesses $B_i$ in N m² (through [`Stiffness`]),
//! with its own parameters as the table gives them. The library evaluates it in the
//! solver's units through the one [`crate::model::scaled::Scaled`] view, as it does the
//! built-in densities and one handed to `Simulation::with_density`.
//!
//! A registry is a value: `Scene::resolve_with(&registry)` resolves a scene naming its
//! densities, and `cli::main_with(registry)` hands it to every command of the command line
//! (`run`, `sweep`, `design`, `study`, `check`). The built-in names `"quadratic"` and
//! `"superquadratic"` are always there and cannot be replaced.
//!
//! **Dispatch at built-in speed.** [`EnergyDensity`] is generic over the number type and
//! so has no trait object. [`Registry::register`] knows the density's type, and stores it
//! as an object whose methods are that density's own code, monomorphized for each number
//! type the pipeline evaluates densities in (`f64`, the second-order duals of the assembly
//! in 3 and 5 inputs, the first-order, hyper- and hyper-hyper-duals of the sensitivities,
//! the fronts and the checks, and the nested duals of the scale derivatives). [`Custom`]
//! forwards a call in one of these types to that code: one indirect call per quadrature
//! point, nothing else. A call in any other number type is evaluated exactly (every
//! derivative the pipeline takes of $W$ is of order ≤ 3) as the third-order Taylor
//! polynomial of $W$'s jet at the real part of $\Delta u$, the jet from hyper-hyper-dual
//! numbers.
//!
//! **Sensitivities.** The derivatives in the stiffnesses and the density's own parameters
//! are those of [`EnergyDensity::stiffness_derivative`] and
//! [`EnergyDensity::parameter_derivative`], which a density gives by opting in with
//! [`EnergyDensity::parameters`] and [`EnergyDensity::parametric_density`] (W with its
//! stiffnesses and parameters as numbers of the generic type; see `examples/custom_cli.rs`).

use super::energy::{EnergyDensity, Quadratic, Stiffness, Superquadratic};
use crate::error::{Error, Result};
use num_dual::{Dual, Dual2SVec64, Dual64, DualNum, HyperDual64, HyperHyperDual64};
use serde::de::DeserializeOwned;
use std::any::Any;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

/// The built-in density names (always registered).
pub(crate) const BUILTIN_NAMES: [&str; 2] = ["quadratic", "superquadratic"];

/// Value, gradient, Hessian and third derivatives of a function of the three strains at
/// one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Jet {
    value: f64,
    gradient: [f64; 3],
    hessian: [[f64; 3]; 3],
    third: [[[f64; 3]; 3]; 3],
}

impl Jet {
    /// The jet's Taylor polynomial at the point plus `h` (the real parts of `h` are zero):
    /// exact in every derivative up to the third.
    fn taylor<D: DualNum<f64> + Copy>(&self, h: [D; 3]) -> D {
        let mut w = D::from(self.value);
        for i in 0..3 {
            let mut inner = D::from(self.gradient[i]);
            for j in 0..3 {
                let mut second = D::from(0.5 * self.hessian[i][j]);
                for k in 0..3 {
                    second += h[k] * (self.third[i][j][k] / 6.0);
                }
                inner += h[j] * second;
            }
            w += h[i] * inner;
        }
        w
    }
}

/// The jets of the functions `f` returns (a density and its parts) at `x`, from ten
/// hyper-hyper-dual evaluations (one per $i \le j \le k$); `None` when an evaluation is.
fn jets_of(
    f: impl Fn([HyperHyperDual64; 3]) -> Option<Vec<HyperHyperDual64>>,
    x: [f64; 3],
) -> Option<Vec<Jet>> {
    let mut out: Vec<Jet> = Vec::new();
    for i in 0..3 {
        for j in i..3 {
            for k in j..3 {
                let arg = std::array::from_fn(|a| {
                    let e = |b: usize| if a == b { 1.0 } else { 0.0 };
                    HyperHyperDual64::new(x[a], e(i), e(j), e(k), 0.0, 0.0, 0.0, 0.0)
                });
                let vals = f(arg)?;
                if out.is_empty() {
                    out = vec![Jet::default(); vals.len()];
                }
                for (jet, v) in out.iter_mut().zip(vals) {
                    jet.value = v.re;
                    jet.gradient[i] = v.eps1;
                    jet.gradient[j] = v.eps2;
                    jet.gradient[k] = v.eps3;
                    for (a, b, d) in [(i, j, v.eps1eps2), (i, k, v.eps1eps3), (j, k, v.eps2eps3)] {
                        jet.hessian[a][b] = d;
                        jet.hessian[b][a] = d;
                    }
                    for [a, b, c] in [
                        [i, j, k],
                        [i, k, j],
                        [j, i, k],
                        [j, k, i],
                        [k, i, j],
                        [k, j, i],
                    ] {
                        jet.third[a][b][c] = v.eps1eps2eps3;
                    }
                }
            }
        }
    }
    Some(out)
}

/// What a registered density is asked for at one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Quantity {
    /// [`EnergyDensity::density`].
    Density,
    /// [`EnergyDensity::stiffness_derivative`] in $B_i$.
    Stiffness(usize),
    /// [`EnergyDensity::parameter_derivative`] in $c_j$.
    Parameter(usize),
}

/// `q` of the density `w` at `du`, in the number type `D`.
#[inline]
fn evaluate<W: EnergyDensity, D: DualNum<f64> + Copy>(
    w: &W,
    q: Quantity,
    du: [D; 3],
    k: &Stiffness,
) -> Option<D> {
    match q {
        Quantity::Density => Some(w.density(du, k)),
        Quantity::Stiffness(i) => w.stiffness_derivative(i, du, k),
        Quantity::Parameter(j) => w.parameter_derivative(j, du, k),
    }
}

/// A value of the concrete type `T` as the generic type `D` (`None` unless they are one).
#[inline]
fn cast<T: 'static, D: Copy + 'static>(v: T) -> Option<D> {
    (&v as &dyn Any).downcast_ref::<D>().copied()
}

/// Declares [`DynDensity`] with one method pair per number type, its blanket
/// implementation, and the dispatch from a generic number type to those methods.
macro_rules! monomorphized {
    ($($eval:ident, $parts:ident: $t:ty;)*) => {
        /// The object-safe face of an [`EnergyDensity`]: its own code for each number type
        /// of the pipeline, and its jets for any other. Every `EnergyDensity + 'static` is
        /// one (blanket implementation).
        trait DynDensity: Send + Sync {
            $(
                /// A quantity of the density in this number type.
                fn $eval(&self, q: Quantity, du: [$t; 3], k: &Stiffness) -> Option<$t>;
                /// [`EnergyDensity::parts`] in this number type.
                fn $parts(&self, du: [$t; 3], k: &Stiffness) -> Vec<$t>;
            )*
            /// The jet of a quantity at the real point `du`.
            fn jet(&self, q: Quantity, du: [f64; 3], k: &Stiffness) -> Option<Jet>;
            /// The jets of [`EnergyDensity::parts`] at `du`.
            fn part_jets(&self, du: [f64; 3], k: &Stiffness) -> Vec<Jet>;
            /// [`EnergyDensity::name`].
            fn dyn_name(&self) -> String;
            /// [`EnergyDensity::part_names`].
            fn dyn_part_names(&self) -> Vec<String>;
            /// [`EnergyDensity::parameters`].
            fn dyn_parameters(&self) -> Vec<(String, f64)>;
            /// Whether the density gives [`EnergyDensity::parametric_density`].
            fn dyn_parametric(&self) -> bool;
            /// [`EnergyDensity::parametric_density`] in [`Dual64`] (what [`parametric_gap`]
            /// needs).
            fn dyn_parametric_density(
                &self,
                du: [Dual64; 3],
                b: [Dual64; 3],
                c: &[Dual64],
            ) -> Option<Dual64>;
        }

        impl<W: EnergyDensity + 'static> DynDensity for W {
            $(
                fn $eval(&self, q: Quantity, du: [$t; 3], k: &Stiffness) -> Option<$t> {
                    evaluate(self, q, du, k)
                }
                fn $parts(&self, du: [$t; 3], k: &Stiffness) -> Vec<$t> {
                    self.parts(du, k)
                }
            )*
            fn jet(&self, q: Quantity, du: [f64; 3], k: &Stiffness) -> Option<Jet> {
                jets_of(|x| Some(vec![evaluate(self, q, x, k)?]), du)?
                    .first()
                    .copied()
            }
            fn part_jets(&self, du: [f64; 3], k: &Stiffness) -> Vec<Jet> {
                jets_of(|x| Some(self.parts(x, k)), du).unwrap_or_default()
            }
            fn dyn_name(&self) -> String {
                self.name()
            }
            fn dyn_part_names(&self) -> Vec<String> {
                self.part_names()
            }
            fn dyn_parameters(&self) -> Vec<(String, f64)> {
                self.parameters()
            }
            fn dyn_parametric(&self) -> bool {
                let c: Vec<f64> = self.parameters().iter().map(|(_, v)| *v).collect();
                self.parametric_density([0.0; 3], [1.0; 3], &c).is_some()
            }
            fn dyn_parametric_density(
                &self,
                du: [Dual64; 3],
                b: [Dual64; 3],
                c: &[Dual64],
            ) -> Option<Dual64> {
                self.parametric_density(du, b, c)
            }
        }

        /// `q` at `du` through the density's own code when `D` is one of the pipeline's
        /// number types; `None` (outer) when it is not.
        #[inline]
        fn monomorphic<D: DualNum<f64> + Copy>(
            w: &dyn DynDensity,
            q: Quantity,
            du: [D; 3],
            k: &Stiffness,
        ) -> Option<Option<D>> {
            let any = &du as &dyn Any;
            $(
                if let Some(du) = any.downcast_ref::<[$t; 3]>() {
                    return Some(w.$eval(q, *du, k).and_then(cast));
                }
            )*
            None
        }

        /// [`EnergyDensity::parts`] through the density's own code when `D` is one of the
        /// pipeline's number types.
        fn monomorphic_parts<D: DualNum<f64> + Copy>(
            w: &dyn DynDensity,
            du: [D; 3],
            k: &Stiffness,
        ) -> Option<Vec<D>> {
            let any = &du as &dyn Any;
            $(
                if let Some(du) = any.downcast_ref::<[$t; 3]>() {
                    return w.$parts(*du, k).into_iter().map(cast).collect();
                }
            )*
            None
        }
    };
}

monomorphized! {
    eval_f64, parts_f64: f64;
    eval_dual, parts_dual: Dual64;
    eval_hyper, parts_hyper: HyperDual64;
    eval_hyper3, parts_hyper3: HyperHyperDual64;
    eval_second3, parts_second3: Dual2SVec64<3>;
    eval_second5, parts_second5: Dual2SVec64<5>;
    eval_nested_f64, parts_nested_f64: Dual<f64, f64>;
    eval_nested_dual, parts_nested_dual: Dual<Dual64, f64>;
    eval_nested_hyper, parts_nested_hyper: Dual<HyperDual64, f64>;
}

/// $|a - b|$ relative to the larger of $|a|$, $|b|$ (0 when both are 0, ∞ with a NaN).
pub(crate) fn relative_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
    if d.is_nan() {
        f64::INFINITY
    } else {
        d
    }
}

/// The largest relative gap, over `points`, between [`EnergyDensity::parametric_density`]
/// at the stiffnesses `k` and the density's own parameters and [`EnergyDensity::density`],
/// in value and gradient ([`Dual64`]); `None` when the density gives no parametric form.
pub(crate) fn parametric_gap<W: EnergyDensity + ?Sized>(
    w: &W,
    k: &Stiffness,
    points: &[[f64; 3]],
) -> Option<f64> {
    let c: Vec<Dual64> = w
        .parameters()
        .iter()
        .map(|(_, v)| Dual64::from(*v))
        .collect();
    let mut worst = 0.0f64;
    for du in points {
        for i in 0..3 {
            let x: [Dual64; 3] = std::array::from_fn(|a| {
                let d = Dual64::from(du[a]);
                if a == i {
                    d.derivative()
                } else {
                    d
                }
            });
            let pw = w.parametric_density(x, k.b.map(Dual64::from), &c)?;
            let d = w.density(x, k);
            worst = worst
                .max(relative_gap(pw.re, d.re))
                .max(relative_gap(pw.eps, d.eps));
        }
    }
    Some(worst)
}

/// A registered density, built from its scene table, in SI units: the
/// [`Builtin::Custom`] variant. See the module docs for how it evaluates.
#[derive(Clone)]
pub struct Custom {
    name: String,
    table: toml::Table,
    inner: Arc<dyn DynDensity>,
}

impl Custom {
    /// The registered name (`[model] energy`).
    pub fn registered_name(&self) -> &str {
        &self.name
    }
    /// The `[model.<name>]` table it was built from (SI units).
    pub fn table(&self) -> &toml::Table {
        &self.table
    }
    /// Whether the registered density gives [`EnergyDensity::parametric_density`] (the
    /// opt-in to the sensitivities in the fiber keys and its own parameters).
    pub fn parametric(&self) -> bool {
        self.inner.dyn_parametric()
    }
    /// `q` at `du`: the density's own code in a pipeline number type, else the Taylor
    /// polynomial of its jet (exact to the third order).
    #[inline]
    fn quantity<D: DualNum<f64> + Copy>(
        &self,
        q: Quantity,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        if let Some(v) = monomorphic(&*self.inner, q, du, k) {
            return v;
        }
        let (x, h) = split(du);
        Some(self.inner.jet(q, x, k)?.taylor(h))
    }
}

/// The real point and the offsets (zero real parts) of a strain deviation.
fn split<D: DualNum<f64> + Copy>(du: [D; 3]) -> ([f64; 3], [D; 3]) {
    (du.map(|d| d.re()), du.map(|d| d - D::from(d.re())))
}

impl fmt::Debug for Custom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Custom({:?}, {})", self.name, self.table)
    }
}

impl PartialEq for Custom {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.table == other.table
    }
}

impl EnergyDensity for Custom {
    #[inline]
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        match self.quantity(Quantity::Density, du, k) {
            Some(w) => w,
            // The density is always available: the jet of a plain evaluation.
            None => D::from(f64::NAN),
        }
    }
    fn name(&self) -> String {
        self.inner.dyn_name()
    }
    fn part_names(&self) -> Vec<String> {
        self.inner.dyn_part_names()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        if let Some(p) = monomorphic_parts(&*self.inner, du, k) {
            return p;
        }
        let (x, h) = split(du);
        self.inner
            .part_jets(x, k)
            .iter()
            .map(|j| j.taylor(h))
            .collect()
    }
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        self.quantity(Quantity::Stiffness(i), du, k)
    }
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        self.quantity(Quantity::Parameter(j), du, k)
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        self.inner.dyn_parameters()
    }
    /// The registered density's own parametric form in [`Dual64`] (the check of its
    /// contract); `None` in other number types.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        let du = *(&du as &dyn Any).downcast_ref::<[Dual64; 3]>()?;
        let b = *(&b as &dyn Any).downcast_ref::<[Dual64; 3]>()?;
        let c: Vec<Dual64> = c.iter().map(|v| cast(*v)).collect::<Option<_>>()?;
        cast(self.inner.dyn_parametric_density(du, b, &c)?)
    }
}

/// The density the pipeline runs a scene with (`[model] energy`), in SI units.
#[derive(Clone, Debug, PartialEq)]
pub enum Builtin {
    /// `energy = "quadratic"`: the paper's density.
    Quadratic(Quadratic),
    /// `energy = "superquadratic"`, with the coefficients of `[model.superquadratic]`.
    Superquadratic(Superquadratic),
    /// `energy = "<name>"` of a density registered by name ([`Registry`]), with the
    /// parameters of `[model.<name>]`.
    Custom(Custom),
}

impl Builtin {
    /// The name a scene gives it by (`[model] energy`): `"quadratic"`, `"superquadratic"`
    /// or the registered name; the prefix of its sensitivity keys `model.<name>.<parameter>`.
    pub fn registered_name(&self) -> &str {
        match self {
            Builtin::Quadratic(_) => BUILTIN_NAMES[0],
            Builtin::Superquadratic(_) => BUILTIN_NAMES[1],
            Builtin::Custom(c) => c.registered_name(),
        }
    }
}

/// Forwards a method call to the variant's density.
macro_rules! forward {
    ($self:ident, $w:ident => $call:expr) => {
        match $self {
            Builtin::Quadratic($w) => $call,
            Builtin::Superquadratic($w) => $call,
            Builtin::Custom($w) => $call,
        }
    };
}

impl EnergyDensity for Builtin {
    #[inline]
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        forward!(self, w => w.density(du, k))
    }
    fn name(&self) -> String {
        forward!(self, w => w.name())
    }
    fn part_names(&self) -> Vec<String> {
        forward!(self, w => w.part_names())
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        forward!(self, w => w.parts(du, k))
    }
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        forward!(self, w => w.stiffness_derivative(i, du, k))
    }
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        forward!(self, w => w.parameter_derivative(j, du, k))
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        forward!(self, w => w.parameters())
    }
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        forward!(self, w => w.parametric_density(du, b, c))
    }
}

type Build = Arc<dyn Fn(&toml::Table) -> Result<Arc<dyn DynDensity>> + Send + Sync>;

/// Energy densities by name, each built from its `[model.<name>]` table (SI units).
///
/// ```
/// use braidmesh::Registry;
/// use braidmesh::{EnergyDensity, Stiffness};
/// use num_dual::DualNum;
///
/// /// W = Σ Bᵢ/κ² (cosh κΔuᵢ − 1), κ in metres (SI, as the scene gives it).
/// struct Cosh { kappa_m: f64 }
/// impl EnergyDensity for Cosh {
///     fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
///         let c = self.kappa_m;
///         (0..3).fold(D::zero(), |w, i| w + ((du[i] * c).cosh() - 1.0) * (k.b[i] / (c * c)))
///     }
///     fn name(&self) -> String { format!("cosh (κ = {} m)", self.kappa_m) }
/// }
/// #[derive(serde::Deserialize)]
/// #[serde(deny_unknown_fields)]
/// struct CoshSpec { kappa_m: f64 }
///
/// let mut registry = Registry::new();
/// registry.register("cosh", |s: CoshSpec| Ok(Cosh { kappa_m: s.kappa_m }))?;
/// assert_eq!(registry.names(), ["cosh", "quadratic", "superquadratic"]);
/// # Ok::<(), braidmesh::Error>(())
/// ```
#[derive(Clone, Default)]
pub struct Registry {
    entries: BTreeMap<String, Build>,
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Registry")
            .field("names", &self.names())
            .finish()
    }
}

impl Registry {
    /// A registry with the built-in densities only.
    pub fn new() -> Self {
        Registry::default()
    }

    /// Register density `name`, built by `build` from its `[model.<name>]` table
    /// deserialized into `S` (a missing table deserializes from an empty one; use
    /// `#[serde(deny_unknown_fields)]` on `S` so that unknown keys are errors). Errors when
    /// `name` is a built-in or already registered, or is not a plain lowercase key.
    pub fn register<S, W, F>(&mut self, name: &str, build: F) -> Result<&mut Self>
    where
        S: DeserializeOwned,
        W: EnergyDensity + 'static,
        F: Fn(S) -> Result<W> + Send + Sync + 'static,
    {
        if BUILTIN_NAMES.contains(&name) || self.entries.contains_key(name) {
            return Err(Error::field(
                "model.energy",
                format!("density `{name}` is already registered"),
            ));
        }
        let plain = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-');
        if !plain || ["phi", "ends", "energy"].contains(&name) {
            return Err(Error::field(
                "model.energy",
                format!("`{name}` cannot name a density (lowercase letters, digits, `_`, `-`; not phi, ends or energy)"),
            ));
        }
        let field = format!("model.{name}");
        let build: Build = Arc::new(move |t: &toml::Table| {
            let spec: S =
                toml::Value::Table(t.clone())
                    .try_into()
                    .map_err(|e: toml::de::Error| {
                        Error::field(field.clone(), e.message().to_string())
                    })?;
            Ok(Arc::new(build(spec)?) as Arc<dyn DynDensity>)
        });
        self.entries.insert(name.to_string(), build);
        Ok(self)
    }

    /// Every name a scene may give as `[model] energy`, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = BUILTIN_NAMES.iter().map(|s| s.to_string()).collect();
        v.extend(self.entries.keys().cloned());
        v.sort();
        v
    }

    /// Build registered density `name` from its table (in SI units). Errors name the
    /// field: an unknown name lists the registered ones.
    pub fn build(&self, name: &str, table: &toml::Table) -> Result<Custom> {
        let Some(b) = self.entries.get(name) else {
            let list: Vec<String> = self.names().iter().map(|n| format!("\"{n}\"")).collect();
            return Err(Error::field(
                "model.energy",
                format!(
                    "unknown density \"{name}\": registered are {}",
                    list.join(", ")
                ),
            ));
        };
        Ok(Custom {
            name: name.to_string(),
            table: table.clone(),
            inner: b(table)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual2_64, Dual3_64};

    /// W = Σ Bᵢ/κ² (cosh κΔuᵢ − 1) + C Δu₁Δu₃ (SI): couples the strains, so that every
    /// mixed derivative is tested.
    struct CoshCoupled {
        kappa: f64,
        c: f64,
    }
    impl EnergyDensity for CoshCoupled {
        fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
            let w = (0..3).fold(D::zero(), |w, i| {
                w + ((du[i] * self.kappa).cosh() - 1.0) * (k.b[i] / (self.kappa * self.kappa))
            });
            w + du[0] * du[2] * self.c
        }
        fn name(&self) -> String {
            "cosh coupled".into()
        }
    }

    #[derive(serde::Deserialize)]
    struct Spec {
        kappa: f64,
    }

    fn custom() -> Custom {
        let mut r = Registry::new();
        r.register("cc", |s: Spec| {
            Ok(CoshCoupled {
                kappa: s.kappa,
                c: 0.3,
            })
        })
        .unwrap();
        let mut t = toml::Table::new();
        t.insert("kappa".into(), toml::Value::Float(0.7));
        r.build("cc", &t).unwrap()
    }

    const K: Stiffness = Stiffness { b: [1.0, 0.8, 0.6] };
    const X: [f64; 3] = [0.4, -0.9, 0.25];

    /// In a number type of the pipeline the registered density is its own code: bitwise
    /// the density evaluated directly.
    #[test]
    fn pipeline_number_types_run_the_densitys_own_code() {
        let w = CoshCoupled { kappa: 0.7, c: 0.3 };
        let c = custom();
        let du: [Dual2SVec64<5>; 3] =
            std::array::from_fn(|a| Dual2SVec64::<5>::from_re(X[a]).derivative(a));
        let (direct, registered) = (w.density(du, &K), c.density(du, &K));
        assert_eq!(format!("{direct:?}"), format!("{registered:?}"));
        assert_eq!(w.density(X, &K).to_bits(), c.density(X, &K).to_bits());
        let p: Vec<f64> = c.parts(X, &K);
        assert_eq!(p, w.parts(X, &K));
    }

    /// In any other number type it is the Taylor polynomial of its third-order jet:
    /// exact to round-off in every derivative up to the third.
    #[test]
    fn other_number_types_get_the_exact_jet() {
        let w = CoshCoupled { kappa: 0.7, c: 0.3 };
        let c = custom();
        for i in 0..3 {
            for j in 0..3 {
                let du: [Dual3_64; 3] = std::array::from_fn(|a| {
                    let e = |b: usize, v: f64| if a == b { v } else { 0.0 };
                    Dual3_64::new(X[a], e(i, 1.0) + e(j, 0.5), 0.0, 0.0)
                });
                let (a, b) = (w.density(du, &K), c.density(du, &K));
                for (x, y) in [(a.re, b.re), (a.v1, b.v1), (a.v2, b.v2), (a.v3, b.v3)] {
                    assert!((x - y).abs() <= 1e-13 * (1.0 + x.abs()), "{a:?} vs {b:?}");
                }
                let du: [Dual2_64; 3] = std::array::from_fn(|a| {
                    Dual2_64::new(X[a], if a == i { 1.0 } else { 0.0 }, 0.0)
                });
                let (a, b) = (w.density(du, &K), c.density(du, &K));
                for (x, y) in [(a.re, b.re), (a.v1, b.v1), (a.v2, b.v2)] {
                    assert!((x - y).abs() <= 1e-13 * (1.0 + x.abs()), "{a:?} vs {b:?}");
                }
            }
        }
    }

    /// Without a parametric form there is no derivative in the stiffnesses, in any type.
    #[test]
    fn no_parametric_form_no_stiffness_derivative() {
        let c = custom();
        assert!(!c.parametric());
        assert_eq!(c.stiffness_derivative(0, X, &K), None);
        let du = X.map(Dual2_64::from_re);
        assert_eq!(c.stiffness_derivative(1, du, &K), None);
    }
}

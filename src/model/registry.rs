//! Energy densities by name: what a scene's `[model] energy = "<name>"` may say.
//!
//! A [`Registry`] maps a name to a constructor that builds a density from the scene's
//! `[model.<name>]` table. The density is written **in SI units**: $W$ in J/m as a function
//! of the strain deviations $\Delta u_i$ in 1/m, handed the stiffnesses $B_i$ in N m²
//! (through [`Stiffness`]), with its own parameters as the table gives them. The library
//! does the scaling to the solver's units ([`crate::units::Scales`]):
//! $\tilde W(\Delta\tilde u) = W(\Delta\tilde u / R_0)\\,R_0^2/B_\mathrm{ref}$.
//!
//! [`crate::cli::main_with`] installs a registry for the whole command line, so that `run`,
//! `sweep`, `design`, `study` and `check` all resolve scenes naming its densities
//! ([`Registry::install`]). The built-in names `"quadratic"` and `"superquadratic"` are
//! always there and cannot be replaced.
//!
//! **Dispatch.** [`EnergyDensity`] is generic over the number type and so has no trait
//! object. A registered density is stored as an object of [`DynDensity`], whose one method
//! returns the exact third-order jet (value, gradient, Hessian and third derivatives, from
//! hyper-hyper-dual numbers) at the real part of $\Delta u$; [`Custom`] then evaluates the
//! third-order Taylor polynomial of that jet in whatever number type the pipeline uses.
//! Every derivative the pipeline takes of $W$ is of order ≤ 3 (second-order duals in the
//! assembly, hyper-hyper-duals for the exact stiffness), so this is exact, not an
//! approximation. The built-in densities keep their direct, generic path.
//!
//! **Sensitivities.** [`Custom`] gives the exact derivatives of its scaled form in the data
//! a design parameter moves ([`EnergyDensity::stiffness_derivative`],
//! [`EnergyDensity::parameter_derivative`], [`EnergyDensity::scale_derivative`]): a
//! [`Dual`] number in the datum ($b_i$, the density's own SI parameter $c_j$, $R_0$ or
//! $B_\mathrm{ref}$) around hyper-hyper-dual numbers in the scaled strains, carried through
//! $\tilde W = W(\Delta\tilde u/R_0;\ b B_\mathrm{ref}, c)\\,R_0^2/B_\mathrm{ref}$, gives the
//! third-order jet of $\partial\tilde W/\partial q$ ([`DynDensity::derivative_jet`]), then
//! evaluated as a Taylor polynomial like $W$ itself. $R_0$ needs only
//! [`EnergyDensity::density`]; the rest needs the density to opt in with
//! [`EnergyDensity::parameters`] and [`EnergyDensity::parametric_density`] (W with its
//! stiffnesses and parameters as numbers of the generic type; see
//! `examples/custom_cli.rs`).

use super::energy::{EnergyDensity, SolverScale, Stiffness};
use crate::error::{Error, Result};
use crate::units::Scales;
use num_dual::{Dual, DualNum, HyperHyperDual64};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::{Arc, RwLock};

/// The built-in density names (always registered).
pub(crate) const BUILTIN_NAMES: [&str; 2] = ["quadratic", "superquadratic"];

/// Value, gradient, Hessian and third derivatives of a function of the three strains at
/// one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Jet {
    /// $f$.
    pub value: f64,
    /// $\partial_i f$.
    pub gradient: [f64; 3],
    /// $\partial_i\partial_j f$.
    pub hessian: [[f64; 3]; 3],
    /// $\partial_i\partial_j\partial_k f$.
    pub third: [[[f64; 3]; 3]; 3],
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
/// hyper-hyper-dual evaluations (one per $i \le j \le k$).
fn jets(f: impl Fn([HyperHyperDual64; 3]) -> Vec<HyperHyperDual64>, x: [f64; 3]) -> Vec<Jet> {
    jets_of(|h| Some(f(h)), x).unwrap_or_default()
}

/// [`jets`] of functions that may be unavailable (`None` from any evaluation).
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

/// A datum of a registered density's scaled form
/// $\tilde W(\Delta\tilde u; b, R_0, B_\mathrm{ref}, c) =
/// W(\Delta\tilde u/R_0;\ b B_\mathrm{ref}, c)\\,R_0^2/B_\mathrm{ref}$ that a design
/// parameter moves ([`DynDensity::derivative_jet`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Wrt {
    /// The scaled stiffness $b_i = B_i/B_\mathrm{ref}$.
    Stiffness(usize),
    /// The density's own parameter $c_j$ ([`EnergyDensity::parameters`], SI as its table).
    Parameter(usize),
    /// A scale of the solver's units.
    Scale(SolverScale),
}

/// Numbers with a derivative in one datum (outer) and the third-order jet in the strains
/// (inner).
type Nested = Dual<HyperHyperDual64, f64>;

/// The exact $\partial\tilde W/\partial q$ of the datum `wrt` as a function of the scaled
/// strain deviations `x` (the inner hyper-hyper-dual numbers): the datum is the derivative
/// part of a [`Nested`] number carried through the scaling and the density. `None` when the
/// density does not give it ([`EnergyDensity::parametric_density`]) or the index is out of
/// range.
fn scaled_derivative<W: EnergyDensity + ?Sized>(
    w: &W,
    x: [HyperHyperDual64; 3],
    b: [f64; 3],
    (r0, bref): (f64, f64),
    wrt: Wrt,
) -> Option<HyperHyperDual64> {
    let seed = |v: f64, on: bool| {
        Nested::new(
            HyperHyperDual64::from(v),
            HyperHyperDual64::from(if on { 1.0 } else { 0.0 }),
        )
    };
    let r0n = seed(r0, wrt == Wrt::Scale(SolverScale::Length));
    let brefn = seed(bref, wrt == Wrt::Scale(SolverScale::Stiffness));
    let xs = x.map(|h| Nested::from_re(h) / r0n);
    let w = match wrt {
        // R0 enters only through the strains and the prefactor: the plain density serves.
        Wrt::Scale(SolverScale::Length) => w.density(
            xs,
            &Stiffness {
                b: b.map(|b| b * bref),
            },
        ),
        _ => {
            let params = w.parameters();
            if matches!(wrt, Wrt::Stiffness(i) if i >= 3)
                || matches!(wrt, Wrt::Parameter(j) if j >= params.len())
            {
                return None;
            }
            let bn: [Nested; 3] =
                std::array::from_fn(|i| seed(b[i], wrt == Wrt::Stiffness(i)) * brefn);
            let cn: Vec<Nested> = params
                .iter()
                .enumerate()
                .map(|(j, (_, c))| seed(*c, wrt == Wrt::Parameter(j)))
                .collect();
            w.parametric_density(xs, bn, &cn)?
        }
    };
    Some((w * r0n * r0n / brefn).eps)
}

/// The object-safe face of an [`EnergyDensity`]: its jets at a real point. Every
/// `EnergyDensity + 'static` is one (blanket implementation); a user never implements it.
pub(crate) trait DynDensity: Send + Sync {
    /// The jet of $W$ at `du` (SI units, like the density).
    fn jet(&self, du: [f64; 3], k: &Stiffness) -> Jet;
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
    /// The jet in the *scaled* strain deviations, at the scaled point `du`, of
    /// $\partial\tilde W/\partial q$ for the datum `wrt` of the scaled density
    /// $\tilde W = W(\Delta\tilde u/R_0;\ b B_\mathrm{ref}, c)\\,R_0^2/B_\mathrm{ref}$
    /// with the scaled stiffnesses `b` and the scales $(R_0, B_\mathrm{ref})$: exact, a
    /// dual number in $q$ around hyper-hyper-dual numbers in the strains. `None`: not
    /// available (a datum other than $R_0$ needs [`EnergyDensity::parametric_density`]).
    fn derivative_jet(
        &self,
        du: [f64; 3],
        b: [f64; 3],
        scales: (f64, f64),
        wrt: Wrt,
    ) -> Option<Jet>;
    /// The largest relative disagreement between [`EnergyDensity::parametric_density`] at
    /// the density's own stiffnesses and parameters and [`EnergyDensity::density`] (value
    /// and gradient) at the SI point `du`; `None` without a parametric density.
    fn parametric_mismatch(&self, du: [f64; 3], k: &Stiffness) -> Option<f64>;
}

impl<W: EnergyDensity + 'static> DynDensity for W {
    fn jet(&self, du: [f64; 3], k: &Stiffness) -> Jet {
        jets(|x| vec![self.density(x, k)], du)[0]
    }
    fn part_jets(&self, du: [f64; 3], k: &Stiffness) -> Vec<Jet> {
        jets(|x| self.parts(x, k), du)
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
    fn derivative_jet(
        &self,
        du: [f64; 3],
        b: [f64; 3],
        scales: (f64, f64),
        wrt: Wrt,
    ) -> Option<Jet> {
        jets_of(
            |x| Some(vec![scaled_derivative(self, x, b, scales, wrt)?]),
            du,
        )
        .and_then(|v| v.first().copied())
    }
    fn parametric_mismatch(&self, du: [f64; 3], k: &Stiffness) -> Option<f64> {
        crate::check::parametric_gap(self, k, &[du])
    }
}

/// A registered density, built from its scene table, in the solver's units: the
/// [`crate::model::energy::Builtin::Custom`] variant. See the module docs for how it evaluates.
#[derive(Clone)]
pub struct Custom {
    name: String,
    table: toml::Table,
    inner: Arc<dyn DynDensity>,
    /// $R_0$ (m) and $B_\mathrm{ref}$ (N m²); `None` until [`Custom::scaled`].
    scales: Option<(f64, f64)>,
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
    /// The same density in the solver's units of `scales`.
    pub fn scaled(&self, scales: &Scales) -> Custom {
        Custom {
            scales: Some((scales.length, scales.stiffness)),
            ..self.clone()
        }
    }
    fn scales(&self) -> (f64, f64) {
        self.scales.unwrap_or((1.0, 1.0))
    }
    /// Whether the registered density gives [`EnergyDensity::parametric_density`] (the
    /// opt-in to the sensitivities in the fiber keys and its own parameters).
    pub fn parametric(&self) -> bool {
        self.inner.dyn_parametric()
    }
    /// The largest relative disagreement, over the SI points `points` (strain deviations in
    /// 1/m) at the SI stiffnesses `k`, between the registered density's
    /// [`EnergyDensity::parametric_density`] at its own stiffnesses and parameters and its
    /// [`EnergyDensity::density`], in value and gradient; `None` without a parametric
    /// density.
    pub fn parametric_mismatch(&self, points: &[[f64; 3]], k: &Stiffness) -> Option<f64> {
        points.iter().try_fold(0.0f64, |m, p| {
            Some(m.max(self.inner.parametric_mismatch(*p, k)?))
        })
    }
    /// The exact derivative of the scaled density in the datum `wrt`, as the Taylor
    /// polynomial of its jet ([`DynDensity::derivative_jet`]) in the scaled strains.
    fn derivative<D: DualNum<f64> + Copy>(&self, wrt: Wrt, du: [D; 3], k: &Stiffness) -> Option<D> {
        let x = du.map(|d| d.re());
        let h = du.map(|d| d - D::from(d.re()));
        Some(
            self.inner
                .derivative_jet(x, k.b, self.scales(), wrt)?
                .taylor(h),
        )
    }
    /// The SI point, SI stiffness and scaled offsets of a scaled strain deviation.
    fn si<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        k: &Stiffness,
    ) -> ([f64; 3], Stiffness, [D; 3]) {
        let (r0, bref) = self.scales();
        let x = du.map(|d| d.re() / r0);
        let h = du.map(|d| (d - D::from(d.re())) * (1.0 / r0));
        (
            x,
            Stiffness {
                b: k.b.map(|b| b * bref),
            },
            h,
        )
    }
}

impl fmt::Debug for Custom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Custom({:?}, {}, {:?})",
            self.name, self.table, self.scales
        )
    }
}

impl PartialEq for Custom {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.table == other.table && self.scales == other.scales
    }
}

impl EnergyDensity for Custom {
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let (r0, bref) = self.scales();
        let (x, ksi, h) = self.si(du, k);
        self.inner.jet(x, &ksi).taylor(h) * (r0 * r0 / bref)
    }
    fn name(&self) -> String {
        self.inner.dyn_name()
    }
    fn part_names(&self) -> Vec<String> {
        self.inner.dyn_part_names()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        let (r0, bref) = self.scales();
        let (x, ksi, h) = self.si(du, k);
        self.inner
            .part_jets(x, &ksi)
            .iter()
            .map(|j| j.taylor(h) * (r0 * r0 / bref))
            .collect()
    }
    /// $\partial\tilde W/\partial b_i$ of the scaled density (needs the registered
    /// density's [`EnergyDensity::parametric_density`]).
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        self.derivative(Wrt::Stiffness(i), du, k)
    }
    /// $\partial\tilde W/\partial c_j$ in the registered density's own (SI) parameter $c_j$
    /// (needs its [`EnergyDensity::parametric_density`]).
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        self.derivative(Wrt::Parameter(j), du, k)
    }
    /// $\partial\tilde W/\partial R_0$ (any registered density) and
    /// $\partial\tilde W/\partial B_\mathrm{ref}$ (needs its
    /// [`EnergyDensity::parametric_density`]).
    fn scale_derivative<D: DualNum<f64> + Copy>(
        &self,
        s: SolverScale,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        self.derivative(Wrt::Scale(s), du, k)
    }
    fn parameters(&self) -> Vec<(String, f64)> {
        self.inner.dyn_parameters()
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

static INSTALLED: RwLock<Option<Registry>> = RwLock::new(None);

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

    /// Build registered density `name` from its table (in SI units, unscaled until
    /// `Custom::scaled`). Errors name the field: an unknown name lists the registered
    /// ones.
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
            scales: None,
        })
    }

    /// Make this the registry that [`crate::Scene::resolve`] consults, for the whole
    /// process (what [`crate::cli::main_with`] does). Replaces an earlier one.
    pub fn install(self) {
        match INSTALLED.write() {
            Ok(mut g) => *g = Some(self),
            Err(p) => *p.into_inner() = Some(self),
        }
    }

    /// A copy of the installed registry (the built-ins only when none was installed).
    pub fn installed() -> Registry {
        match INSTALLED.read() {
            Ok(g) => g.clone().unwrap_or_default(),
            Err(p) => p.into_inner().clone().unwrap_or_default(),
        }
    }
}

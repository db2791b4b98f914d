//! Sensitivities of the force along the path to the scene's design parameters,
//! $dF/dp$ in N per unit of the key (`[output] sensitivities`, the `path.csv` columns
//! `dforce_d_<key>`).
//!
//! A key $p$ moves the SI data of the scene ([`Inputs`]: $R_0$, $H_0$, $N_f$, $B_i$, the
//! density's own parameters $c_j$); they enter the force as $F = S\\,\tilde F(q)$ with the
//! force scale $S = N_f B_1/R_0^2$ and the data $q$ of the scaled problem: $\tilde H_0 =
//! H_0/R_0$, the level's $\tilde\delta = \delta/R_0$, $b_i = B_i/B_1$, and the scales
//! $R_0$, $B_\mathrm{ref} = B_1$ and parameters $c_j$ at which the density, written in SI
//! units, is evaluated ([`crate::model::scaled::Scaled`]). So
//! $$\frac{dF}{dp} = \frac{dS}{dp}\tilde F + S\sum_j \frac{\partial\tilde F}{\partial q_j}\frac{dq_j}{dp},$$
//! with $dS/dp$ and $dq_j/dp$ from a [`Dual64`] carrying $p$ through the same code that
//! scales the scene ([`Inputs::scaled`], [`section_stiffness`]), and
//! $\partial\tilde F/\partial q_j$ from the implicit differentiation of the KKT system
//! ([`crate::path::parameters`]; with `lock_front = "fitted"` on the fitted problem of a
//! locked level, the fronts among the unknowns). Everything is exact; the prescribed shortening is held
//! in mm, the active θ bounds are frozen (the θ bounds of the scene are constants of these
//! keys).
//!
//! `mesh.fibers` is an integer in a scene; here it is a real parameter ($F$ is
//! proportional to $N_f$).
//!
//! `mesh.braid_angle_deg` moves neither the scales nor these data but the reference
//! geometry itself ([`Datum::BraidAngle`]): θ0 is carried as a dual number through the
//! kinematics, the θ coefficients the ends fix to θ0, and the θ bounds when they are the
//! defaults (θmin = 90° − θ0, θmax = θ0), with the coefficients held on them.
//!
//! Every density is written in SI units and scaled once by the library,
//! $\tilde W(\Delta\tilde u) = W(\Delta\tilde u/R_0;\ b B_\mathrm{ref}, c)\\,R_0^2/B_\mathrm{ref}$,
//! so the scaled problem depends on the scales too: a key's chain ([`Chain::of`]) holds
//! $dR_0/dp$ and $dB_\mathrm{ref}/dp$ ([`Datum::Scale`]) and, for the density's own
//! parameter `model.<name>.<key>` (SI, as its table; `quartic_nm4[j]` of the
//! superquadratic), $dc_j/dp = 1$ ([`Datum::Density`]). For the quadratic density the scale
//! derivatives vanish (it is homogeneous in the units). $R_0$ needs only the density
//! itself (`mesh.radius_mm` works with any registered density); the stiffnesses,
//! $B_\mathrm{ref}$ and the own parameters need $\partial W/\partial B_i$ and
//! $\partial W/\partial c_j$, which a registered density gives through its
//! [`crate::EnergyDensity::parametric_density`] and [`crate::EnergyDensity::parameters`].
//!
//! A held pressure (`loading.pressure_kpa` under displacement control) adds $-\tilde p\tilde V$
//! to the objective: every right-hand side and the matrix are those of this Lagrangian
//! (the volume moves with H0 and θ0 like the energy), and the scaled pressure
//! $\tilde p = p R_0^4/(N_f B_\mathrm{ref})$ is one more datum ([`Datum::Pressure`],
//! [`Chain::with_pressure`]). Levels under a pressure are not fitted, so there the
//! coefficient-bound path is differentiated.
//!
//! Not supported, each refused with an error naming `output.sensitivities`: force,
//! pressure or volume control (the force is the prescribed load there); with a registered density that does not implement
//! [`crate::EnergyDensity::parametric_density`], its parameters and the fiber keys (the
//! error says what to implement).

use crate::error::{Error, Result};
use crate::model::energy::{section_stiffness, SolverScale};
use crate::path::parameters::Datum;
use crate::units::{pressure_scale, Inputs};
use num_dual::Dual64;

/// The keys of `[output] sensitivities`, each with its unit.
pub const SENSITIVITY_KEYS: &[(&str, &str)] = &[
    ("fiber.diameter_mm", "N/mm"),
    ("fiber.young_modulus_gpa", "N/GPa"),
    ("fiber.poisson_ratio", "N"),
    ("fiber.bending_stiffness_nm2", "N/(N m²)"),
    ("fiber.torsional_stiffness_nm2", "N/(N m²)"),
    ("mesh.fibers", "N per fiber"),
    ("mesh.radius_mm", "N/mm"),
    ("mesh.height_mm", "N/mm"),
    ("mesh.braid_angle_deg", "N/degree"),
    ("model.superquadratic.quartic_nm4[0]", "N/(N m⁴)"),
    ("model.superquadratic.quartic_nm4[1]", "N/(N m⁴)"),
    ("model.superquadratic.quartic_nm4[2]", "N/(N m⁴)"),
];

/// The `path.csv` column of key `key`: `dforce_d_<key>` with `.`, `[` and `]` replaced by
/// `_` (the trailing one dropped), e.g. `dforce_d_fiber_diameter_mm`,
/// `dforce_d_model_superquadratic_quartic_nm4_0`.
pub fn column_of(key: &str) -> String {
    let k: String = key
        .chars()
        .map(|c| if matches!(c, '.' | '[' | ']') { '_' } else { c })
        .collect();
    format!("dforce_d_{}", k.trim_end_matches('_'))
}

/// What [`check_keys`] needs to know about a registered density.
pub(crate) struct Registered<'a> {
    /// Its name (`[model] energy`).
    pub name: &'a str,
    /// The names of its own parameters ([`crate::EnergyDensity::parameters`]).
    pub parameters: Vec<String>,
    /// Whether it gives [`crate::EnergyDensity::parametric_density`].
    pub parametric: bool,
}

/// What [`check_keys`] needs to know about the scene.
pub(crate) struct KeyContext<'a> {
    /// The fiber is given by its section (diameter, modulus, Poisson ratio).
    pub section: bool,
    /// The density is the superquadratic one.
    pub superquadratic: bool,
    /// The registered density, if the scene uses one.
    pub custom: Option<Registered<'a>>,
    /// Displacement control (a held pressure allowed).
    pub displacement_control: bool,
}

/// What a registered density must implement to give the sensitivities that need it.
const OPT_IN: &str = "implement EnergyDensity::parameters and EnergyDensity::parametric_density (W with its stiffnesses and parameters as dual numbers) for it";

/// The index of key `key` among the own parameters `parameters` of the registered density `name`
/// (`model.<name>.<parameter>`), if it names one.
pub(crate) fn registered_parameter(key: &str, name: &str, parameters: &[String]) -> Option<usize> {
    let own = key
        .strip_prefix("model.")?
        .strip_prefix(name)?
        .strip_prefix('.')?;
    parameters.iter().position(|p| p == own)
}

fn refuse(reason: String) -> Error {
    Error::field("output.sensitivities", reason)
}

/// Validate `[output] sensitivities`: known keys, once each, and a scene whose force
/// sensitivities this module computes.
pub(crate) fn check_keys(keys: &[String], ctx: &KeyContext) -> Result<()> {
    if keys.is_empty() {
        return Ok(());
    }
    let allowed: Vec<&str> = SENSITIVITY_KEYS.iter().map(|(k, _)| *k).collect();
    for (i, k) in keys.iter().enumerate() {
        if keys[..i].contains(k) {
            return Err(refuse(format!("\"{k}\" is listed twice")));
        }
        if !allowed.contains(&k.as_str()) {
            if let Some(r) = ctx
                .custom
                .as_ref()
                .filter(|r| k.starts_with(&format!("model.{}.", r.name)))
            {
                if registered_parameter(k, r.name, &r.parameters).is_none() {
                    let list: Vec<String> = r
                        .parameters
                        .iter()
                        .map(|p| format!("\"model.{}.{p}\"", r.name))
                        .collect();
                    return Err(refuse(if list.is_empty() {
                        format!(
                            "\"{k}\": the registered density \"{}\" names no parameters; {OPT_IN}",
                            r.name
                        )
                    } else {
                        format!(
                            "\"{k}\" is not a parameter of the registered density \"{}\" (its parameters: {})",
                            r.name,
                            list.join(", ")
                        )
                    }));
                }
                if !r.parametric {
                    return Err(refuse(format!(
                        "\"{k}\": the registered density \"{}\" gives no exact derivative in its parameters; {OPT_IN}",
                        r.name
                    )));
                }
                continue;
            }
            return Err(refuse(format!(
                "unknown key \"{k}\"; allowed: {}{}",
                allowed.join(", "),
                match &ctx.custom {
                    Some(r) => r
                        .parameters
                        .iter()
                        .map(|p| format!(", model.{}.{p}", r.name))
                        .collect::<String>(),
                    None => String::new(),
                }
            )));
        }
        let section_key = matches!(
            k.as_str(),
            "fiber.diameter_mm" | "fiber.young_modulus_gpa" | "fiber.poisson_ratio"
        );
        let direct_key = k.starts_with("fiber.") && !section_key;
        if section_key && !ctx.section {
            return Err(refuse(format!(
                "\"{k}\" needs the fiber given by its section (diameter_mm, young_modulus_gpa, poisson_ratio)"
            )));
        }
        if direct_key && ctx.section {
            return Err(refuse(format!(
                "\"{k}\" needs the fiber given by its stiffnesses (bending_stiffness_nm2, torsional_stiffness_nm2)"
            )));
        }
        if k.starts_with("model.superquadratic.") && !ctx.superquadratic {
            return Err(refuse(format!("\"{k}\" needs energy = \"superquadratic\"")));
        }
        if let Some(r) = &ctx.custom {
            if k.starts_with("fiber.") && !r.parametric {
                return Err(refuse(format!(
                    "\"{k}\" moves the stiffnesses of the registered density \"{}\", which gives no exact derivative in them; {OPT_IN}",
                    r.name
                )));
            }
        }
    }
    if !ctx.displacement_control {
        return Err(refuse(
            "needs loading.control = \"displacement\" (the force is the prescribed load under force, pressure or volume control)".into(),
        ));
    }
    Ok(())
}

/// The SI data of a scene with the key's derivative seeded: [`Inputs`] whose dual parts
/// are $d(\cdot)/dp$ per unit of the key. `section` is (d, E, ν) in SI units when the
/// fiber is given by its section.
pub fn seeded(inputs: &Inputs<f64>, section: Option<[f64; 3]>, key: &str) -> Inputs<Dual64> {
    let c = |v: f64| Dual64::from_re(v);
    let dv = |v: f64, per: f64| Dual64::new(v, per);
    let mut s = Inputs {
        radius: c(inputs.radius),
        height: c(inputs.height),
        fibers: c(inputs.fibers),
        stiffness: inputs.stiffness.map(c),
    };
    let sect = |d: Dual64, e: Dual64, nu: Dual64| section_stiffness(d, e, nu);
    match (key, section) {
        ("fiber.diameter_mm", Some([d, e, nu])) => s.stiffness = sect(dv(d, 1e-3), c(e), c(nu)),
        ("fiber.young_modulus_gpa", Some([d, e, nu])) => {
            s.stiffness = sect(c(d), dv(e, 1e9), c(nu))
        }
        ("fiber.poisson_ratio", Some([d, e, nu])) => s.stiffness = sect(c(d), c(e), dv(nu, 1.0)),
        ("fiber.bending_stiffness_nm2", _) => {
            let [b1, b2, _] = inputs.stiffness;
            s.stiffness[0] = dv(b1, 1.0);
            s.stiffness[1] = dv(b2, 1.0);
        }
        ("fiber.torsional_stiffness_nm2", _) => s.stiffness[2] = dv(inputs.stiffness[2], 1.0),
        ("mesh.fibers", _) => s.fibers = dv(inputs.fibers, 1.0),
        ("mesh.radius_mm", _) => s.radius = dv(inputs.radius, 1e-3),
        ("mesh.height_mm", _) => s.height = dv(inputs.height, 1e-3),
        // A density's own parameter (`quartic_nm4[j]` of the superquadratic too) is a datum
        // of its own ([`Chain::of`]), not a scaled input.
        _ => {}
    }
    s
}

/// The chain from the scaled sensitivities to $dF/dp$ of one key: the data its
/// [`Inputs`] move, with their derivatives, and the derivative of the force scale.
#[derive(Clone, Debug)]
pub struct Chain {
    /// Force scale $S$ (N) and $dS/dp$.
    pub force_scale: (f64, f64),
    /// The moved data with $dq_j/dp$; the displacement's entry is per metre of the
    /// level's shortening ($d\tilde\delta/dp = \delta\\, d(1/R_0)/dp$).
    pub data: Vec<(Datum, f64)>,
}

impl Chain {
    /// The chain of one key from its seeded [`Inputs`]: the scaled data $\tilde H_0$,
    /// $\tilde\delta$, $b_i$ it moves, the scales $R_0$ (`radius`) and
    /// $B_\mathrm{ref} = B_1$ (`stiffness[0]`, as [`crate::run::simulation::scales_of`]) at
    /// which the density (SI units) is evaluated, and, when the key is the density's own
    /// parameter `parameter` (SI, as `[model.<name>]` gives it), that parameter with
    /// $dc_j/dp = 1$.
    pub fn of(seeded: &Inputs<Dual64>, parameter: Option<usize>) -> Chain {
        let d = seeded.scaled();
        let mut data = Vec::new();
        let mut push = |datum, v: f64| {
            if v != 0.0 {
                data.push((datum, v));
            }
        };
        push(Datum::Height, d.height.eps);
        push(Datum::Displacement, seeded.scaled_length(1.0).eps);
        for i in 0..3 {
            push(Datum::Stiffness(i), d.stiffness[i].eps);
        }
        push(Datum::Scale(SolverScale::Length), seeded.radius.eps);
        push(
            Datum::Scale(SolverScale::Stiffness),
            seeded.stiffness[0].eps,
        );
        if let Some(j) = parameter {
            push(Datum::Density(j), 1.0);
        }
        Chain {
            force_scale: (d.force.re, d.force.eps),
            data,
        }
    }

    /// This chain under the held pressure `pressure` (Pa) of a displacement-controlled
    /// scene: the scaled pressure $\tilde p = p R_0^4/(N_f B_\mathrm{ref})$ of the objective
    /// moves with $R_0$, $N_f$ and $B_\mathrm{ref}$ ([`crate::units::pressure_scale`]),
    /// $d\tilde p/dp$ from the seeded [`Inputs`].
    pub fn with_pressure(mut self, seeded: &Inputs<Dual64>, pressure: f64) -> Chain {
        let scaled = Dual64::from_re(pressure)
            / pressure_scale(seeded.fibers, seeded.stiffness[0], seeded.radius);
        if scaled.eps != 0.0 {
            self.data.push((Datum::Pressure, scaled.eps));
        }
        self
    }

    /// The chain of `mesh.braid_angle_deg` with the force scale `force_scale` (N) and the
    /// rates $d\theta_\mathrm{min}/d\theta_0$, $d\theta_\mathrm{max}/d\theta_0$ of the
    /// scene's θ bounds.
    pub fn braid_angle(force_scale: f64, [theta_min_rate, theta_max_rate]: [f64; 2]) -> Chain {
        Chain {
            force_scale: (force_scale, 0.0),
            data: vec![(
                Datum::BraidAngle {
                    theta_min_rate,
                    theta_max_rate,
                },
                std::f64::consts::PI / 180.0,
            )],
        }
    }

    /// The scaled data whose $\partial\tilde F/\partial q$ this chain needs.
    pub fn data(&self) -> Vec<Datum> {
        self.data.iter().map(|(d, _)| *d).collect()
    }

    /// $dF/dp$ (N per unit of the key) at a level of scaled force `force` and shortening
    /// `delta` (m), from $\partial\tilde F/\partial q$ in the order of [`Chain::data`].
    pub fn combine(&self, force: f64, delta: f64, dforce_dq: &[f64]) -> f64 {
        let (s, ds) = self.force_scale;
        let inner: f64 = self
            .data
            .iter()
            .zip(dforce_dq)
            .map(|((d, dq), g)| match d {
                Datum::Displacement => g * dq * delta,
                _ => g * dq,
            })
            .sum();
        ds * force + s * inner
    }
}

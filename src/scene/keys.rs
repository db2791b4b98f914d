//! The vocabulary of `[output] sensitivities`: the keys a scene may name, their units and
//! `path.csv` columns, and the resolve-time check that a key is meaningful for the scene
//! (its density, its control). The derivatives themselves are computed in
//! `crate::run::sensitivities`.

use crate::error::{Error, Result};

/// The keys of `[output] sensitivities`, each with its unit.
pub(crate) const SENSITIVITY_KEYS: &[(&str, &str)] = &[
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

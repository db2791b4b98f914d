//! The vocabulary of `[output] sensitivities`: the keys a scene may name, their units and
//! `path.csv` columns, and the resolve-time check that a key is meaningful for the scene
//! (its density, its control). The derivatives themselves are computed in
//! `crate::run::sensitivities`.

use crate::error::{Error, Result};
use crate::scene::param::Param;

/// What a key of `[output] sensitivities` moves in the scene's data (`crate::run::sensitivities`
/// seeds it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Moves {
    /// `fiber.diameter_mm`: the section's diameter d.
    Diameter,
    /// `fiber.young_modulus_gpa`: the section's Young modulus E.
    YoungModulus,
    /// `fiber.poisson_ratio`: the section's Poisson ratio ν.
    PoissonRatio,
    /// `fiber.bending_stiffness_nm2`: $B_1 = B_2$.
    Bending,
    /// `fiber.torsional_stiffness_nm2`: $B_3$.
    Torsional,
    /// `mesh.fibers`: $N_f$ (a real parameter here).
    Fibers,
    /// `mesh.radius_mm`: $R_0$.
    Radius,
    /// `mesh.height_mm`: $H_0$.
    Height,
    /// `mesh.braid_angle_deg`: θ0, the reference geometry itself.
    BraidAngle,
    /// The density's own parameter $c_j$ (index `j` of
    /// [`crate::EnergyDensity::parameters`]): `model.superquadratic.quartic_nm4[j]`, or
    /// `model.<name>.<parameter>` of a registered density.
    Own(usize),
}

/// The keys of `[output] sensitivities` of the built-in scene data, each with its unit
/// and what it moves.
pub(crate) const SENSITIVITY_KEYS: &[(&str, &str, Moves)] = &[
    ("fiber.diameter_mm", "N/mm", Moves::Diameter),
    ("fiber.young_modulus_gpa", "N/GPa", Moves::YoungModulus),
    ("fiber.poisson_ratio", "N", Moves::PoissonRatio),
    ("fiber.bending_stiffness_nm2", "N/(N m²)", Moves::Bending),
    (
        "fiber.torsional_stiffness_nm2",
        "N/(N m²)",
        Moves::Torsional,
    ),
    ("mesh.fibers", "N per fiber", Moves::Fibers),
    ("mesh.radius_mm", "N/mm", Moves::Radius),
    ("mesh.height_mm", "N/mm", Moves::Height),
    ("mesh.braid_angle_deg", "N/degree", Moves::BraidAngle),
    (
        "model.superquadratic.quartic_nm4[0]",
        "N/(N m⁴)",
        Moves::Own(0),
    ),
    (
        "model.superquadratic.quartic_nm4[1]",
        "N/(N m⁴)",
        Moves::Own(1),
    ),
    (
        "model.superquadratic.quartic_nm4[2]",
        "N/(N m⁴)",
        Moves::Own(2),
    ),
];

/// What `key` moves if it is one of [`SENSITIVITY_KEYS`].
pub(crate) fn builtin_key(key: &Param) -> Option<Moves> {
    SENSITIVITY_KEYS
        .iter()
        .find(|(k, _, _)| *k == key.as_str())
        .map(|(_, _, m)| *m)
}

/// The names of [`SENSITIVITY_KEYS`].
pub(crate) fn builtin_names() -> Vec<&'static str> {
    SENSITIVITY_KEYS.iter().map(|(k, _, _)| *k).collect()
}

/// One key of `[output] sensitivities`, resolved ([`crate::Resolved::sensitivities`]): the
/// key and what it moves in the scene's data.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// The key as the scene names it.
    param: Param,
    /// What it moves.
    pub(crate) moves: Moves,
}

impl Sensitivity {
    /// The key (`mesh.radius_mm`); its `path.csv` column is [`Param::column`].
    pub fn param(&self) -> &Param {
        &self.param
    }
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
pub(crate) fn registered_parameter(
    key: &Param,
    name: &str,
    parameters: &[String],
) -> Option<usize> {
    if key.tables() != ["model", name] {
        return None;
    }
    let own = match key.index() {
        Some(i) => format!("{}[{i}]", key.name()),
        None => key.name().to_string(),
    };
    parameters.iter().position(|p| *p == own)
}

fn refuse(reason: String) -> Error {
    Error::field("output.sensitivities", reason)
}

/// Validate `[output] sensitivities`: known keys, once each, and a scene whose force
/// sensitivities `crate::run::sensitivities` computes; each key parsed once ([`Param`]) and
/// typed by what it moves.
pub(crate) fn check_keys(keys: &[String], ctx: &KeyContext) -> Result<Vec<Sensitivity>> {
    let mut out = Vec::with_capacity(keys.len());
    for (i, k) in keys.iter().enumerate() {
        if keys[..i].contains(k) {
            return Err(refuse(format!("\"{k}\" is listed twice")));
        }
        let param = k.parse::<Param>().map_err(|_| unknown(k, ctx))?;
        let moves = match builtin_key(&param) {
            Some(m) => m,
            None => Moves::Own(own_parameter(k, &param, ctx)?),
        };
        check_scene(k, &param, moves, ctx)?;
        out.push(Sensitivity { param, moves });
    }
    if !out.is_empty() && !ctx.displacement_control {
        return Err(refuse(
            "needs loading.control = \"displacement\" (the force is the prescribed load under force, pressure or volume control)".into(),
        ));
    }
    Ok(out)
}

/// The error of a key that is neither built in nor a registered density's parameter.
fn unknown(k: &str, ctx: &KeyContext) -> Error {
    refuse(format!(
        "unknown key \"{k}\"; allowed: {}{}",
        builtin_names().join(", "),
        match &ctx.custom {
            Some(r) => r
                .parameters
                .iter()
                .map(|p| format!(", model.{}.{p}", r.name))
                .collect::<String>(),
            None => String::new(),
        }
    ))
}

/// The index of the registered density's own parameter that key `k` (`model.<name>.<p>`)
/// names, or the error saying why it names none.
fn own_parameter(k: &str, param: &Param, ctx: &KeyContext) -> Result<usize> {
    let t = param.tables();
    let r = ctx
        .custom
        .as_ref()
        .filter(|r| t.len() >= 2 && t[0] == "model" && t[1] == r.name)
        .ok_or_else(|| unknown(k, ctx))?;
    let j = registered_parameter(param, r.name, &r.parameters).ok_or_else(|| {
        let list: Vec<String> = r
            .parameters
            .iter()
            .map(|p| format!("\"model.{}.{p}\"", r.name))
            .collect();
        refuse(if list.is_empty() {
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
        })
    })?;
    if !r.parametric {
        return Err(refuse(format!(
            "\"{k}\": the registered density \"{}\" gives no exact derivative in its parameters; {OPT_IN}",
            r.name
        )));
    }
    Ok(j)
}

/// Whether the scene gives what key `k` (`param`, moving `moves`) needs: the fiber by its section or
/// by its stiffnesses, the superquadratic density, a registered density's exact derivative
/// in the stiffnesses.
fn check_scene(k: &str, param: &Param, moves: Moves, ctx: &KeyContext) -> Result<()> {
    let section_key = matches!(
        moves,
        Moves::Diameter | Moves::YoungModulus | Moves::PoissonRatio
    );
    let direct_key = matches!(moves, Moves::Bending | Moves::Torsional);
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
    let quartic = param.tables() == ["model", "superquadratic"];
    if quartic && !ctx.superquadratic {
        return Err(refuse(format!("\"{k}\" needs energy = \"superquadratic\"")));
    }
    if let Some(r) = &ctx.custom {
        if (section_key || direct_key) && !r.parametric {
            return Err(refuse(format!(
                "\"{k}\" moves the stiffnesses of the registered density \"{}\", which gives no exact derivative in them; {OPT_IN}",
                r.name
            )));
        }
    }
    Ok(())
}

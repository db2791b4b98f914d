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

use crate::model::energy::{section_stiffness, SolverScale};
use crate::path::parameters::Datum;
use crate::scene::keys::Moves;
use crate::units::{pressure_scale, Inputs};
use num_dual::Dual64;

/// The SI data of a scene with the derivative of the key moving `moves` seeded:
/// [`Inputs`] whose dual parts are $d(\cdot)/dp$ per unit of the key. `section` is
/// (d, E, ν) in SI units when the fiber is given by its section.
pub(crate) fn seeded(
    inputs: &Inputs<f64>,
    section: Option<[f64; 3]>,
    moves: Moves,
) -> Inputs<Dual64> {
    let c = |v: f64| Dual64::from_re(v);
    let dv = |v: f64, per: f64| Dual64::new(v, per);
    let mut s = Inputs {
        radius: c(inputs.radius),
        height: c(inputs.height),
        fibers: c(inputs.fibers),
        stiffness: inputs.stiffness.map(c),
    };
    let sect = |d: Dual64, e: Dual64, nu: Dual64| section_stiffness(d, e, nu);
    match (moves, section) {
        (Moves::Diameter, Some([d, e, nu])) => s.stiffness = sect(dv(d, 1e-3), c(e), c(nu)),
        (Moves::YoungModulus, Some([d, e, nu])) => s.stiffness = sect(c(d), dv(e, 1e9), c(nu)),
        (Moves::PoissonRatio, Some([d, e, nu])) => s.stiffness = sect(c(d), c(e), dv(nu, 1.0)),
        (Moves::Bending, _) => {
            let [b1, b2, _] = inputs.stiffness;
            s.stiffness[0] = dv(b1, 1.0);
            s.stiffness[1] = dv(b2, 1.0);
        }
        (Moves::Torsional, _) => s.stiffness[2] = dv(inputs.stiffness[2], 1.0),
        (Moves::Fibers, _) => s.fibers = dv(inputs.fibers, 1.0),
        (Moves::Radius, _) => s.radius = dv(inputs.radius, 1e-3),
        (Moves::Height, _) => s.height = dv(inputs.height, 1e-3),
        // A density's own parameter (`quartic_nm4[j]` of the superquadratic too) is a datum
        // of its own ([`Chain::of`]), not a scaled input; θ0 moves the geometry
        // ([`Chain::braid_angle`]); a section key without a section is refused at resolve.
        (Moves::Own(_) | Moves::BraidAngle, _)
        | (Moves::Diameter | Moves::YoungModulus | Moves::PoissonRatio, None) => {}
    }
    s
}

/// The chain from the scaled sensitivities to $dF/dp$ of one key: the data its
/// [`Inputs`] move, with their derivatives, and the derivative of the force scale.
#[derive(Clone, Debug)]
pub(crate) struct Chain {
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
    pub(crate) fn of(seeded: &Inputs<Dual64>, parameter: Option<usize>) -> Chain {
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
    pub(crate) fn with_pressure(mut self, seeded: &Inputs<Dual64>, pressure: f64) -> Chain {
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
    pub(crate) fn braid_angle(
        force_scale: f64,
        [theta_min_rate, theta_max_rate]: [f64; 2],
    ) -> Chain {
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
    pub(crate) fn data(&self) -> Vec<Datum> {
        self.data.iter().map(|(d, _)| *d).collect()
    }

    /// $dF/dp$ (N per unit of the key) at a level of scaled force `force` and shortening
    /// `delta` (m), from $\partial\tilde F/\partial q$ in the order of [`Chain::data`].
    pub(crate) fn combine(&self, force: f64, delta: f64, dforce_dq: &[f64]) -> f64 {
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

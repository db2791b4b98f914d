//! A density written in SI units, seen in the solver's units: [`Scaled`].
//!
//! The solver scales lengths by $R_0$ and stiffnesses by $B_\mathrm{ref}$
//! ([`crate::units::Scales`]). A density $W$ is written in SI units
//! ([`crate::model::energy`]); the problem the solver assembles evaluates
//! $$\tilde W(\Delta\tilde u; b) = W\left(\frac{\Delta\tilde u}{R_0};\ b B_\mathrm{ref}\right)\frac{R_0^2}{B_\mathrm{ref}},$$
//! with $\Delta\tilde u = R_0\Delta u$ the scaled strain deviations and $b = B/B_\mathrm{ref}$
//! the scaled stiffnesses. [`Scaled`] holds $W$ and the two scales, built once per
//! simulation; every density of the pipeline goes through it, the built-in ones, one
//! handed to `Simulation::with_density` and one registered by name alike, so that the same
//! $W$ means the same thing on each way in. Per evaluation it costs three multiplications
//! of the strains and one of the result.
//!
//! The derivatives the sensitivities need of $\tilde W$ follow from those of $W$:
//! $\partial\tilde W/\partial b_i = R_0^2\\,\partial W/\partial B_i$,
//! $\partial\tilde W/\partial c_j = (R_0^2/B_\mathrm{ref})\\,\partial W/\partial c_j$,
//! $\partial\tilde W/\partial B_\mathrm{ref} = (R_0^2/B_\mathrm{ref}^2)\left(\sum_i B_i\\,\partial W/\partial B_i - W\right)$,
//! and $\partial\tilde W/\partial R_0$ from a dual number in $R_0$ carried through the
//! expression above (it needs nothing of $W$ but [`EnergyDensity::density`]).

use super::energy::{EnergyDensity, SolverScale, Stiffness};
use crate::units::Scales;
use num_dual::{Dual, DualNum};

/// The density `W` (SI units) in the solver's units of one scene (module docs): the
/// density of the problem the solver assembles.
#[derive(Clone, Debug, PartialEq)]
pub struct Scaled<W> {
    w: W,
    /// $R_0$ (m).
    r0: f64,
    /// $B_\mathrm{ref}$ (N m²).
    bref: f64,
    /// $1/R_0$: the strains' factor.
    inv_r0: f64,
    /// $R_0^2/B_\mathrm{ref}$: the energy's factor.
    factor: f64,
}

impl<W> Scaled<W> {
    /// `w` in the units of `scales` ($R_0$ = `scales.length`, $B_\mathrm{ref}$ =
    /// `scales.stiffness`).
    pub fn new(w: W, scales: &Scales) -> Self {
        Scaled::with_scales(w, scales.length, scales.stiffness)
    }

    /// `w` scaled by the length $R_0$ = `r0` (m) and the stiffness $B_\mathrm{ref}$ =
    /// `bref` (N m²). With both 1 the scaled density is `w` itself (exactly: the
    /// factors are 1).
    pub fn with_scales(w: W, r0: f64, bref: f64) -> Self {
        Scaled {
            w,
            r0,
            bref,
            inv_r0: 1.0 / r0,
            factor: r0 * r0 / bref,
        }
    }

    /// The density in SI units.
    pub fn inner(&self) -> &W {
        &self.w
    }

    /// $(R_0, B_\mathrm{ref})$: the length (m) and stiffness (N m²) scales.
    pub fn scales(&self) -> (f64, f64) {
        (self.r0, self.bref)
    }

    /// The SI point and stiffnesses of a scaled strain deviation and scaled stiffnesses.
    #[inline]
    fn si<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> ([D; 3], Stiffness) {
        (
            du.map(|d| d * self.inv_r0),
            Stiffness {
                b: k.b.map(|b| b * self.bref),
            },
        )
    }
}

impl<W: EnergyDensity> EnergyDensity for Scaled<W> {
    #[inline]
    fn density<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> D {
        let (x, ksi) = self.si(du, k);
        self.w.density(x, &ksi) * self.factor
    }
    fn name(&self) -> String {
        self.w.name()
    }
    fn part_names(&self) -> Vec<String> {
        self.w.part_names()
    }
    fn parts<D: DualNum<f64> + Copy>(&self, du: [D; 3], k: &Stiffness) -> Vec<D> {
        let (x, ksi) = self.si(du, k);
        self.w
            .parts(x, &ksi)
            .into_iter()
            .map(|p| p * self.factor)
            .collect()
    }
    /// $\partial\tilde W/\partial b_i = R_0^2\\,\partial W/\partial B_i$.
    fn stiffness_derivative<D: DualNum<f64> + Copy>(
        &self,
        i: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        let (x, ksi) = self.si(du, k);
        Some(self.w.stiffness_derivative(i, x, &ksi)? * (self.r0 * self.r0))
    }
    /// $\partial\tilde W/\partial c_j = (R_0^2/B_\mathrm{ref})\\,\partial W/\partial c_j$
    /// in the density's own (SI) parameter $c_j$.
    fn parameter_derivative<D: DualNum<f64> + Copy>(
        &self,
        j: usize,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        let (x, ksi) = self.si(du, k);
        Some(self.w.parameter_derivative(j, x, &ksi)? * self.factor)
    }
    /// $\partial\tilde W/\partial R_0$ (from [`EnergyDensity::density`] alone) and
    /// $\partial\tilde W/\partial B_\mathrm{ref}$ (needs $\partial W/\partial B_i$,
    /// [`EnergyDensity::stiffness_derivative`]), at fixed scaled strains and stiffnesses.
    fn scale_derivative<D: DualNum<f64> + Copy>(
        &self,
        s: SolverScale,
        du: [D; 3],
        k: &Stiffness,
    ) -> Option<D> {
        match s {
            SolverScale::Length => {
                let r0 = Dual::<D, f64>::new(D::from(self.r0), D::one());
                let x = du.map(|d| Dual::from_re(d) / r0);
                let ksi = Stiffness {
                    b: k.b.map(|b| b * self.bref),
                };
                Some((self.w.density(x, &ksi) * r0 * r0 / self.bref).eps)
            }
            SolverScale::Stiffness => {
                let (x, ksi) = self.si(du, k);
                let mut moment = D::zero();
                for i in 0..3 {
                    moment += self.w.stiffness_derivative(i, x, &ksi)? * ksi.b[i];
                }
                let w = self.w.density(x, &ksi);
                Some((moment - w) * (self.factor / self.bref))
            }
        }
    }
    /// The SI parameters of the density.
    fn parameters(&self) -> Vec<(String, f64)> {
        self.w.parameters()
    }
    /// [`EnergyDensity::parametric_density`] of $W$ scaled like $W$ itself, with the
    /// scaled stiffnesses `b` and the SI parameters `c`.
    fn parametric_density<D: DualNum<f64> + Copy>(
        &self,
        du: [D; 3],
        b: [D; 3],
        c: &[D],
    ) -> Option<D> {
        let x = du.map(|d| d * self.inv_r0);
        let bsi = b.map(|b| b * self.bref);
        Some(self.w.parametric_density(x, bsi, c)? * self.factor)
    }
}

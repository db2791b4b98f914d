//! Closed forms for a uniform braiding angle: every fiber a circular helix (model notes).
//!
//! With θ uniform, a fiber is a helix of radius $r = R_0\cos\theta/\cos\theta_0$ at angle θ to
//! the parallels, curvature $\cos^2\theta/r$, torsion $\sin\theta\cos\theta/r$, and
//! $h = H_0\sin\theta/\sin\theta_0$. All quantities here are in the caller's units
//! (scaled units if the inputs are scaled).

use crate::model::energy::{EnergyDensity, Stiffness};
use crate::model::geometry::Reference;

/// Energy of the mesh with uniform θ and φ ≡ 0: $\frac{N_f}{\sin\theta_0} H_0 W$ per fiber
/// count, computed from helix curvature and torsion (independent of Eqs. 24–26).
/// `fibers` = 1 in scaled units.
pub fn uniform_energy<W: EnergyDensity>(
    r: &Reference,
    k: &Stiffness,
    w: &W,
    height: f64,
    fibers: f64,
    theta: f64,
) -> f64 {
    let radius = r.r0 * theta.cos() / r.cos0;
    let kappa = theta.cos().powi(2) / radius;
    let tau = theta.sin() * theta.cos() / radius;
    let u0 = r.reference_strains();
    // Darboux frame with d1 = N (outward): u1 = 0, u2 = -κ (normal curvature), u3 = τ.
    let du = [0.0 - u0[0], -kappa - u0[1], tau - u0[2]];
    fibers / r.sin0 * height * w.density(du, k)
}

/// Compressive force of a uniform helix mesh at braiding angle θ (quadratic W):
/// $F = \frac{N_f\cos^2\theta_0}{R_0^2}\left[B_2\tan\theta(\cos\theta - \cos\theta_0) - B_3(\sin\theta - \sin\theta_0)\right]$.
pub fn uniform_force(r: &Reference, b: [f64; 3], fibers: f64, theta: f64) -> f64 {
    fibers * r.cos0 * r.cos0 / (r.r0 * r.r0)
        * (b[1] * theta.tan() * (theta.cos() - r.cos0) - b[2] * (theta.sin() - r.sin0))
}

/// Initial axial stiffness $k_0 = N_f\sin\theta_0 (B_2\sin^2\theta_0 + B_3\cos^2\theta_0)/(R_0^2 H_0)$.
pub fn initial_stiffness(r: &Reference, b: [f64; 3], fibers: f64, height: f64) -> f64 {
    fibers * r.sin0 * (b[1] * r.sin0 * r.sin0 + b[2] * r.cos0 * r.cos0) / (r.r0 * r.r0 * height)
}

//! Kinematics of the envelope surface in terms of the braiding angle θ(v) (paper §2.3).
//!
//! All functions are generic over [`DualNum<f64>`] so that the same code yields values,
//! gradients and Hessians.

use num_dual::DualNum;
use std::ops::{Add, Div, Mul, Sub};

/// Arithmetic of a dual number with the data `T` of a [`Reference`] (`+ − × ÷` giving
/// `Self`): every [`DualNum<f64>`] has it with `T = f64`, and a dual type with itself.
pub trait WithData<T>:
    Add<T, Output = Self>
    + Sub<T, Output = Self>
    + Mul<T, Output = Self>
    + Div<T, Output = Self>
    + Sized
{
}
impl<T, D> WithData<T> for D where
    D: Add<T, Output = D> + Sub<T, Output = D> + Mul<T, Output = D> + Div<T, Output = D>
{
}

/// Reference geometry of the mesh: radius $R_0$ and initial braiding angle $\theta_0$.
///
/// Generic over the number type `T` of its data (`f64` in the solver): the sensitivity to
/// the braid angle (`crate::path::parameters`) evaluates the same kinematics with θ0 a
/// dual number. The methods take inputs of any dual type `D` that combines with `T`
/// (`D: WithData<T>`, which every [`DualNum<f64>`] does with `T = f64`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference<T = f64> {
    /// Initial radius $R_0$ (internally 1: lengths are scaled by $R_0$).
    pub r0: T,
    /// Initial braiding angle $\theta_0 \in (0, \pi/2)$ (rad).
    pub theta0: T,
    /// $\sin\theta_0$, kept with the angle (used at every quadrature point).
    pub sin0: T,
    /// $\cos\theta_0$.
    pub cos0: T,
    /// $\tan\theta_0$.
    pub tan0: T,
}

impl<T: DualNum<f64> + Copy> Reference<T> {
    /// The reference geometry of radius `r0` and initial braiding angle `theta0` (rad),
    /// with its sine, cosine and tangent.
    pub fn new(r0: T, theta0: T) -> Self {
        Reference {
            r0,
            theta0,
            sin0: theta0.sin(),
            cos0: theta0.cos(),
            tan0: theta0.tan(),
        }
    }

    /// Embeddability bound: $|\theta_{,v}| \le 1/(R_0 \tan\theta_0)$ (after Eq. 17).
    pub fn max_theta_v(&self) -> T {
        (self.r0 * self.tan0).recip()
    }

    /// Radius $r = R_0\cos\theta/\cos\theta_0$ (Eq. 16₁).
    pub fn radius<D: DualNum<f64> + Copy + WithData<T>>(&self, theta: D) -> D {
        theta.cos() * (self.r0 / self.cos0)
    }

    /// Argument of the square root in Eq. 16₂: $1 - R_0^2\tan^2\theta_0\\,\theta_{,v}^2$.
    pub fn embed_margin<D: DualNum<f64> + Copy + WithData<T>>(&self, theta_v: D) -> D {
        let a = self.r0 * self.tan0;
        -(theta_v * theta_v * (a * a)) + 1.0
    }

    /// Axial stretch $z_{,v} = \frac{\sin\theta}{\sin\theta_0}\sqrt{1 - R_0^2\tan^2\theta_0\\,\theta_{,v}^2}$
    /// (Eq. 16₂); `None` where the surface is not embeddable (or $z_{,v} \le 0$).
    pub fn z_v<D: DualNum<f64> + Copy + WithData<T>>(&self, theta: D, theta_v: D) -> Option<D> {
        let m = self.embed_margin(theta_v);
        if m.re().is_nan() || m.re() <= 0.0 || theta.re().is_nan() || theta.re() <= 0.0 {
            return None;
        }
        Some(theta.sin() * m.sqrt() / self.sin0)
    }

    /// Volume enclosed per unit reference height, $\pi r^2 z_{,v}$ (the integrand of
    /// $V = \int_0^{H_0}\pi r^2 z_{,v}\,dv$, the volume between the end planes); `None`
    /// where [`Self::z_v`] is.
    pub fn volume_rate<D: DualNum<f64> + Copy + WithData<T>>(
        &self,
        theta: D,
        theta_v: D,
    ) -> Option<D> {
        let zv = self.z_v(theta, theta_v)?;
        Some(self.area(theta) * zv)
    }

    /// Cross-section area $\pi r^2$ at braiding angle θ.
    pub fn area<D: DualNum<f64> + Copy + WithData<T>>(&self, theta: D) -> D {
        let r = self.radius(theta);
        r * r * std::f64::consts::PI
    }
}

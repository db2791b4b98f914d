//! Strains of the fibers as Kirchhoff rods (paper §2.4, Eqs. 19, 24–28).
//!
//! Inputs at a point of the height coordinate $v$: the braiding angle $\theta$, its
//! derivatives $\theta_{,v}$, $\theta_{,vv}$, the misalignment $\varphi$ of the director
//! $d_1$ from the surface normal and $\varphi_{,v}$. Outputs: the strains
//! $u_1, u_2$ (bending) and $u_3$ (twist) of a right-handed fiber.

use crate::model::geometry::{Reference, WithData};
use num_dual::DualNum;

/// The five local inputs of the strains (Eq. 27): $(\theta, \theta_{,v}, \theta_{,vv}, \varphi, \varphi_{,v})$.
#[derive(Clone, Copy, Debug)]
pub struct Local<D> {
    /// Braiding angle $\theta$ (rad).
    pub theta: D,
    /// $\theta_{,v}$, the derivative along the reference height $v$.
    pub theta_v: D,
    /// $\theta_{,vv}$.
    pub theta_vv: D,
    /// Misalignment $\varphi$ of the director $d_1$ from the surface normal (rad).
    pub phi: D,
    /// $\varphi_{,v}$.
    pub phi_v: D,
}

impl<T: DualNum<f64> + Copy> Reference<T> {
    /// Darboux-frame strains $(y_1, y_2, y_3)$ (Eqs. 20, 24, 25, 26, with the misprint of
    /// Eq. 26's first line corrected); `None` outside the embeddable set.
    ///
    /// $y_1 = 2\sin\theta_0\\,\theta_{,v}$,
    /// $y_2 = -\frac{\cos\theta_0\sin\theta_0}{R_0}\frac{z_{,v}}{\tan\theta} - R_0\tan\theta_0\sin^2\theta\frac{\theta_{,vv}}{z_{,v}}$,
    /// $y_3 = \frac{\cos\theta_0\sin\theta_0}{R_0} z_{,v} - \frac{R_0\tan\theta_0}{2}\sin 2\theta\frac{\theta_{,vv}}{z_{,v}}$.
    pub fn darboux_strains<D: DualNum<f64> + Copy + WithData<T>>(
        &self,
        theta: D,
        theta_v: D,
        theta_vv: D,
    ) -> Option<[D; 3]> {
        let zv = self.z_v(theta, theta_v)?;
        Some(self.darboux_strains_at(theta, theta_v, theta_vv, zv))
    }

    /// [`Reference::darboux_strains`] with $z_{,v}$ already evaluated (the assembly needs
    /// $z_{,v}$ for the height as well).
    pub fn darboux_strains_at<D: DualNum<f64> + Copy + WithData<T>>(
        &self,
        theta: D,
        theta_v: D,
        theta_vv: D,
        zv: D,
    ) -> [D; 3] {
        let (s, c) = theta.sin_cos();
        let k = self.cos0 * self.sin0 / self.r0;
        let a = self.r0 * self.tan0;
        let q = theta_vv / zv;
        let y1 = theta_v * (self.sin0 * 2.0);
        let y2 = -(zv * c / s) * k - s * s * q * a;
        let y3 = zv * k - s * c * q * a;
        [y1, y2, y3]
    }

    /// Rod strains $(u_1, u_2, u_3)$ of Eq. 19:
    /// $u_1 = \cos\varphi\\,y_1 + \sin\varphi\\,y_2$, $u_2 = \cos\varphi\\,y_2 - \sin\varphi\\,y_1$,
    /// $u_3 = y_3 + \sin\theta_0\\,\varphi_{,v}$.
    pub fn strains<D: DualNum<f64> + Copy + WithData<T>>(&self, x: &Local<D>) -> Option<[D; 3]> {
        let y = self.darboux_strains(x.theta, x.theta_v, x.theta_vv)?;
        Some(self.rotate_strains(y, x.phi, x.phi_v))
    }

    /// The rotation of Eq. 19 from Darboux-frame strains `y` to rod strains, by the
    /// misalignment φ (split from [`Reference::strains`] so that the assembly can
    /// differentiate `y` in the three θ inputs only).
    pub fn rotate_strains<D: DualNum<f64> + Copy + WithData<T>>(
        &self,
        y: [D; 3],
        phi: D,
        phi_v: D,
    ) -> [D; 3] {
        let [y1, y2, y3] = y;
        let (sp, cp) = phi.sin_cos();
        [cp * y1 + sp * y2, cp * y2 - sp * y1, y3 + phi_v * self.sin0]
    }

    /// Strains when $\varphi \equiv 0$ (Darboux hypothesis): $u = y$.
    pub fn strains_darboux<D: DualNum<f64> + Copy + WithData<T>>(
        &self,
        theta: D,
        theta_v: D,
        theta_vv: D,
    ) -> Option<[D; 3]> {
        self.darboux_strains(theta, theta_v, theta_vv)
    }

    /// Intrinsic strains of the stress-free helix (Eq. 28):
    /// $u_{10} = 0$, $u_{20} = -\cos^2\theta_0/R_0$, $u_{30} = \cos\theta_0\sin\theta_0/R_0$.
    pub fn reference_strains(&self) -> [T; 3] {
        [
            T::from(0.0),
            -self.cos0 * self.cos0 / self.r0,
            self.cos0 * self.sin0 / self.r0,
        ]
    }
}

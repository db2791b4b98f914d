//! The bordered KKT system of one equality constraint, with its dense fallback.
//!
//! On the unknowns not held by a bound, with $K$ the Hessian of the Lagrangian and $a$ the
//! constraint gradient,
//! $$\begin{bmatrix}K & a\\\\ a^\top & 0\end{bmatrix}\begin{bmatrix}u\\\\ \mu\end{bmatrix}
//! = \begin{bmatrix}b\\\\ s\end{bmatrix}.$$
//! Where $K$ is regular it is solved with two banded LDLᵀ solves ([`BandedKkt`]):
//! $y = K^{-1}a$, $\mu = (a^\top K^{-1}b - s)/(a^\top y)$, $u = K^{-1}b - \mu y$; the
//! scalar $a^\top K^{-1}a$ is the compliance along the constraint (its inverse the
//! constrained stiffness). Where $K$ itself is singular but the bordered matrix is not
//! (with φ free the stiffness changes sign and $a^\top K^{-1}a$ passes through ±∞),
//! [`Bordered`] factors the whole bordered matrix densely with partial pivoting.

use crate::solver::linalg::{dot, Ldlt, SymBanded};
use nalgebra::{DMatrix, DVector, Dyn, LU};

/// A banded LDLᵀ factorization of $K$ with $y = K^{-1}a$ and $a^\top y$.
#[derive(Clone, Debug)]
pub struct BandedKkt {
    factor: Ldlt,
    a: Vec<f64>,
    y: Vec<f64>,
    aty: f64,
}

impl BandedKkt {
    /// Factor $K$ and solve for $y = K^{-1}a$; `None` if $K$ is singular or $y$ is not finite.
    pub fn new(k: &SymBanded, a: Vec<f64>) -> Option<Self> {
        let factor = k.ldlt()?;
        let y = factor.solve(&a);
        if !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        let aty = dot(&a, &y);
        Some(BandedKkt { factor, a, y, aty })
    }
    /// $a^\top K^{-1} a$ (the compliance along the constraint).
    pub fn compliance(&self) -> f64 {
        self.aty
    }
    /// $K^{-1}a$.
    pub fn constraint_direction(&self) -> &[f64] {
        &self.y
    }
    /// Number of negative eigenvalues of $K$.
    pub fn negative_eigenvalues(&self) -> usize {
        self.factor.negative
    }
    /// $K^{-1} b$.
    pub fn solve_hessian(&self, b: &[f64]) -> Vec<f64> {
        self.factor.solve(b)
    }
    /// $(u, \mu)$ of the bordered system for the right-hand side $(b, s)$; `None` if
    /// $a^\top K^{-1}a$ vanishes or the result is not finite.
    pub fn solve(&self, b: &[f64], s: f64) -> Option<(Vec<f64>, f64)> {
        if !(self.aty != 0.0 && self.aty.is_finite()) {
            return None;
        }
        let kb = self.factor.solve(b);
        let mu = (dot(&self.a, &kb) - s) / self.aty;
        let u: Vec<f64> = kb.iter().zip(&self.y).map(|(kb, y)| kb - mu * y).collect();
        (mu.is_finite() && u.iter().all(|v| v.is_finite())).then_some((u, mu))
    }
}

/// Solver of the bordered system: banded where $K$ is regular, dense LU otherwise.
#[derive(Clone, Debug)]
pub enum Bordered {
    /// Two banded LDLᵀ solves (see [`BandedKkt`]).
    Banded(BandedKkt),
    /// Dense LU with partial pivoting of the whole bordered matrix, used when $K$ is
    /// singular while the bordered system is not.
    Dense(LU<f64, Dyn, Dyn>),
}

impl Bordered {
    /// Banded if $K$ is regular and $a^\top K^{-1}a$ is finite and nonzero, else dense;
    /// `None` if the bordered matrix is singular too.
    pub fn new(k: &SymBanded, a: Vec<f64>) -> Option<Self> {
        if let Some(b) = BandedKkt::new(k, a.clone()) {
            if b.aty != 0.0 && b.aty.is_finite() {
                return Some(Bordered::Banded(b));
            }
        }
        Self::dense(k, &a)
    }

    /// The dense factorization of the bordered matrix; `None` if it is singular.
    pub fn dense(k: &SymBanded, a: &[f64]) -> Option<Self> {
        let m = a.len();
        let mut d = DMatrix::<f64>::zeros(m + 1, m + 1);
        for i in 0..m {
            for j in 0..m {
                d[(i, j)] = k.get(i, j);
            }
            d[(i, m)] = a[i];
            d[(m, i)] = a[i];
        }
        let lu = d.lu();
        lu.is_invertible().then_some(Bordered::Dense(lu))
    }

    /// $(u, \mu)$ for the right-hand side $(b, s)$; `None` if the result is not finite.
    pub fn solve(&self, b: &[f64], s: f64) -> Option<(Vec<f64>, f64)> {
        match self {
            Bordered::Banded(k) => k.solve(b, s),
            Bordered::Dense(lu) => {
                let m = b.len();
                let mut r = DVector::<f64>::zeros(m + 1);
                for (ri, bi) in r.iter_mut().zip(b) {
                    *ri = *bi;
                }
                r[m] = s;
                let sol = lu.solve(&r)?;
                let u: Vec<f64> = sol.rows(0, m).iter().copied().collect();
                let mu = sol[m];
                (mu.is_finite() && u.iter().all(|v| v.is_finite())).then_some((u, mu))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tridiagonal(d: &[f64], off: f64) -> SymBanded {
        let mut k = SymBanded::zeros(d.len(), 1);
        for (i, di) in d.iter().enumerate() {
            k.add(i, i, *di);
            if i > 0 {
                k.add(i, i - 1, off);
            }
        }
        k
    }

    #[test]
    fn bordered_banded_and_dense_agree() {
        let k = tridiagonal(&[4.0, -3.0, 5.0, 6.0], 1.0);
        let a = vec![1.0, 2.0, -1.0, 0.5];
        let b = [0.3, -1.0, 2.0, 0.7];
        let banded = Bordered::new(&k, a.clone()).unwrap();
        assert!(matches!(banded, Bordered::Banded(_)));
        let dense = Bordered::dense(&k, &a).unwrap();
        let (u1, m1) = banded.solve(&b, -1.5).unwrap();
        let (u2, m2) = dense.solve(&b, -1.5).unwrap();
        assert!((m1 - m2).abs() < 1e-12);
        for (x, y) in u1.iter().zip(&u2) {
            assert!((x - y).abs() < 1e-12);
        }
        // residuals of K u + μ a = b and aᵀu = s
        let ku = k.matvec(&u1);
        for i in 0..4 {
            assert!((ku[i] + m1 * a[i] - b[i]).abs() < 1e-12);
        }
        assert!((dot(&a, &u1) + 1.5).abs() < 1e-12);
        // the compliance aᵀK⁻¹a is the inverse of −μ for (b, s) = (0, −1)
        let Bordered::Banded(bk) = &banded else {
            unreachable!()
        };
        let (_, mu) = bk.solve(&[0.0; 4], -1.0).unwrap();
        assert!((mu * bk.compliance() - 1.0).abs() < 1e-12);
        assert_eq!(bk.negative_eigenvalues(), 1);
    }

    #[test]
    fn bordered_handles_singular_hessian() {
        // K singular, bordered system regular: falls back to the dense LU.
        let k = tridiagonal(&[1.0, 0.0, 2.0], 0.0);
        let a = vec![0.0, 1.0, 0.0];
        assert!(BandedKkt::new(&k, a.clone()).is_none());
        let sys = Bordered::new(&k, a).unwrap();
        assert!(matches!(sys, Bordered::Dense(_)));
        let (u, mu) = sys.solve(&[1.0, 2.0, 3.0], 4.0).unwrap();
        assert!((u[0] - 1.0).abs() < 1e-14 && (u[1] - 4.0).abs() < 1e-14);
        assert!((u[2] - 1.5).abs() < 1e-14 && (mu - 2.0).abs() < 1e-14);
    }

    #[test]
    fn singular_bordered_system_is_none() {
        let k = tridiagonal(&[1.0, 0.0, 2.0], 0.0);
        assert!(Bordered::new(&k, vec![1.0, 0.0, 0.0]).is_none());
    }
}

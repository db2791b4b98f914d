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

use crate::linalg::{dot, Ldlt, SymBanded};
use nalgebra::{DMatrix, DVector, Dyn, LU};

/// A banded LDLᵀ factorization of $K$ with $y = K^{-1}a$ and $a^\top y$.
#[derive(Clone, Debug)]
pub(crate) struct BandedKkt {
    factor: Ldlt,
    a: Vec<f64>,
    y: Vec<f64>,
    aty: f64,
}

impl BandedKkt {
    /// Factor $K$ and solve for $y = K^{-1}a$; `None` if $K$ is singular or $y$ is not finite.
    pub(crate) fn new(k: &SymBanded, a: Vec<f64>) -> Option<Self> {
        let factor = k.ldlt()?;
        let y = factor.solve(&a);
        if !y.iter().all(|v| v.is_finite()) {
            return None;
        }
        let aty = dot(&a, &y);
        Some(BandedKkt { factor, a, y, aty })
    }
    /// $a^\top K^{-1} a$ (the compliance along the constraint).
    pub(crate) fn compliance(&self) -> f64 {
        self.aty
    }
    /// $K^{-1}a$.
    #[cfg(test)]
    pub(crate) fn constraint_direction(&self) -> &[f64] {
        &self.y
    }
    /// Number of negative eigenvalues of $K$.
    pub(crate) fn negative_eigenvalues(&self) -> usize {
        self.factor.negative
    }
    /// $K^{-1} b$.
    #[cfg(test)]
    pub(crate) fn solve_hessian(&self, b: &[f64]) -> Vec<f64> {
        self.factor.solve(b)
    }
    /// $(u, \mu)$ of the bordered system for the right-hand side $(b, s)$; `None` if
    /// $a^\top K^{-1}a$ vanishes or the result is not finite.
    pub(crate) fn solve(&self, b: &[f64], s: f64) -> Option<(Vec<f64>, f64)> {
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
pub(crate) enum Bordered {
    /// Two banded LDLᵀ solves (see [`BandedKkt`]).
    Banded(BandedKkt),
    /// Dense LU with partial pivoting of the whole bordered matrix, used when $K$ is
    /// singular while the bordered system is not.
    Dense(LU<f64, Dyn, Dyn>),
}

impl Bordered {
    /// Banded if $K$ is regular and $a^\top K^{-1}a$ is finite and nonzero, else dense;
    /// `None` if the bordered matrix is singular too.
    pub(crate) fn new(k: &SymBanded, a: Vec<f64>) -> Option<Self> {
        if let Some(b) = BandedKkt::new(k, a.clone()) {
            if b.aty != 0.0 && b.aty.is_finite() {
                return Some(Bordered::Banded(b));
            }
        }
        Self::dense(k, &a)
    }

    /// The dense factorization of the bordered matrix; `None` if it is singular.
    pub(crate) fn dense(k: &SymBanded, a: &[f64]) -> Option<Self> {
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
    pub(crate) fn solve(&self, b: &[f64], s: f64) -> Option<(Vec<f64>, f64)> {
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

/// The bordered system of several constraints,
/// $\begin{bmatrix}K & A\\\\ A^\top & 0\end{bmatrix}\begin{bmatrix}u\\\\ \mu\end{bmatrix}
/// = \begin{bmatrix}b\\\\ s\end{bmatrix}$ with the columns $a_j$ of $A$, by a banded LDLᵀ
/// of $K$: $Y = K^{-1}A$, the compliance matrix $S = A^\top Y$ (dense, $m \times m$),
/// $\mu = S^{-1}(A^\top K^{-1}b - s)$, $u = K^{-1}b - Y\mu$. For one constraint this is
/// [`BandedKkt`].
#[derive(Clone, Debug)]
pub(crate) struct MultiKkt {
    factor: Ldlt,
    a: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    s: DMatrix<f64>,
}

impl MultiKkt {
    /// Factor $K$ and solve for $Y = K^{-1}A$; `None` if $K$ is singular or $Y$ is not
    /// finite.
    pub(crate) fn new(k: &SymBanded, a: Vec<Vec<f64>>) -> Option<Self> {
        let factor = k.ldlt()?;
        let y: Vec<Vec<f64>> = a.iter().map(|aj| factor.solve(aj)).collect();
        if !y.iter().flatten().all(|v| v.is_finite()) {
            return None;
        }
        let m = a.len();
        let s = DMatrix::from_fn(m, m, |i, j| dot(&a[i], &y[j]));
        Some(MultiKkt { factor, a, y, s })
    }
    /// $S = A^\top K^{-1} A$ (the compliance along the constraints).
    pub(crate) fn compliance(&self) -> &DMatrix<f64> {
        &self.s
    }
    /// Number of negative eigenvalues of $K$.
    pub(crate) fn negative_eigenvalues(&self) -> usize {
        self.factor.negative
    }
    /// Number of negative eigenvalues of the Hessian on the tangent space $A^\top u = 0$,
    /// $n_-(K) - n_-(S)$ (Haynsworth: the bordered matrix has the inertia of $K$ plus
    /// that of $-S$, and also that of the restricted Hessian plus $m$ of each sign);
    /// `None` if $S$ is singular or not finite.
    pub(crate) fn tangent_negative_eigenvalues(&self) -> Option<usize> {
        if !self.s.iter().all(|v| v.is_finite()) {
            return None;
        }
        let eig = nalgebra::SymmetricEigen::new(self.s.clone()).eigenvalues;
        let scale = eig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if eig.iter().any(|v| v.abs() <= 1e-14 * scale) || scale == 0.0 {
            return None;
        }
        let neg = eig.iter().filter(|&&v| v < 0.0).count();
        self.factor.negative.checked_sub(neg)
    }
    /// $(u, \mu)$ of the bordered system for the right-hand side $(b, s)$; `None` if $S$
    /// is singular or the result is not finite.
    pub(crate) fn solve(&self, b: &[f64], s: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let kb = self.factor.solve(b);
        let m = self.a.len();
        let r = DVector::from_fn(m, |i, _| dot(&self.a[i], &kb) - s[i]);
        let mu = self.s.clone().lu().solve(&r)?;
        let mut u = kb;
        for (yj, mj) in self.y.iter().zip(mu.iter()) {
            for (ui, yi) in u.iter_mut().zip(yj) {
                *ui -= mj * yi;
            }
        }
        let mu: Vec<f64> = mu.iter().copied().collect();
        (mu.iter().all(|v| v.is_finite()) && u.iter().all(|v| v.is_finite())).then_some((u, mu))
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

    #[test]
    fn multi_kkt_solves_the_bordered_system_and_counts_the_tangent_inertia() {
        let k = tridiagonal(&[4.0, -3.0, 5.0, 6.0], 1.0);
        let a = vec![vec![1.0, 2.0, -1.0, 0.5], vec![0.0, 1.0, 1.0, -2.0]];
        let sys = MultiKkt::new(&k, a.clone()).unwrap();
        let b = [0.3, -1.0, 2.0, 0.7];
        let (u, mu) = sys.solve(&b, &[-1.5, 0.25]).unwrap();
        let ku = k.matvec(&u);
        for i in 0..4 {
            let r = ku[i] + mu[0] * a[0][i] + mu[1] * a[1][i] - b[i];
            assert!(r.abs() < 1e-12, "{r}");
        }
        assert!((dot(&a[0], &u) + 1.5).abs() < 1e-12);
        assert!((dot(&a[1], &u) - 0.25).abs() < 1e-12);
        // one constraint: the same as BandedKkt
        let one = MultiKkt::new(&k, vec![a[0].clone()]).unwrap();
        let (u1, m1) = one.solve(&b, &[-1.5]).unwrap();
        let (u2, m2) = BandedKkt::new(&k, a[0].clone())
            .unwrap()
            .solve(&b, -1.5)
            .unwrap();
        assert!((m1[0] - m2).abs() < 1e-12);
        for (x, y) in u1.iter().zip(&u2) {
            assert!((x - y).abs() < 1e-12);
        }
        // the tangent inertia against the dense eigenvalues of the projected Hessian
        let n = sys.tangent_negative_eigenvalues().unwrap();
        let amat = DMatrix::from_fn(4, 2, |i, j| a[j][i]);
        let q = amat.qr().q(); // 4×2 orthonormal basis of range(A)
        let p = DMatrix::<f64>::identity(4, 4) - &q * q.transpose();
        let kd = DMatrix::from_fn(4, 4, |i, j| k.get(i, j));
        let eig = nalgebra::SymmetricEigen::new(&p * kd * &p).eigenvalues;
        let dense = eig.iter().filter(|&&l| l < -1e-10).count();
        assert_eq!(n, dense);
    }

    /// The banded pieces: $y = K^{-1}a$, $K^{-1}b$ and the inertia of $K$, by their
    /// residuals; and, with several constraints, the inertia of $K$ and of the tangent
    /// Hessian when both have negative eigenvalues.
    #[test]
    fn banded_pieces_and_the_inertia_with_two_negative_eigenvalues() {
        let k = tridiagonal(&[4.0, -3.0, -5.0, 6.0], 1.0);
        let negatives = |m: DMatrix<f64>| {
            m.symmetric_eigenvalues()
                .iter()
                .filter(|&&l| l < 0.0)
                .count()
        };
        assert_eq!(negatives(DMatrix::from_fn(4, 4, |i, j| k.get(i, j))), 2);
        let a = vec![1.0, 2.0, -1.0, 0.5];
        let bk = BandedKkt::new(&k, a.clone()).unwrap();
        let ky = k.matvec(bk.constraint_direction());
        let b = [0.3, -1.0, 2.0, 0.7];
        let kx = k.matvec(&bk.solve_hessian(&b));
        for i in 0..4 {
            assert!((ky[i] - a[i]).abs() < 1e-12, "K y = a, row {i}");
            assert!((kx[i] - b[i]).abs() < 1e-12, "K x = b, row {i}");
        }
        assert_eq!(bk.negative_eigenvalues(), 2);
        // one constraint along the first unknown: the tangent Hessian is K without its
        // first row and column
        let e0 = vec![1.0, 0.0, 0.0, 0.0];
        let multi = MultiKkt::new(&k, vec![e0.clone(), a]).unwrap();
        assert_eq!(multi.negative_eigenvalues(), 2);
        let one = MultiKkt::new(&k, vec![e0]).unwrap();
        let want = negatives(DMatrix::from_fn(3, 3, |i, j| k.get(i + 1, j + 1)));
        assert!(want > 0);
        assert_eq!(one.tangent_negative_eigenvalues(), Some(want));
    }

    /// A solution that overflows is refused even when the multiplier is finite:
    /// $K = \mathrm{diag}(1, 10^{-10})$, $a = (1, 10^{-5})$ give $y = (1, 10^{5})$,
    /// $a^\top y = 2$, and $b = (10^{308}, 0)$ gives $\mu = 5\cdot10^{307}$ and
    /// $u_2 = -\mu y_2 = -5\cdot10^{312}$.
    #[test]
    fn an_overflowing_solution_is_none() {
        let mut k = SymBanded::zeros(2, 1);
        k.add(0, 0, 1.0);
        k.add(1, 1, 1e-10);
        let a = vec![1.0, 1e-5];
        let b = [1e308, 0.0];
        let banded = BandedKkt::new(&k, a.clone()).unwrap();
        assert!((banded.compliance() - 2.0).abs() < 1e-15);
        assert!(banded.solve(&b, 0.0).is_none());
        assert!(Bordered::Banded(banded).solve(&b, 0.0).is_none());
        // the same for the dense LU (its u₂ overflows too)
        assert!(Bordered::dense(&k, &a).unwrap().solve(&b, 0.0).is_none());
        // the same with the several-constraint solver
        let multi = MultiKkt::new(&k, vec![a.clone()]).unwrap();
        assert!(multi.solve(&b, &[0.0]).is_none());
        // and a finite solution is returned
        assert!(multi.solve(&[2.0, 0.0], &[0.0]).is_some());
        assert!(Bordered::dense(&k, &a)
            .unwrap()
            .solve(&[2.0, 0.0], 0.0)
            .is_some());
    }

    /// The tangent inertia is unknown (`None`) where the compliance matrix $S = A^\top
    /// K^{-1} A$ is singular, or nearly so relative to its largest eigenvalue: two equal
    /// constraints, and two within $10^{-7}$ of each other with $K = I/100$ ($S$ has the
    /// eigenvalues ≈ 200 and ≈ $5\cdot10^{-13}$, below $10^{-14}$ of 200); two independent
    /// ones give a count.
    #[test]
    fn tangent_inertia_of_a_singular_compliance_is_unknown() {
        let mut k = SymBanded::zeros(4, 1);
        k.add_diagonal(0.01);
        let a0 = vec![1.0, 0.0, 0.0, 0.0];
        let same = MultiKkt::new(&k, vec![a0.clone(), a0.clone()]).unwrap();
        assert_eq!(same.tangent_negative_eigenvalues(), None);
        let near = MultiKkt::new(&k, vec![a0.clone(), vec![1.0, 1e-7, 0.0, 0.0]]).unwrap();
        assert_eq!(near.tangent_negative_eigenvalues(), None);
        let apart = MultiKkt::new(&k, vec![a0, vec![1.0, 1e-3, 0.0, 0.0]]).unwrap();
        assert_eq!(apart.tangent_negative_eigenvalues(), Some(0));
    }
}

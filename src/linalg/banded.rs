//! Symmetric banded matrices and their LDLᵀ factorization.
//!
//! The Hessians of braidmesh are banded (a B-spline coefficient couples only to its three
//! neighbours per field); periodic ends couple the two ends and are stored with the full
//! bandwidth n − 1, which is the dense case of the same code. Factorization costs
//! O(n b²), a solve O(n b).

/// A symmetric matrix storing its lower band: entry (i, j), i ≥ j, i − j ≤ `bw`.
#[derive(Clone, Debug, PartialEq)]
pub struct SymBanded {
    n: usize,
    bw: usize,
    data: Vec<f64>,
}

impl SymBanded {
    /// Zero matrix of size `n` with half-bandwidth `bw` (clipped to n − 1).
    pub fn zeros(n: usize, bw: usize) -> Self {
        let bw = bw.min(n.saturating_sub(1));
        SymBanded {
            n,
            bw,
            data: vec![0.0; n * (bw + 1)],
        }
    }
    /// Size n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.bw
    }
    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        i * (self.bw + 1) + (i - j)
    }
    /// Entry (i, j) (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i - j > self.bw {
            0.0
        } else {
            self.data[self.idx(i, j)]
        }
    }
    /// Add `v` to entries (i, j) and (j, i). Panics outside the band.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        assert!(i - j <= self.bw, "entry outside the band");
        let k = self.idx(i, j);
        self.data[k] += v;
    }
    /// Add `s` to the diagonal.
    pub fn add_diagonal(&mut self, s: f64) {
        for i in 0..self.n {
            let k = self.idx(i, i);
            self.data[k] += s;
        }
    }
    /// self += s · other (same size and bandwidth).
    pub fn add_scaled(&mut self, s: f64, other: &SymBanded) {
        assert!(self.n == other.n && self.bw == other.bw, "shape mismatch");
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a += s * b;
        }
    }
    /// Largest absolute row sum (a bound on the spectral radius).
    pub fn norm_inf(&self) -> f64 {
        let mut rows = vec![0.0; self.n];
        for i in 0..self.n {
            for j in i.saturating_sub(self.bw)..=i {
                let a = self.data[self.idx(i, j)].abs();
                rows[i] += a;
                if i != j {
                    rows[j] += a;
                }
            }
        }
        rows.into_iter().fold(0.0, f64::max)
    }
    /// y = A x.
    pub fn matvec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for i in 0..self.n {
            let base = i * (self.bw + 1);
            for j in i.saturating_sub(self.bw)..=i {
                let a = self.data[base + i - j];
                y[i] += a * x[j];
                if i != j {
                    y[j] += a * x[i];
                }
            }
        }
        y
    }
    /// The principal submatrix on the sorted index set `keep`.
    pub fn restrict(&self, keep: &[usize]) -> SymBanded {
        let m = keep.len();
        let mut out = SymBanded::zeros(m, self.bw);
        for a in 0..m {
            for b in a.saturating_sub(out.bw)..=a {
                let (i, j) = (keep[a], keep[b]);
                if i - j <= self.bw {
                    let k = out.idx(a, b);
                    out.data[k] = self.data[self.idx(i, j)];
                }
            }
        }
        out
    }
    /// Dense copy (for tests and small problems).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        (0..self.n)
            .map(|i| (0..self.n).map(|j| self.get(i, j)).collect())
            .collect()
    }

    /// LDLᵀ factorization without pivoting. Returns `None` if a pivot vanishes.
    /// The number of negative pivots is the number of negative eigenvalues (Sylvester).
    pub fn ldlt(&self) -> Option<Ldlt> {
        let (n, bw) = (self.n, self.bw);
        let w = bw + 1;
        let mut l = self.data.clone(); // row i: L(i, j) at offset i - j; diagonal holds D
        let scale = self.norm_inf().max(f64::MIN_POSITIVE);
        let mut tmp = vec![0.0; w];
        for j in 0..n {
            let j0 = j.saturating_sub(bw);
            // tmp[k - j0] = L(j,k) d_k
            let mut d = l[j * w];
            for k in j0..j {
                let ljk = l[j * w + (j - k)];
                let t = ljk * l[k * w];
                tmp[k - j0] = t;
                d -= ljk * t;
            }
            if d.is_nan() || d.abs() <= 1e-14 * scale || !d.is_finite() {
                return None;
            }
            l[j * w] = d;
            for i in j + 1..(j + w).min(n) {
                let i0 = i.saturating_sub(bw).max(j0);
                let mut s = l[i * w + (i - j)];
                for k in i0..j {
                    s -= l[i * w + (i - k)] * tmp[k - j0];
                }
                l[i * w + (i - j)] = s / d;
            }
        }
        let negative = (0..n).filter(|&i| l[i * w] < 0.0).count();
        Some(Ldlt { n, bw, l, negative })
    }
}

/// An LDLᵀ factorization of a [`SymBanded`] matrix.
#[derive(Clone, Debug)]
pub struct Ldlt {
    n: usize,
    bw: usize,
    l: Vec<f64>,
    /// Number of negative pivots (= negative eigenvalues).
    pub negative: usize,
}

impl Ldlt {
    /// Solve A x = b.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let w = self.bw + 1;
        let mut x = b.to_vec();
        for i in 0..self.n {
            let mut s = x[i];
            for j in i.saturating_sub(self.bw)..i {
                s -= self.l[i * w + (i - j)] * x[j];
            }
            x[i] = s;
        }
        for i in 0..self.n {
            x[i] /= self.l[i * w];
        }
        for i in (0..self.n).rev() {
            let xi = x[i];
            for j in i.saturating_sub(self.bw)..i {
                x[j] -= self.l[i * w + (i - j)] * xi;
            }
        }
        x
    }
}

/// Dot product.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm.
pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ldlt_solves_indefinite_banded() {
        let n = 12;
        let mut a = SymBanded::zeros(n, 2);
        for i in 0..n {
            a.add(i, i, if i == 5 { -3.0 } else { 4.0 + i as f64 });
            if i > 0 {
                a.add(i, i - 1, 1.0);
            }
            if i > 1 {
                a.add(i, i - 2, 0.5);
            }
        }
        let f = a.ldlt().unwrap();
        assert_eq!(f.negative, 1);
        let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let x = f.solve(&b);
        let r = a.matvec(&x);
        for i in 0..n {
            assert!((r[i] - b[i]).abs() < 1e-12);
        }
        let sub = a.restrict(&[0, 2, 3, 7, 8, 9]);
        assert_eq!(sub.get(1, 2), a.get(2, 3));
        assert_eq!(sub.get(2, 3), 0.0);
        assert_eq!(sub.get(4, 3), a.get(8, 7));
    }

    /// A 9 × 9 matrix of half-bandwidth 2 with entries that differ everywhere in the band,
    /// and the same matrix dense.
    fn sample() -> (SymBanded, Vec<Vec<f64>>) {
        let n = 9;
        let mut a = SymBanded::zeros(n, 2);
        let mut d = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i.saturating_sub(2)..=i {
                let v = if i == j {
                    3.0 + i as f64 * 0.7 - if i == 4 { 9.0 } else { 0.0 }
                } else {
                    ((i * 7 + j * 3) as f64).sin()
                };
                a.add(i, j, v);
                d[i][j] += v;
                if i != j {
                    d[j][i] += v;
                }
            }
        }
        (a, d)
    }

    /// Every operation of the band storage against the same operation on the dense matrix.
    #[test]
    fn band_operations_match_the_dense_matrix() {
        let (a, d) = sample();
        let n = a.dim();
        assert_eq!((n, a.bandwidth()), (9, 2));
        assert_eq!(a.to_dense(), d);
        assert_eq!(SymBanded::zeros(3, 10).bandwidth(), 2);
        // matvec
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos() + 0.2).collect();
        let y = a.matvec(&x);
        for i in 0..n {
            let want: f64 = (0..n).map(|j| d[i][j] * x[j]).sum();
            assert!((y[i] - want).abs() < 1e-14, "row {i}");
        }
        // the largest absolute row sum
        let want = (0..n)
            .map(|i| d[i].iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        assert!((a.norm_inf() - want).abs() < 1e-14);
        // add_diagonal, add_scaled
        let mut b = a.clone();
        b.add_diagonal(0.25);
        b.add_scaled(-2.0, &a);
        for i in 0..n {
            for j in 0..n {
                let want = -d[i][j] + if i == j { 0.25 } else { 0.0 };
                assert!((b.get(i, j) - want).abs() < 1e-14, "({i}, {j})");
            }
        }
        // restrict: the principal submatrix, zero where the kept indices lie beyond the band
        let keep = [0, 1, 3, 4, 7, 8];
        let r = a.restrict(&keep);
        for (p, &i) in keep.iter().enumerate() {
            for (q, &j) in keep.iter().enumerate() {
                let want = if i.abs_diff(j) <= 2 && p.abs_diff(q) <= 2 {
                    d[i][j]
                } else {
                    0.0
                };
                assert_eq!(r.get(p, q), want, "({p}, {q}) from ({i}, {j})");
            }
        }
        assert_eq!(dot(&x, &y), (0..n).map(|i| x[i] * y[i]).sum::<f64>());
        assert!((norm(&[3.0, -4.0]) - 5.0).abs() < 1e-15);
    }

    /// The count of negative pivots is the count of negative eigenvalues (Sylvester's law
    /// of inertia, against nalgebra's symmetric eigenvalues), the factors solve, and a
    /// singular matrix has no factorization.
    #[test]
    fn ldlt_inertia_is_the_count_of_negative_eigenvalues() {
        let (a, d) = sample();
        let n = a.dim();
        for shift in [0.0, -2.5, -6.0, -20.0] {
            let mut s = a.clone();
            s.add_diagonal(shift);
            let m =
                nalgebra::DMatrix::from_fn(n, n, |i, j| d[i][j] + if i == j { shift } else { 0.0 });
            let neg = m
                .symmetric_eigenvalues()
                .iter()
                .filter(|&&e| e < 0.0)
                .count();
            let f = s.ldlt().expect("regular");
            assert_eq!(f.negative, neg, "shift {shift}");
            let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
            let x = f.solve(&b);
            let r = s.matvec(&x);
            let scale = s.norm_inf() * x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                assert!(
                    (r[i] - b[i]).abs() < 1e-12 * scale,
                    "shift {shift}, row {i}"
                );
            }
        }
        // a zero row and column: the pivot vanishes
        let mut z = SymBanded::zeros(4, 1);
        for i in [0, 1, 3] {
            z.add(i, i, 1.0);
        }
        assert!(z.ldlt().is_none());
        // a pivot below 1e-14 of the matrix's row-sum norm (100 here) is treated as
        // vanishing, one above it is not
        let pivots = |small: f64| {
            let mut t = SymBanded::zeros(2, 1);
            t.add(0, 0, 100.0);
            t.add(1, 1, small);
            t.ldlt().map(|f| f.negative)
        };
        assert_eq!(pivots(1e-13), None);
        assert_eq!(pivots(-1e-13), None);
        assert_eq!(pivots(1e-11), Some(0));
        assert_eq!(pivots(-1e-11), Some(1));
    }
}

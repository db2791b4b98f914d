//! Discretization of θ(v) and φ(v): cubic B-splines, end conditions, unknowns, and the
//! Gauss–Legendre quadrature table.
//!
//! The unknowns `x` are the free B-spline coefficients, interleaved by coefficient index
//! (θ₀, φ₀, θ₁, φ₁, …) so that the Hessian is banded. Coefficients fixed by an end
//! condition are not unknowns. With φ ≡ 0 there is no φ field at all.

use crate::discretization::bspline::{Basis, LocalBasis};
use crate::discretization::quadrature::{gauss_legendre, MAX_POINTS};
use crate::error::{Error, Result};

/// End conditions at v = 0 and v = H0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ends {
    /// θ = θ0 and θ_v = 0 (fused ends in rigid cylindrical supports); φ = 0.
    Clamped,
    /// θ = θ0 only (θ_v natural); φ = 0.
    Pinned,
    /// Nothing imposed: natural conditions for θ and φ.
    Free,
    /// C² periodic θ and φ (the long-mesh limit).
    Periodic,
}

impl Ends {
    /// The scene-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            Ends::Clamped => "clamped",
            Ends::Pinned => "pinned",
            Ends::Free => "free",
            Ends::Periodic => "periodic",
        }
    }
    /// Smallest number of coefficients per field for which some θ coefficient is free.
    pub fn min_coefficients(&self) -> usize {
        match self {
            Ends::Clamped => 5,
            _ => 4,
        }
    }
}

/// Whether the misalignment φ is a field of the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhiMode {
    /// φ ≡ 0: the director frame is the Darboux frame (paper: "Darboux hypothesis").
    Zero,
    /// φ is a free field, relaxed at equilibrium.
    Free,
}

/// Map from the coefficients of one field to the unknowns.
#[derive(Clone, Debug)]
pub struct FieldMap {
    /// For each coefficient: its unknown index, or `None` if fixed.
    pub dof: Vec<Option<usize>>,
    /// Value of each coefficient when fixed (ignored for free ones).
    pub fixed: Vec<f64>,
}

impl FieldMap {
    /// Coefficients from the unknowns.
    pub fn coefficients(&self, x: &[f64]) -> Vec<f64> {
        self.dof
            .iter()
            .zip(&self.fixed)
            .map(|(d, f)| d.map_or(*f, |i| x[i]))
            .collect()
    }
}

/// One quadrature point: position, weight, and the local basis there.
#[derive(Clone, Copy, Debug)]
pub struct QuadPoint {
    /// Height coordinate v.
    pub v: f64,
    /// Quadrature weight.
    pub weight: f64,
    /// The four basis functions non-zero at v.
    pub basis: LocalBasis,
}

/// The discretized fields and the quadrature rule.
#[derive(Clone, Debug)]
pub struct Discretization {
    /// The B-spline basis (shared by θ and φ).
    pub basis: Basis,
    /// End conditions.
    pub ends: Ends,
    /// Coefficients of θ.
    pub theta: FieldMap,
    /// Coefficients of φ (`None`: φ ≡ 0).
    pub phi: Option<FieldMap>,
    /// Number of unknowns.
    pub ndof: usize,
    /// Half-bandwidth of the Hessian in the unknowns' ordering.
    pub bandwidth: usize,
    /// Quadrature points, in order of v.
    pub quad: Vec<QuadPoint>,
    /// Gauss points per knot span.
    pub points_per_span: usize,
}

impl Discretization {
    /// Build the discretization of [0, `length`] with `n` coefficients per field and `q`
    /// Gauss points per span; θ is fixed to `theta0` where the ends require it.
    pub fn new(
        n: usize,
        q: usize,
        length: f64,
        ends: Ends,
        phi: PhiMode,
        theta0: f64,
    ) -> Result<Self> {
        if n < ends.min_coefficients() {
            return Err(Error::field(
                "discretization.coefficients",
                format!(
                    "{n} is too few for {} ends: at least {} are needed",
                    ends.as_str(),
                    ends.min_coefficients()
                ),
            ));
        }
        if !(1..=MAX_POINTS).contains(&q) {
            return Err(Error::field(
                "discretization.quadrature_points",
                format!("{q} is outside the supported range 1..={MAX_POINTS}"),
            ));
        }
        let basis = match ends {
            Ends::Periodic => Basis::periodic(n, length),
            _ => Basis::open(n, length),
        };
        let theta_fixed: Vec<usize> = match ends {
            Ends::Clamped => vec![0, 1, n - 2, n - 1],
            Ends::Pinned => vec![0, n - 1],
            Ends::Free | Ends::Periodic => vec![],
        };
        let phi_fixed: Vec<usize> = match ends {
            Ends::Clamped | Ends::Pinned => vec![0, n - 1],
            Ends::Free | Ends::Periodic => vec![],
        };
        let mut ndof = 0;
        let mut tdof = vec![None; n];
        let mut pdof = vec![None; n];
        for k in 0..n {
            if !theta_fixed.contains(&k) {
                tdof[k] = Some(ndof);
                ndof += 1;
            }
            if phi == PhiMode::Free && !phi_fixed.contains(&k) {
                pdof[k] = Some(ndof);
                ndof += 1;
            }
        }
        let theta = FieldMap {
            dof: tdof,
            fixed: vec![theta0; n],
        };
        let phi = (phi == PhiMode::Free).then(|| FieldMap {
            dof: pdof,
            fixed: vec![0.0; n],
        });
        let (gx, gw) = gauss_legendre(q);
        let h = basis.span_width();
        let mut quad = Vec::with_capacity(basis.spans() * q);
        for s in 0..basis.spans() {
            for (x, w) in gx.iter().zip(&gw) {
                let v = (s as f64 + 0.5 * (x + 1.0)) * h;
                quad.push(QuadPoint {
                    v,
                    weight: 0.5 * h * w,
                    basis: basis.eval(v),
                });
            }
        }
        let mut d = Discretization {
            basis,
            ends,
            theta,
            phi,
            ndof,
            bandwidth: 0,
            quad,
            points_per_span: q,
        };
        d.bandwidth = d
            .quad
            .iter()
            .map(|p| {
                let dofs = d.local_dofs(&p.basis);
                let mut lo = usize::MAX;
                let mut hi = 0;
                for i in dofs.iter().flatten() {
                    lo = lo.min(*i);
                    hi = hi.max(*i);
                }
                hi.saturating_sub(lo)
            })
            .max()
            .unwrap_or(0);
        Ok(d)
    }

    /// Number of coefficients per field.
    pub fn coefficients(&self) -> usize {
        self.basis.len()
    }

    /// Unknown indices of the θ (first 4) and φ (last 4) coefficients active at a point.
    pub fn local_dofs(&self, b: &LocalBasis) -> [Option<usize>; 8] {
        let mut out = [None; 8];
        for k in 0..4 {
            out[k] = self.theta.dof[b.index[k]];
            if let Some(p) = &self.phi {
                out[4 + k] = p.dof[b.index[k]];
            }
        }
        out
    }

    /// θ coefficients from the unknowns.
    pub fn theta_coefficients(&self, x: &[f64]) -> Vec<f64> {
        self.theta.coefficients(x)
    }

    /// φ coefficients from the unknowns (zeros when φ ≡ 0).
    pub fn phi_coefficients(&self, x: &[f64]) -> Vec<f64> {
        match &self.phi {
            Some(p) => p.coefficients(x),
            None => vec![0.0; self.coefficients()],
        }
    }

    /// Unknowns of the uniform state θ ≡ `theta`, φ ≡ 0 (where the ends allow it).
    pub fn uniform_state(&self, theta: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.ndof];
        for i in self.theta.dof.iter().flatten() {
            x[*i] = theta;
        }
        x
    }

    /// Whether unknown `i` is a θ coefficient.
    pub fn is_theta_dof(&self) -> Vec<bool> {
        let mut out = vec![false; self.ndof];
        for i in self.theta.dof.iter().flatten() {
            out[*i] = true;
        }
        out
    }
}

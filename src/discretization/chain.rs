//! The chain rule through the B-spline basis at one quadrature point.
//!
//! At a point the local inputs are
//! $l = (\theta, \theta_{,v}, \theta_{,vv}, \varphi, \varphi_{,v})$ with
//! $\theta^{(a)} = \sum_k N_k^{(a)} c_k$ and $\varphi^{(a)} = \sum_k N_k^{(a)} p_k$ over the
//! four basis functions non-zero there (eight local coefficient *slots*: θ slots 0–3, φ
//! slots 4–7), each mapped to an unknown or fixed by an end condition. A local gradient
//! $g_a = \partial w/\partial l_a$ becomes $\partial w/\partial x_i = \sum_a g_a\\,\partial l_a/\partial x_i$,
//! a local Hessian $J^\top H J$, and a direction $\dot x$ in the unknowns the local
//! direction $J\dot x$.
//!
//! The Jacobian is block-structured (θ slots reach only the θ inputs, φ slots only the φ
//! inputs) and the products use that structure. A local function of the first `NI` inputs
//! (2: $z_{,v}(\theta, \theta_{,v})$; 3: φ ≡ 0; 5: φ free) is chained with `NI` as a const
//! parameter, so that no product with a structural zero is formed.

use crate::discretization::bspline::LocalBasis;
use crate::discretization::{Discretization, QuadPoint};
use crate::linalg::SymBanded;

/// The map from the eight local coefficient slots of one point to the local inputs and the
/// unknowns (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct LocalChain<'a> {
    /// Basis values and derivatives $N_k^{(a)}$, a = 0, 1, 2.
    d: &'a [[f64; 4]; 3],
    /// Unknown index of each slot (θ slots 0–3, φ slots 4–7), `None` if fixed.
    dofs: [Option<usize>; 8],
}

impl<'a> LocalChain<'a> {
    /// The chain of a local basis with the unknowns `dofs` of its slots.
    pub fn new(basis: &'a LocalBasis, dofs: [Option<usize>; 8]) -> Self {
        LocalChain { d: &basis.d, dofs }
    }

    /// The unknowns of the slots.
    pub fn dofs(&self) -> &[Option<usize>; 8] {
        &self.dofs
    }

    /// $\partial l_a / \partial(\text{slot})$ for θ slot or φ slot `slot`.
    #[cfg(test)]
    fn jac(&self, a: usize, slot: usize) -> f64 {
        let k = slot % 4;
        match (slot < 4, a) {
            (true, 0..=2) => self.d[a][k],
            (false, 3 | 4) => self.d[a - 3][k],
            _ => 0.0,
        }
    }

    /// Local inputs $J\dot x$ of a direction `dir` in the unknowns (fixed slots contribute 0).
    pub fn direction(&self, dir: &[f64]) -> [f64; 5] {
        let mut l = [0.0; 5];
        for (slot, d) in self.dofs.iter().enumerate() {
            if let Some(i) = *d {
                let k = slot % 4;
                if slot < 4 {
                    for (a, la) in l.iter_mut().take(3).enumerate() {
                        *la += self.d[a][k] * dir[i];
                    }
                } else {
                    l[3] += self.d[0][k] * dir[i];
                    l[4] += self.d[1][k] * dir[i];
                }
            }
        }
        l
    }

    /// `out += w Jᵀ g` for a local gradient `g` in the first `NI` inputs.
    #[inline]
    pub fn add_gradient<const NI: usize>(&self, w: f64, g: &[f64; 5], out: &mut [f64]) {
        let nt = NI.min(3);
        let slots = if NI == 5 { 8 } else { 4 };
        for slot in 0..slots {
            let Some(i) = self.dofs[slot] else { continue };
            out[i] += w * self.slot_gradient::<NI>(nt, slot, g);
        }
    }

    #[inline(always)]
    fn slot_gradient<const NI: usize>(&self, nt: usize, slot: usize, g: &[f64; 5]) -> f64 {
        let d = self.d;
        let k = slot % 4;
        if slot < 4 {
            if nt == 3 {
                g[0] * d[0][k] + g[1] * d[1][k] + g[2] * d[2][k]
            } else {
                g[0] * d[0][k] + g[1] * d[1][k]
            }
        } else {
            g[3] * d[0][k] + g[4] * d[1][k]
        }
    }

    /// `out += w JᵀHJ` for a local Hessian `h` in the first `NI` inputs (entries beyond
    /// them are ignored). `out` must have the bandwidth of the discretization.
    #[inline]
    pub fn add_hessian<const NI: usize>(&self, w: f64, h: &[[f64; 5]; 5], out: &mut SymBanded) {
        let d = self.d;
        let nt = NI.min(3);
        let slots = if NI == 5 { 8 } else { 4 };
        // t[a][slot] = Σ_b h[a][b] ∂(input b)/∂(slot)
        let mut t = [[0.0f64; 8]; 5];
        for (a, ta) in t.iter_mut().enumerate().take(NI) {
            for k in 0..4 {
                ta[k] = if nt == 3 {
                    h[a][0] * d[0][k] + h[a][1] * d[1][k] + h[a][2] * d[2][k]
                } else {
                    h[a][0] * d[0][k] + h[a][1] * d[1][k]
                };
                if NI == 5 {
                    ta[4 + k] = h[a][3] * d[0][k] + h[a][4] * d[1][k];
                }
            }
        }
        for al in 0..slots {
            let Some(i) = self.dofs[al] else { continue };
            let k = al % 4;
            let theta_slot = al < 4;
            for be in 0..=al {
                let Some(j) = self.dofs[be] else { continue };
                // two local slots of one unknown (periodic with few coefficients)
                let twice = if i == j && al != be { 2.0 } else { 1.0 };
                let s = if theta_slot {
                    if nt == 3 {
                        d[0][k] * t[0][be] + d[1][k] * t[1][be] + d[2][k] * t[2][be]
                    } else {
                        d[0][k] * t[0][be] + d[1][k] * t[1][be]
                    }
                } else {
                    d[0][k] * t[3][be] + d[1][k] * t[4][be]
                };
                if s != 0.0 {
                    out.add(i, j, twice * w * s);
                }
            }
        }
    }
}

impl Discretization {
    /// The chain rule at quadrature point `q` (slots mapped to this discretization's
    /// unknowns).
    pub fn chain<'a>(&self, q: &'a QuadPoint) -> LocalChain<'a> {
        LocalChain::new(&q.basis, self.local_dofs(&q.basis))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::{Ends, PhiMode};

    /// J as a dense 5 × 8 matrix, from the definition.
    fn dense_jac(c: &LocalChain) -> [[f64; 8]; 5] {
        let mut j = [[0.0; 8]; 5];
        for (a, row) in j.iter_mut().enumerate() {
            for (slot, v) in row.iter_mut().enumerate() {
                *v = c.jac(a, slot);
            }
        }
        j
    }

    #[test]
    fn structured_products_match_the_dense_jacobian() {
        for (ends, phi) in [
            (Ends::Clamped, PhiMode::Free),
            (Ends::Periodic, PhiMode::Free),
            (Ends::Free, PhiMode::Zero),
        ] {
            let disc = Discretization::new(6, 3, 2.0, ends, phi, 0.7).unwrap();
            let n = disc.ndof;
            let dir: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let g = [0.3, -1.2, 0.5, 2.0, -0.7];
            let mut h = [[0.0; 5]; 5];
            for a in 0..5 {
                for b in 0..5 {
                    h[a][b] = 1.0 / (1.0 + a as f64 + b as f64) + if a == b { 1.0 } else { 0.0 };
                }
            }
            for q in disc.quad.iter().step_by(4) {
                let c = disc.chain(q);
                let j = dense_jac(&c);
                // direction
                let l = c.direction(&dir);
                for a in 0..5 {
                    let mut want = 0.0;
                    for (slot, d) in c.dofs().iter().enumerate() {
                        if let Some(i) = d {
                            want += j[a][slot] * dir[*i];
                        }
                    }
                    assert!((l[a] - want).abs() < 1e-14);
                }
                // gradient and Hessian, all five inputs
                let mut out = vec![0.0; n];
                c.add_gradient::<5>(2.0, &g, &mut out);
                let mut hb = SymBanded::zeros(n, disc.bandwidth);
                c.add_hessian::<5>(2.0, &h, &mut hb);
                let mut want_g = vec![0.0; n];
                let mut want_h = vec![vec![0.0; n]; n];
                for (s1, d1) in c.dofs().iter().enumerate() {
                    let Some(i) = d1 else { continue };
                    for a in 0..5 {
                        want_g[*i] += 2.0 * g[a] * j[a][s1];
                    }
                    for (s2, d2) in c.dofs().iter().enumerate() {
                        let Some(k) = d2 else { continue };
                        for a in 0..5 {
                            for b in 0..5 {
                                want_h[*i][*k] += 2.0 * j[a][s1] * h[a][b] * j[b][s2];
                            }
                        }
                    }
                }
                for i in 0..n {
                    assert!((out[i] - want_g[i]).abs() < 1e-12);
                    for k in 0..n {
                        assert!((hb.get(i, k) - want_h[i][k]).abs() < 1e-12, "{ends:?}");
                    }
                }
                // two inputs: only θ, θ_v enter
                let mut h2 = SymBanded::zeros(n, disc.bandwidth);
                c.add_hessian::<2>(1.0, &h, &mut h2);
                let mut g2 = vec![0.0; n];
                c.add_gradient::<2>(1.0, &g, &mut g2);
                let mut want2 = vec![vec![0.0; n]; n];
                let mut wantg2 = vec![0.0; n];
                for (s1, d1) in c.dofs().iter().enumerate().take(4) {
                    let Some(i) = d1 else { continue };
                    for a in 0..2 {
                        wantg2[*i] += g[a] * j[a][s1];
                    }
                    for (s2, d2) in c.dofs().iter().enumerate().take(4) {
                        let Some(k) = d2 else { continue };
                        for a in 0..2 {
                            for b in 0..2 {
                                want2[*i][*k] += j[a][s1] * h[a][b] * j[b][s2];
                            }
                        }
                    }
                }
                for i in 0..n {
                    assert!((g2[i] - wantg2[i]).abs() < 1e-12);
                    for k in 0..n {
                        assert!((h2.get(i, k) - want2[i][k]).abs() < 1e-12);
                    }
                }
            }
        }
    }
}

//! Model formulas against independent computations: the stress-free reference, Eq. 28,
//! and strains from the actual 3D fiber curve and its director frame.

use crate::common;
use braidmesh::internals::discretization::quadrature::gauss_legendre;
use braidmesh::internals::discretization::{Ends, PhiMode};
use braidmesh::internals::model::geometry::Reference;
use braidmesh::internals::model::strains::Local;
use common::*;

#[test]
fn reference_state_is_stress_free_with_zero_gradient() {
    for ends in [Ends::Clamped, Ends::Pinned, Ends::Free, Ends::Periodic] {
        for phi in [PhiMode::Zero, PhiMode::Free] {
            let sim = paper_sim(ends, phi, 21, 2, 10.0);
            let p = sim.problem();
            let x = p.disc().uniform_state(p.reference().theta0);
            let d = p.assemble(&x, 0.0).unwrap();
            assert!(d.f.abs() < 1e-14, "{ends:?} {phi:?}: E = {}", d.f);
            let g = d.grad_f.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            assert!(g < 1e-13, "{ends:?} {phi:?}: |∇E| = {g}");
            let h0 = p.disc().basis().length();
            assert!((d.c - h0).abs() < 1e-12 * h0);
        }
    }
}

#[test]
fn strains_of_the_initial_helix_are_eq_28() {
    for deg in [20.0f64, 45.0, 71.0, 85.0] {
        let r = Reference::new(1.3, deg.to_radians());
        let t0 = r.theta0;
        let u = r
            .strains(&Local {
                theta: t0,
                theta_v: 0.0,
                theta_vv: 0.0,
                phi: 0.0,
                phi_v: 0.0,
            })
            .unwrap();
        let (c, s) = (t0.cos(), t0.sin());
        let expect = [0.0, -c * c / 1.3, c * s / 1.3];
        for i in 0..3 {
            assert!(
                (u[i] - expect[i]).abs() < 1e-14,
                "θ0 = {deg}: u{} = {} vs {}",
                i + 1,
                u[i],
                expect[i]
            );
        }
    }
}

type V3 = [f64; 3];
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: V3) -> V3 {
    scale(a, 1.0 / dot(a, a).sqrt())
}
/// Fourth-order central difference of a vector function.
fn diff(f: &dyn Fn(f64) -> V3, t: f64, h: f64) -> V3 {
    let a = f(t + h);
    let b = f(t - h);
    let c = f(t + 2.0 * h);
    let d = f(t - 2.0 * h);
    scale(add(scale(sub(a, b), 8.0), sub(d, c)), 1.0 / (12.0 * h))
}

/// A smooth analytic state θ(v), φ(v) with derivatives.
struct State {
    r: Reference,
    a: f64,
    k: f64,
    b: f64,
}
impl State {
    fn theta(&self, v: f64) -> [f64; 3] {
        let t =
            self.r.theta0 + self.a * (self.k * v).sin() + 0.3 * self.a * (0.7 * self.k * v).cos();
        let t1 = self.a * self.k * (self.k * v).cos()
            - 0.21 * self.a * self.k * (0.7 * self.k * v).sin();
        let t2 = -self.a * self.k * self.k * (self.k * v).sin()
            - 0.147 * self.a * self.k * self.k * (0.7 * self.k * v).cos();
        [t, t1, t2]
    }
    fn phi(&self, v: f64) -> [f64; 2] {
        [self.b * (1.3 * v).sin(), 1.3 * self.b * (1.3 * v).cos()]
    }
    /// z(v) = ∫₀^v z_v by composite Gauss–Legendre (z_v from Eq. 16; checked below by
    /// the inextensibility of the resulting fibers).
    fn z(&self, v: f64) -> f64 {
        let (x, w) = gauss_legendre(12);
        let panels = 40;
        let h = v / panels as f64;
        let mut z = 0.0;
        for p in 0..panels {
            for (xi, wi) in x.iter().zip(&w) {
                let s = (p as f64 + 0.5 * (xi + 1.0)) * h;
                let t = self.theta(s);
                z += 0.5 * h * wi * self.r.z_v(t[0], t[1]).unwrap();
            }
        }
        z
    }
    /// The envelope surface χ(u, v).
    fn chi(&self, u: f64, v: f64) -> V3 {
        let rr = self.r.r0 * self.theta(v)[0].cos() / self.r.cos0;
        let a = u / self.r.r0;
        [rr * a.cos(), rr * a.sin(), self.z(v)]
    }
}

#[test]
fn closed_form_strains_equal_strains_of_the_3d_fiber_curve() {
    let mut rng = Rng(11);
    for case in 0..6 {
        let theta0 = rng.uniform(35.0, 75.0).to_radians();
        let r = Reference::new(rng.uniform(0.7, 1.5), theta0);
        let amax = 0.5 * r.max_theta_v() / 1.2; // keep well inside embeddability
        let s = State {
            r,
            a: rng.uniform(0.3, 1.0) * amax.min(0.2),
            k: rng.uniform(0.6, 1.2),
            b: rng.uniform(-0.6, 0.6),
        };
        let t_star = rng.uniform(1.0, 3.0); // arc length along a right-handed fiber
        let u0f = rng.uniform(0.0, 2.0);
        let (c0, s0) = (theta0.cos(), theta0.sin());
        let fiber = |t: f64| s.chi(u0f + t * c0, t * s0);
        let h = 2e-3;
        let tangent = |t: f64| diff(&fiber, t, h);
        let normal = |t: f64| {
            let (u, v) = (u0f + t * c0, t * s0);
            let cu = diff(&|q| s.chi(q, v), u, h);
            let cv = diff(&|q| s.chi(u, q), v, h);
            unit(cross(cu, cv))
        };
        let phi_at = |t: f64| s.phi(t * s0)[0];
        let d3 = |t: f64| unit(tangent(t));
        let d1 = |t: f64| {
            let b = d3(t);
            let n = normal(t);
            let p = phi_at(t);
            add(scale(n, p.cos()), scale(cross(b, n), p.sin()))
        };
        let d2 = |t: f64| cross(d3(t), d1(t));
        // Inextensibility (validates Eq. 16): |c'(t)| = 1; and a·b = cos 2θ (Eq. 9).
        let b = tangent(t_star);
        assert!(
            (dot(b, b).sqrt() - 1.0).abs() < 1e-7,
            "case {case}: |b| = {}",
            dot(b, b).sqrt()
        );
        let vs = t_star * s0;
        let a_vec = diff(
            &|q| {
                s.chi(
                    u0f + t_star * c0 + (q - t_star) * c0,
                    vs - (q - t_star) * s0,
                )
            },
            t_star,
            h,
        );
        let th = s.theta(vs);
        assert!(
            (dot(a_vec, b) - (2.0 * th[0]).cos()).abs() < 1e-7,
            "case {case}: a·b"
        );
        let hd = 4e-3;
        let u1 = dot(diff(&d2, t_star, hd), d3(t_star));
        let u2 = dot(diff(&d3, t_star, hd), d1(t_star));
        let u3 = dot(diff(&d1, t_star, hd), d2(t_star));
        let ph = s.phi(vs);
        let closed = r
            .strains(&Local {
                theta: th[0],
                theta_v: th[1],
                theta_vv: th[2],
                phi: ph[0],
                phi_v: ph[1],
            })
            .unwrap();
        for (i, num) in [u1, u2, u3].iter().enumerate() {
            assert!(
                (num - closed[i]).abs() < 2e-6 * (1.0 + closed[i].abs()),
                "case {case}: u{} geometric {num} vs closed form {}",
                i + 1,
                closed[i]
            );
        }
    }
}

/// `reference_strains` (Eq. 28, the $u_0$ the energy subtracts) is the strain vector of the
/// uniform helix, at radii below, at and above 1. The solver works in units of $R_0$
/// (R0 = 1), where dividing by R0, multiplying by it and taking the remainder agree; the
/// radii 0.25 (below cos²θ0) and 4 tell them apart. `strains_darboux` (the φ ≡ 0 strains)
/// is `strains` with φ = φ_v = 0, at states away from the helix too.
#[test]
fn reference_strains_are_the_uniform_helix_at_any_radius_and_darboux_strains_are_phi_zero() {
    for r0 in [0.25, 1.3, 4.0] {
        for deg in [20.0f64, 45.0, 71.0, 85.0] {
            let r = Reference::new(r0, deg.to_radians());
            let t0 = r.theta0;
            let (c, s) = (t0.cos(), t0.sin());
            let expect = [0.0, -c * c / r0, c * s / r0];
            let u0 = r.reference_strains();
            let helix = r
                .strains(&Local {
                    theta: t0,
                    theta_v: 0.0,
                    theta_vv: 0.0,
                    phi: 0.0,
                    phi_v: 0.0,
                })
                .unwrap();
            for i in 0..3 {
                let tol = 1e-14 / r0;
                assert!(
                    (u0[i] - expect[i]).abs() < tol && (helix[i] - u0[i]).abs() < tol,
                    "R0 = {r0}, θ0 = {deg}: u0{} = {}, helix {}, Eq. 28 {}",
                    i + 1,
                    u0[i],
                    helix[i],
                    expect[i]
                );
            }
            for (th, tv, tvv) in [
                (t0 - 0.3, 0.02 / r0, -0.05 / (r0 * r0)),
                (t0 + 0.1, -0.01 / r0, 0.2),
            ] {
                let a = r.strains_darboux(th, tv, tvv).unwrap();
                let b = r
                    .strains(&Local {
                        theta: th,
                        theta_v: tv,
                        theta_vv: tvv,
                        phi: 0.0,
                        phi_v: 0.0,
                    })
                    .unwrap();
                for i in 0..3 {
                    assert!(
                        (a[i] - b[i]).abs() <= 1e-14 * b[i].abs().max(1.0 / r0),
                        "R0 = {r0}, θ0 = {deg}: strains_darboux u{} = {} vs strains {}",
                        i + 1,
                        a[i],
                        b[i]
                    );
                }
            }
        }
    }
}

/// The embeddability bound `max_theta_v` is where the margin $1 - R_0^2\tan^2\theta_0
/// \theta_{,v}^2$ of Eq. 16₂ vanishes: $z_{,v}$ exists just inside it and not just outside;
/// and $z_{,v}$ is refused (None) where it would be ≤ 0, at θ ≤ 0.
#[test]
fn the_embeddability_bound_is_the_zero_of_the_margin_and_z_v_is_positive() {
    for r0 in [0.25, 1.0, 4.0] {
        for deg in [20.0f64, 45.0, 71.0] {
            let r = Reference::new(r0, deg.to_radians());
            let a = r.max_theta_v();
            assert!(r.embed_margin(a).abs() < 1e-14, "R0 = {r0}, θ0 = {deg}");
            assert!(r.embed_margin(-a).abs() < 1e-14, "R0 = {r0}, θ0 = {deg}");
            let t = r.theta0;
            assert!(r.z_v(t, 0.999 * a).is_some() && r.z_v(t, -0.999 * a).is_some());
            assert!(r.z_v(t, 1.001 * a).is_none() && r.z_v(t, -1.001 * a).is_none());
            for th in [0.0, -0.2, -1.0] {
                assert!(
                    r.z_v(th, 0.0).is_none(),
                    "R0 = {r0}, θ = {th}: z_v ≤ 0 refused"
                );
            }
            assert!(r.z_v(0.2, 0.0).is_some_and(|z| z > 0.0));
        }
    }
}

/// The quadratic density W = ½ Σ b_i Δu_i² (Eq. 29) with every stiffness ≠ 1. In the
/// solver b1 = 1 (B_ref = B1), where multiplying by b1 and dividing by it agree; here each
/// term is told apart, and the parts (also `quadratic_parts`) are the three terms.
#[test]
fn quadratic_density_with_every_stiffness_other_than_one() {
    use braidmesh::internals::model::energy::{EnergyDensity, Quadratic, Stiffness};
    let k = Stiffness { b: [2.0, 3.0, 0.5] };
    let du = [0.3, -0.7, 1.1];
    let terms = [0.5 * 2.0 * 0.09, 0.5 * 3.0 * 0.49, 0.5 * 0.5 * 1.21];
    let w = Quadratic.density(du, &k);
    assert!((w - terms.iter().sum::<f64>()).abs() < 1e-15, "W = {w}");
    let parts = Quadratic.parts(du, &k);
    let helper = braidmesh::internals::model::energy::quadratic_parts(du, &k);
    for i in 0..3 {
        assert!(
            (helper[i] - terms[i]).abs() < 1e-15,
            "quadratic_parts {i}: {}",
            helper[i]
        );
        assert!(
            (parts[i] - terms[i]).abs() < 1e-15,
            "part {i}: {}",
            parts[i]
        );
    }
}

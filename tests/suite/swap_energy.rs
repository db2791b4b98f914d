//! Swappable densities: the AD derivatives of E and h against finite differences for every
//! built-in density, end condition and φ mode; the superquadratic density with C = 0 is the
//! quadratic one along the paper path.

use crate::hc_common;
use braidmesh::internals::assembly::BraidProblem;
use braidmesh::internals::model::energy::{Builtin, EnergyDensity, Quadratic, Superquadratic};
use braidmesh::internals::run::simulation::Simulation;
use hc_common::*;
use rand::{Rng, SeedableRng};

/// A random admissible state: θ coefficients in the bounds with small jumps (embeddable),
/// φ coefficients in [−0.3, 0.3].
fn random_state<W: EnergyDensity>(p: &BraidProblem<W>, rng: &mut impl Rng) -> Vec<f64> {
    let (tmin, tmax) = p.theta_bounds();
    let t0 = p.reference().theta0;
    let step = 0.3 * p.reference().max_theta_v() * p.disc().basis().span_width();
    loop {
        let is_theta = p.disc().is_theta_dof();
        let mut theta = t0;
        let x: Vec<f64> = is_theta
            .iter()
            .map(|&t| {
                if t {
                    theta = (theta + rng.random_range(-step..step)).clamp(tmin, tmax);
                    theta
                } else {
                    rng.random_range(-0.3..0.3)
                }
            })
            .collect();
        if p.energy_and_height(&x).is_some() {
            return x;
        }
    }
}

fn densities(s: &Simulation) -> Vec<Builtin> {
    let _ = s;
    vec![
        Builtin::Quadratic(Quadratic),
        Builtin::Superquadratic(Superquadratic { c: [0.0; 3] }),
        Builtin::Superquadratic(Superquadratic { c: [0.7, 0.4, 1.3] }),
    ]
}

#[test]
fn ad_matches_finite_differences_for_every_density_end_and_phi_mode() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut worst: f64 = 0.0;
    for ends in ["clamped", "pinned", "free", "periodic"] {
        for phi in ["zero", "free"] {
            let toml = with(
                PAPER,
                &[
                    ("model.ends", &format!("\"{ends}\"")),
                    ("model.phi", &format!("\"{phi}\"")),
                    ("discretization.coefficients", "12"),
                    ("mesh.theta_max_deg", "80.0"),
                ],
            );
            let base = sim(&toml);
            for w in densities(&base) {
                let s = Simulation::with_density(base.scene(), w).unwrap();
                for _ in 0..2 {
                    let x = random_state(s.problem(), &mut rng);
                    let r = braidmesh::check::derivatives(s.problem(), &x).unwrap();
                    assert!(
                        r.passed() && r.passes(1e-5),
                        "{ends} ends, φ {phi}, W {}:\n{r}",
                        s.problem().density().name()
                    );
                    worst = worst.max(r.max_relative_error());
                }
            }
        }
    }
    eprintln!("worst relative error {worst:.2e}");
}

#[test]
fn derivative_check_rejects_a_non_embeddable_state_and_reports_worst_entries() {
    let s = sim(&with(PAPER, &[("discretization.coefficients", "40")]));
    let mut x = s.problem().disc().uniform_state(s.scene().theta0());
    let r = braidmesh::check::derivatives(s.problem(), &x).unwrap();
    assert_eq!(r.quantities.len(), 4);
    for q in &r.quantities {
        assert!(!q.worst.is_empty() && q.worst.len() <= braidmesh::check::KEEP_WORST);
        assert!(q.worst.windows(2).all(|w| w[0].ratio >= w[1].ratio));
    }
    assert!(r.to_string().contains("Hess E"));
    // A jump of 1 rad between neighbouring coefficients is far beyond |θ_v| < 1/tan θ0.
    x[2] -= 1.0;
    let e = braidmesh::check::derivatives(s.problem(), &x).unwrap_err();
    assert!(e.to_string().contains("not embeddable"), "{e}");
    assert!(braidmesh::check::derivatives(s.problem(), &x[1..]).is_err());
}

/// By design, not verification: with C = 0 the quartic terms add +0 to every value and
/// derivative, so the path is bitwise the quadratic one. The quartic term and the unit of
/// `quartic_nm4` are verified against the helix closed form in `tests/suite/si_values.rs`.
#[test]
fn superquadratic_with_zero_quartic_is_bitwise_the_quadratic_path() {
    for phi in ["zero", "free"] {
        let toml = set(PAPER, "model.phi", &format!("\"{phi}\""));
        let q = sim(&toml);
        let sq = sim(&with(
            &toml,
            &[
                ("model.energy", "\"superquadratic\""),
                ("model.superquadratic.quartic_nm4", "[0.0, 0.0, 0.0]"),
            ],
        ));
        assert!(matches!(sq.problem().density(), Builtin::Superquadratic(_)));
        let a = run_ok(&q);
        let b = run_ok(&sq);
        assert_eq!(a.points.len(), b.points.len());
        for (p, r) in a.points.iter().zip(&b.points) {
            // exactly: the quartic terms add +0 to the value and every derivative
            assert_eq!(
                p.force.to_bits(),
                r.force.to_bits(),
                "φ {phi}, level {}: {} vs {}",
                p.level,
                p.force,
                r.force
            );
            assert_eq!(p.energy.to_bits(), r.energy.to_bits());
            assert_eq!(p.x, r.x);
            assert_eq!(p.newton_iterations, r.newton_iterations);
        }
        let fa = last_force_n(&q, &a);
        let fb = last_force_n(&sq, &b);
        eprintln!("φ {phi}: F(50 mm) quadratic {fa:.12} N, superquadratic C=0 {fb:.12} N");
    }
}

#[test]
fn superquadratic_stiffens_the_response() {
    let toml = with(
        PAPER,
        &[
            ("loading.levels", "11"),
            ("loading.final_displacement_mm", "20.0"),
        ],
    );
    let q = sim(&toml);
    let sq = sim(&with(
        &toml,
        &[
            ("model.energy", "\"superquadratic\""),
            ("model.superquadratic.quartic_nm4", "[1e-8, 1e-8, 1e-8]"),
        ],
    ));
    let (a, b) = (run_ok(&q), run_ok(&sq));
    assert!(last_force_n(&sq, &b) > last_force_n(&q, &a));
    assert_good(&sq, &b, 1e-8);
}

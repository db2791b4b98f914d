//! Exact tangent stiffness and energy curvatures (`braidmesh::internals::path::sensitivity`) against finite
//! differences of a finely stepped equilibrium path, away from lock onsets (the active set
//! is checked to be the same at every stencil point), and against the uniform-helix closed
//! form with periodic ends.

use braidmesh::internals::model::helix::{initial_stiffness, uniform_force};
use braidmesh::internals::path::continuation::{follow, Load, PathPoint};
use braidmesh::internals::path::sensitivity::{tangent, Tangent};
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;

fn sim_of(file: &str, edit: impl Fn(String) -> String) -> Simulation {
    let path = format!("{}/paper_cases/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = edit(std::fs::read_to_string(&path).expect("paper case readable"));
    let scene = Scene::from_toml(&text, &path).expect("scene parses");
    Simulation::new(&scene.resolve().expect("scene resolves")).expect("simulation builds")
}

/// Solve a coarse ramp up to `d0 − 2h`, then the stencil d0 + k h, k = −2..2 (scaled).
fn stencil(sim: &Simulation, d0: f64, h: f64) -> Vec<PathPoint> {
    let coarse = 1.25e-3 / sim.scales().length; // 1.25 mm steps, as the paper's ramp
    let steps = ((d0 - 2.0 * h) / coarse).floor() as usize;
    let mut loads: Vec<Load> = (0..=steps)
        .map(|k| Load::Displacement(k as f64 * coarse))
        .collect();
    for k in -2..=2 {
        loads.push(Load::Displacement(d0 + k as f64 * h));
    }
    let out = follow(sim.problem(), &loads, sim.settings(), |_| {});
    assert!(out.failure.is_none(), "path failed: {:?}", out.failure);
    let n = out.points.len();
    out.points[n - 5..].to_vec()
}

fn tangents(sim: &Simulation, pts: &[PathPoint]) -> Vec<Tangent> {
    pts.iter()
        .map(|p| tangent(sim.problem(), &p.x, -p.force).expect("tangent exists"))
        .collect()
}

fn parts(sim: &Simulation, p: &PathPoint) -> Vec<f64> {
    sim.problem().energy_parts(&p.x).expect("embeddable")
}

/// Exact and finite-difference values of one quantity: `fd` with step h, `fd_half` with
/// step h/2 (both 4th order). Their difference is the measured error of `fd` (≈ 15/16 of
/// it, plus round-off of the solved levels), so each quantity is judged against its own
/// size and its own difference error, not against its neighbours.
fn agree(what: &str, exact: f64, fd: f64, fd_half: f64, rel: f64) {
    let fd_error = (fd - fd_half).abs();
    let tol = rel * exact.abs() + 2.0 * fd_error;
    println!(
        "  {what}: exact {exact:.10e}, fd {fd:.10e}, |exact − fd| = {:.2e}, fd error {fd_error:.2e}, tol {tol:.2e}",
        (exact - fd).abs()
    );
    assert!(
        (exact - fd).abs() <= tol,
        "{what}: exact {exact} vs fd {fd} (fd error {fd_error:.2e})"
    );
}

/// First (4th-order central) and second (4th-order 5-point) differences on a 5-point stencil.
fn d1(f: &[f64], h: f64) -> f64 {
    (f[0] - 8.0 * f[1] + 8.0 * f[3] - f[4]) / (12.0 * h)
}
fn d2(f: &[f64], h: f64) -> f64 {
    (-f[0] + 16.0 * f[1] - 30.0 * f[2] + 16.0 * f[3] - f[4]) / (12.0 * h * h)
}

/// Compare exact derivatives at the middle of the stencil with 4th-order differences of
/// steps h and h/2; `rel` is the relative agreement asked on top of the difference error.
fn check(sim: &Simulation, d0_mm: f64, h_mm: f64, rel: f64) {
    let r0_mm = sim.scales().length * 1e3;
    let (d0, h) = (d0_mm / r0_mm, h_mm / r0_mm);
    let full = stencil(sim, d0, h);
    let half = stencil(sim, d0, h / 2.0);
    for (pts, step) in [(&full, h), (&half, h / 2.0)] {
        for (k, p) in pts.iter().enumerate() {
            let want = d0 + (k as f64 - 2.0) * step;
            assert!((p.displacement - want).abs() < 1e-8, "level off target");
        }
    }
    let t = tangents(sim, &full);
    let th = tangents(sim, &half);
    for tk in t.iter().chain(&th) {
        assert_eq!(
            tk.frozen, t[2].frozen,
            "active set changes inside the stencil"
        );
    }
    let c = &t[2];
    let frozen = c.frozen.iter().filter(|&&f| f).count();
    println!(
        "{} δ = {d0_mm} mm ({frozen} frozen): k = {:.8e}, E'' = {:.8e}, parts {:?}, k' = {:.6e}",
        sim.scene().name(),
        c.stiffness,
        c.energy_curvature,
        c.part_curvatures,
        c.stiffness_rate,
    );
    let col = |pts: &[PathPoint], f: &dyn Fn(&PathPoint) -> f64| -> Vec<f64> {
        pts.iter().map(f).collect()
    };
    let (fa, fb) = (col(&full, &|p| p.force), col(&half, &|p| p.force));
    agree("stiffness", c.stiffness, d1(&fa, h), d1(&fb, h / 2.0), rel);
    let (ea, eb) = (col(&full, &|p| p.energy), col(&half, &|p| p.energy));
    agree(
        "energy curvature",
        c.energy_curvature,
        d2(&ea, h),
        d2(&eb, h / 2.0),
        rel,
    );
    for j in 0..3 {
        let pa = col(&full, &|p| parts(sim, p)[j]);
        let pb = col(&half, &|p| parts(sim, p)[j]);
        agree(
            &format!("part {j} curvature"),
            c.part_curvatures[j],
            d2(&pa, h),
            d2(&pb, h / 2.0),
            rel,
        );
    }
    let ka: Vec<f64> = t.iter().map(|x| x.stiffness).collect();
    let kb: Vec<f64> = th.iter().map(|x| x.stiffness).collect();
    agree(
        "stiffness rate",
        c.stiffness_rate,
        d1(&ka, h),
        d1(&kb, h / 2.0),
        rel,
    );
    // d²E/dδ² = dF/dδ: two exact computations, to round-off of their own size
    assert!(
        (c.energy_curvature - c.stiffness).abs() <= 1e-8 * c.stiffness.abs().max(1e-300) + 1e-14,
        "d²E/dδ² = {} ≠ dF/dδ = {}",
        c.energy_curvature,
        c.stiffness
    );
}

#[test]
fn darboux_curvatures_match_finite_differences() {
    let sim = sim_of("paper-darboux-clamped.toml", |s| s);
    check(&sim, 10.0, 0.05, 1e-6); // softening
    check(&sim, 25.0, 0.05, 1e-6); // plateau
    check(&sim, 47.3, 0.05, 1e-6); // locked core, between two coefficient locks
}

#[test]
fn phi_free_curvatures_match_finite_differences() {
    let sim = sim_of("paper-phifree-clamped.toml", |s| s);
    check(&sim, 10.0, 0.05, 1e-6);
    check(&sim, 25.0, 0.05, 1e-6);
    // where dF/dδ changes sign (≈ 24.0 mm): H_L is nearly singular there
    check(&sim, 24.0, 0.05, 1e-6);
}

#[test]
fn periodic_uniform_helix_matches_closed_form() {
    let sim = sim_of("paper-darboux-clamped.toml", |s| {
        s.replace("ends = \"clamped\"", "ends = \"periodic\"")
    });
    let pr = sim.problem();
    let h0 = pr.disc().basis().length();
    let b = pr.stiffness().b;
    // δ = 0: the initial stiffness k0.
    let x0 = pr.disc().uniform_state(pr.reference().theta0);
    let t0 = tangent(pr, &x0, 0.0).expect("tangent at the reference");
    let k0 = initial_stiffness(pr.reference(), b, 1.0, h0);
    assert!(
        (t0.stiffness - k0).abs() <= 1e-9 * k0,
        "{} vs {k0}",
        t0.stiffness
    );
    // A uniform compressed helix: dF/dδ = F'(θ) / (dδ/dθ), δ = H0 (1 − sinθ / sinθ0).
    let th = 60f64.to_radians();
    let x = pr.disc().uniform_state(th);
    let f = uniform_force(pr.reference(), b, 1.0, th);
    let t = tangent(pr, &x, -f).expect("tangent of the helix");
    let dfdth = {
        // exact derivative of uniform_force in θ (quadratic W)
        let r = pr.reference();
        r.cos0
            * r.cos0
            * (b[1] * ((th.cos() - r.cos0) / th.cos().powi(2) - th.tan() * th.sin())
                - b[2] * th.cos())
    };
    let ddelta_dth = -h0 * th.cos() / pr.reference().sin0;
    let want = dfdth / ddelta_dth;
    assert!(
        (t.stiffness - want).abs() <= 1e-8 * want.abs(),
        "{} vs {want}",
        t.stiffness
    );
    assert!((t.energy_curvature - t.stiffness).abs() <= 1e-8 * want.abs());
}

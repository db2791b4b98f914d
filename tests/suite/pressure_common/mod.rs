//! Shared helpers of the pressure and volume tests: a scene of the paper mesh with given
//! angles, model and loading, its simulation, and the uniform helix's enclosed volume.
#![allow(dead_code)]

use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
use std::f64::consts::PI;

/// A scene from the paper mesh with the given `[mesh]` angles, `[model]` and `[loading]`.
pub fn scene(theta0: f64, tmin: f64, tmax: f64, model: &str, n: usize, loading: &str) -> Scene {
    let text = format!(
        "name = \"pressure-test\"\n\
         [mesh]\nradius_mm = 4.0\nheight_mm = 95.0\nfibers = 144\nbraid_angle_deg = {theta0}\n\
         theta_min_deg = {tmin}\ntheta_max_deg = {tmax}\n\
         [fiber]\ndiameter_mm = 0.275\nyoung_modulus_gpa = 4.0\npoisson_ratio = 0.43\n\
         [model]\n{model}\n\
         [discretization]\ncoefficients = {n}\n\
         [loading]\n{loading}\n\
         [output]\nprofiles_at_mm = []\n"
    );
    Scene::from_toml(&text, "test").expect("scene parses")
}

/// The simulation of a scene.
pub fn sim(s: &Scene) -> Simulation {
    Simulation::new(&s.resolve().expect("scene resolves")).expect("problem builds")
}

/// V(h) = π R0² h (1 − h² sin²θ0 / H0²) / cos²θ0 of the uniform helix, and its dV/dh.
pub fn helix_volume(r0: f64, h0: f64, t0: f64, h: f64) -> (f64, f64) {
    let (s, c) = (t0.sin(), t0.cos());
    let v = PI * r0 * r0 * h * (1.0 - h * h * s * s / (h0 * h0)) / (c * c);
    let dv = PI * r0 * r0 * (1.0 - 3.0 * h * h * s * s / (h0 * h0)) / (c * c);
    (v, dv)
}

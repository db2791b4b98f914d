use braidmesh::scene::Scene;
use braidmesh::simulation::Simulation;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let s = Scene::from_file(std::path::Path::new(&path))
        .unwrap()
        .resolve()
        .unwrap();
    let sim = Simulation::new(&s).unwrap();
    let r = sim.reachable();
    println!(
        "min {} att {} max {} att {}",
        r.min, r.min_attained, r.max, r.max_attained
    );
    let tc = sim.problem.disc.theta_coefficients(&r.x_min);
    println!(
        "{:?}",
        tc.iter()
            .map(|t| (t.to_degrees() * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    let tc = sim.problem.disc.theta_coefficients(&r.x_max);
    println!(
        "{:?}",
        tc.iter()
            .map(|t| (t.to_degrees() * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
}

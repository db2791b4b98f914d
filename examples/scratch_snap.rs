use braidmesh::continuation::follow;
use braidmesh::scene::Scene;
use braidmesh::simulation::Simulation;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let s = Scene::from_file(std::path::Path::new(&path))
        .unwrap()
        .resolve()
        .unwrap();
    let sim = Simulation::new(&s).unwrap();
    let out = follow(&sim.problem, &sim.loads(), &sim.settings, |_| {});
    for pt in &out.points {
        let c = braidmesh::snap::compliance(&sim.problem, &pt.x, -pt.force);
        println!(
            "{} d {:.4} F {:.4} c {:?}",
            pt.level,
            pt.displacement * 4.0,
            pt.force * sim.scales.force(),
            c
        );
    }
}

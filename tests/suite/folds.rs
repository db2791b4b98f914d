//! Force control through the fold of the φ-free plateau: the pseudo-arclength path
//! coincides with the displacement-controlled path, with one negative eigenvalue exactly
//! where dF/dδ < 0.

use braidmesh::internals::path::continuation::{follow, Load};
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;

const PHIFREE: &str = include_str!("../../paper_cases/paper-phifree-clamped.toml");

fn scene(loading: &str) -> Scene {
    let mut text = PHIFREE.replace("coefficients = 43", "coefficients = 21");
    let start = text.find("[loading]").unwrap();
    let end = text.find("[output]").unwrap();
    text.replace_range(start..end, &format!("[loading]\n{loading}\n\n"));
    Scene::from_toml(&text, "test").unwrap()
}

#[test]
fn phi_free_force_control_follows_the_s_curve_of_displacement_control() {
    let s = scene("control = \"force\"\nfinal_force_n = 1.5\nlevels = 26");
    let sim = Simulation::new(&s.resolve().unwrap()).unwrap();
    let r = sim.run();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    let rows = &r.rows;
    let last = rows.last().unwrap();
    assert!((last.force_n - 1.5).abs() < 1e-9, "{}", last.force_n);
    // The force is not monotone along the path: it passes two folds.
    let folds: Vec<usize> = rows
        .iter()
        .filter(|r| r.event == "fold")
        .map(|r| r.level)
        .collect();
    assert_eq!(folds.len(), 2, "{folds:?}");
    // The displacement is monotone and the path is the displacement-controlled one.
    for w in rows.windows(2) {
        assert!(w[1].displacement_mm > w[0].displacement_mm);
    }
    let h = sim.scales().length;
    let loads: Vec<Load> = rows
        .iter()
        .map(|r| Load::Displacement(r.displacement_mm * 1e-3 / h))
        .collect();
    let disp = follow(sim.problem(), &loads, sim.settings(), |_| {});
    assert!(disp.failure.is_none(), "{:?}", disp.failure);
    let fscale = sim.scales().force();
    let mut unstable = 0;
    for (row, pt) in rows.iter().zip(&disp.points) {
        let fd = pt.force * fscale;
        assert!(
            (fd - row.force_n).abs() < 1e-6 * (1.0 + row.force_n.abs()),
            "δ = {} mm: force control {} N, displacement control {fd} N",
            row.displacement_mm,
            row.force_n
        );
        // one negative eigenvalue exactly where the tangent stiffness is negative
        let k = row.stiffness_n_per_mm;
        if k.abs() > 1e-4 {
            assert_eq!(
                row.negative_eigenvalues,
                i64::from(k < 0.0),
                "δ = {} mm, k = {k}",
                row.displacement_mm
            );
        }
        unstable += usize::from(row.negative_eigenvalues == 1);
    }
    assert!(
        unstable >= 2,
        "the unstable branch is traced: {unstable} levels"
    );
}

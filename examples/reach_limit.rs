//! The compressive limits of the paper mesh (issue 14, item 13), two studies:
//!
//! - `cargo run --profile test --example reach_limit -- range [N ...]`: the reachable
//!   height range for every end condition at N coefficients (default 23 43 83 163): the
//!   lowest height, whether it is attained, whether the search converged, its least
//!   embeddability margin and its change over the last barrier weight;
//! - `cargo run --profile test --example reach_limit -- path FINAL_MM LEVELS FROM_MM`: the
//!   clamped paper case along a displacement path to FINAL_MM in LEVELS levels, printing
//!   from FROM_MM on δ, F, E and the least embeddability margin of each equilibrium (where
//!   the end layer approaches z_v = 0), and the failure if the path stops (past the elastic
//!   limit: unreachable, naming δ*).
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::Scene;
use braidmesh::PAPER_CASE;

fn sim(text: &str, edit: impl FnOnce(&mut Scene)) -> Simulation {
    let mut s = Scene::from_toml(text, "reach_limit").expect("scene");
    edit(&mut s);
    Simulation::new(&s.resolve().expect("resolves")).expect("builds")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str).unwrap_or("range") {
        "path" => {
            let num = |k: usize| -> f64 { args[k].parse().expect("a number") };
            near_limit(num(2), num(3) as i64, num(4));
        }
        _ => {
            let ns: Vec<i64> = args
                .iter()
                .skip(2)
                .map(|a| a.parse().expect("a coefficient count"))
                .collect();
            range(if ns.is_empty() {
                vec![23, 43, 83, 163]
            } else {
                ns
            });
        }
    }
}

/// The reachable range at each coefficient count, for every end condition.
fn range(ns: Vec<i64>) {
    for ends in ["clamped", "pinned", "free", "periodic"] {
        for &n in &ns {
            if ends == "periodic" && n > 400 {
                continue;
            }
            let text = PAPER_CASE.replace("ends = \"clamped\"", &format!("ends = \"{ends}\""));
            let s = sim(&text, |s| s.discretization.coefficients = n);
            let t = std::time::Instant::now();
            let r = s.reachable();
            let (margin, _) = s.least_margin(&r.x_min);
            let mm = s.scales().length * 1e3;
            println!(
                "{ends} n={n}: min {:.9} mm attained {} converged {} margin {margin:.3e} \
                 change {:.3e} mm; max {:.6} mm ({:.2} s)",
                r.min * mm,
                r.min_attained,
                r.converged,
                r.change * mm,
                r.max * mm,
                t.elapsed().as_secs_f64()
            );
        }
    }
}

/// The path near the compressive limit: δ, F, E, the least embeddability margin.
fn near_limit(final_mm: f64, levels: i64, from_mm: f64) {
    let s = sim(PAPER_CASE, |s| {
        s.loading.final_displacement_mm = Some(final_mm);
        s.loading.levels = levels;
    });
    let mm = s.scales().length * 1e3;
    let out = s.solve_path(|pt| {
        let d = pt.displacement * mm;
        if d < from_mm {
            return;
        }
        let (margin, v) = s.least_margin(&pt.x);
        println!(
            "δ {d:.4} mm F {:.6} N E {:.8} (scaled) margin {margin:.3e} at v = {:.3} mm, {} iterations",
            pt.force * s.scales().force(),
            pt.energy,
            v * mm,
            pt.newton_iterations
        );
    });
    if let Some(e) = out.failure {
        println!("{e}");
    }
}

//! Scratch measurement of the reachable range (issue 14 item 13).
use braidmesh::io::scene::Scene;
use braidmesh::run::simulation::Simulation;
use braidmesh::PAPER_CASE;

fn set(text: &str, f: impl FnOnce(&mut Scene)) -> Simulation {
    let mut s = Scene::from_toml(text, "x").unwrap();
    f(&mut s);
    Simulation::new(&s.resolve().unwrap()).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("range");
    if mode == "path" {
        let f: f64 = args[2].parse().unwrap();
        let l: i64 = args[3].parse().unwrap();
        let from: f64 = args[4].parse().unwrap();
        near_limit(f, l, from);
    }
    if mode == "range" {
        for ends in ["clamped", "pinned", "free", "periodic"] {
            for n in [23i64, 43, 83, 163] {
                let text = PAPER_CASE.replace("ends = \"clamped\"", &format!("ends = \"{ends}\""));
                let sim = set(&text, |s| s.discretization.coefficients = n);
                let t = std::time::Instant::now();
                let r = sim.reachable();
                let p = sim.problem();
                let margin = p
                    .fields_at_quadrature(&r.x_min)
                    .iter()
                    .map(|f| p.reference.embed_margin(f[1]))
                    .fold(f64::INFINITY, f64::min);
                println!(
                    "{ends} n={n}: min {:.9} mm attained {} margin {margin:.3e} change {:.3e} mm; max {:.6} ({:.2} s)",
                    r.min * 4.0,
                    r.min_attained,
                    r.change * 4.0,
                    r.max * 4.0,
                    t.elapsed().as_secs_f64()
                );
            }
        }
    }
}

/// The path near the compressive limit: δ, F, E, the least embeddability margin.
pub fn near_limit(final_mm: f64, levels: i64, from_mm: f64) {
    let sim = set(PAPER_CASE, |s| {
        s.loading.final_displacement_mm = Some(final_mm);
        s.loading.levels = levels;
    });
    let p = sim.problem();
    let out = sim.solve_path(|pt| {
        let d = pt.displacement * 4.0;
        if d < from_mm {
            return;
        }
        let fq = p.fields_at_quadrature(&pt.x);
        let (mut mm, mut qmin) = (f64::INFINITY, 0);
        for (q, f) in fq.iter().enumerate() {
            let m = p.reference.embed_margin(f[1]);
            if m < mm {
                mm = m;
                qmin = q;
            }
        }
        let low = fq.iter().filter(|f| p.reference.embed_margin(f[1]) < 1e-3).count();
        println!(
            "δ {d:.4} F {:.6} E {:.8} margin {mm:.3e} at q {qmin} (v = {:.3} mm) points<1e-3 {low} iters {}",
            pt.force * sim.scales().force(),
            pt.energy,
            p.disc.quad[qmin].v * 4.0,
            pt.newton_iterations
        );
    });
    println!("{:?}", out.failure);
}

//! Level by level: the locked regime of a paper case with fitted lock fronts at several n,
//! against the finest run; whether each level was fitted (or fell back to the coefficient
//! bounds). Diagnostic for issue 12.
//!
//! `cargo run --profile test --example lock_front_levels -- paper_cases/paper-phifree-clamped.toml [ends] [n,n,...] [fitted|coefficient_bounds]`
use braidmesh::path::fronts::LockFront;
use braidmesh::{Scene, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let file = args.get(1).ok_or("scene file")?;
    let mut scene = Scene::from_file(std::path::Path::new(file))?;
    if let Some(e) = args.get(2) {
        scene.model.ends = match e.as_str() {
            "pinned" => braidmesh::Ends::Pinned,
            "free" => braidmesh::Ends::Free,
            _ => braidmesh::Ends::Clamped,
        };
    }
    let ns: Vec<usize> = args
        .get(3)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![43, 85, 171, 341]);
    let lf = match args.get(4).map(|s| s.as_str()) {
        Some("coefficient_bounds") => LockFront::CoefficientBounds,
        _ => LockFront::Fitted,
    };
    let tol: f64 = args.get(5).map(|s| s.parse().unwrap()).unwrap_or(1e-10);
    let mut runs = Vec::new();
    for &n in &ns {
        let mut s = scene.clone();
        s.discretization.coefficients = n as i64;
        s.discretization.lock_front = lf;
        s.solver.gradient_tolerance = tol;
        s.solver.height_tolerance = tol / 10.0;
        let sim = Simulation::new(&s.resolve()?)?;
        let t = std::time::Instant::now();
        let out = sim.run();
        eprintln!(
            "n = {n}: {} Newton, {:.2} s, failure {:?}",
            out.newton_iterations,
            t.elapsed().as_secs_f64(),
            out.failure.as_ref().map(|f| &f.message)
        );
        runs.push(out);
    }
    let r = runs.last().unwrap();
    let mm = scene.mesh.radius_mm;
    println!("level d_mm | per n: F_rel_err locked_err_mm fitted | ref F, ref locked, ref fitted");
    for k in 1..r.rows.len() {
        if r.rows[k].locked_length_mm <= 0.0
            && runs
                .iter()
                .all(|o| o.rows.get(k).map_or(true, |x| x.locked_length_mm <= 0.0))
        {
            continue;
        }
        let mut line = format!("{k:2} {:6.2} |", r.rows[k].displacement_mm);
        for o in &runs[..runs.len() - 1] {
            if let Some(row) = o.rows.get(k) {
                let fe = (row.force_n - r.rows[k].force_n) / r.rows[k].force_n;
                let le = row.locked_length_mm - r.rows[k].locked_length_mm;
                let f = if o.fitted[k].is_some() { 'F' } else { '-' };
                let fronts = |o: &braidmesh::RunResult| {
                    o.fitted[k]
                        .as_ref()
                        .and_then(|d| d.fronts)
                        .map(|f| f[1] - f[0])
                };
                let we = match (fronts(o), fronts(r)) {
                    (Some(a), Some(b)) => (a - b) * mm,
                    _ => f64::NAN,
                };
                line += &format!(" {fe:+.2e} {le:+.4} {we:+.4} {f} |");
            }
        }
        line += &format!(
            " {:.7} {:.4} {}",
            r.rows[k].force_n,
            r.rows[k].locked_length_mm,
            if r.fitted[k].is_some() { 'F' } else { '-' }
        );
        println!("{line}");
    }
    // One-sided φ_v at the fronts of the coarsest run (C⁰ junctions let it jump).
    let o = &runs[0];
    for k in 0..o.rows.len() {
        let Some(d) = &o.fitted[k] else { continue };
        let Some(f) = d.fronts else { continue };
        let pc = d.phi_coefficients(&o.states[k].x);
        let side = |s: usize, v: f64| {
            let l = d.basis.eval_in_span(s, v);
            (0..4).map(|j| l.d[1][j] * pc[l.index[j]]).sum::<f64>()
        };
        let mut line = format!("{k:2} phi_v at fronts:");
        for v in f {
            let s = d.basis.span_of(v - 1e-9);
            let (l, r) = (side(s, v), side(s + 1, v));
            line += &format!(" [{l:+.4e} | {r:+.4e}]");
        }
        println!("{line}");
    }
    Ok(())
}

//! Level by level, the locked regime of a paper case with `lock_front = "fitted"` at
//! several n against the finest of them: relative force error, locked-length error and
//! front-width error ($v_b - v_a$, mm) per level, and whether the level was fitted (`F`)
//! or stands with the uniform discretization (`-`); then the one-sided φ_v at the fronts
//! of the coarsest run. A diagnostic of issue 12 (the study only reports maxima).
//!
//! ```sh
//! cargo run --profile test --example lock_front_levels -- paper_cases/paper-phifree-clamped.toml [clamped|pinned|free] [n,n,…] [fitted|coefficient_bounds] [tol]
//! ```
use braidmesh::internals::discretization::LockFront;
use braidmesh::{Ends, RunResult, Scene, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let file = args
        .get(1)
        .ok_or("usage: lock_front_levels SCENE [ends] [n,n,…] [lock_front] [tol]")?;
    let mut scene = Scene::from_file(std::path::Path::new(file))?;
    if let Some(e) = args.get(2) {
        scene.model.ends = match e.as_str() {
            "clamped" => Ends::Clamped,
            "pinned" => Ends::Pinned,
            "free" => Ends::Free,
            other => return Err(format!("ends: {other} is not clamped, pinned or free").into()),
        };
    }
    let ns: Vec<usize> = match args.get(3) {
        Some(s) => s
            .split(',')
            .map(|x| x.parse().map_err(|e| format!("n: {x}: {e}")))
            .collect::<Result<_, _>>()?,
        None => vec![43, 85, 171, 341],
    };
    let lock_front = match args.get(4).map(|s| s.as_str()) {
        Some("coefficient_bounds") => LockFront::CoefficientBounds,
        _ => LockFront::Fitted,
    };
    let tol: f64 = match args.get(5) {
        Some(s) => s.parse().map_err(|e| format!("tol: {s}: {e}"))?,
        None => 1e-10,
    };
    let mut runs = Vec::new();
    for &n in &ns {
        let mut s = scene.clone();
        s.discretization.coefficients = n as i64;
        s.discretization.lock_front = lock_front;
        s.solver.gradient_tolerance = tol;
        s.solver.height_tolerance = tol / 10.0;
        let sim = Simulation::new(&s.resolve()?)?;
        let t = std::time::Instant::now();
        let out = sim.run();
        eprintln!(
            "n = {n}: {} Newton iterations, {:.2} s (loaded machine), failure {:?}, unfitted levels {:?}",
            out.newton_iterations,
            t.elapsed().as_secs_f64(),
            out.failure.as_ref().map(|f| &f.message),
            out.unfitted_levels
        );
        runs.push(out);
    }
    let Some(r) = runs.last() else {
        return Err("no n given".into());
    };
    let mm = scene.mesh.radius_mm;
    let width = |o: &RunResult, k: usize| {
        o.fitted[k]
            .as_ref()
            .and_then(|d| d.fronts())
            .map(|f| (f[1] - f[0]) * mm)
    };
    println!("level δ[mm] | per n: F rel. err, locked err [mm], front width err [mm], fitted | reference F [N], locked [mm], fitted");
    for k in 1..r.rows.len() {
        let locked = runs
            .iter()
            .any(|o| o.rows.get(k).is_some_and(|x| x.locked_length_mm > 0.0));
        if !locked {
            continue;
        }
        let mut line = format!("{k:2} {:6.2} |", r.rows[k].displacement_mm);
        for o in &runs[..runs.len() - 1] {
            if let Some(row) = o.rows.get(k) {
                let fe = (row.force_n - r.rows[k].force_n) / r.rows[k].force_n;
                let le = row.locked_length_mm - r.rows[k].locked_length_mm;
                let we = match (width(o, k), width(r, k)) {
                    (Some(a), Some(b)) => a - b,
                    _ => f64::NAN,
                };
                let f = if o.fitted[k].is_some() { 'F' } else { '-' };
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
    // One-sided φ_v at the fronts of the coarsest run.
    let o = &runs[0];
    for k in 0..o.rows.len() {
        let Some(d) = &o.fitted[k] else { continue };
        let (Some(f), Some(_)) = (d.fronts(), &d.phi()) else {
            continue;
        };
        let pc = d.phi_coefficients(&o.states[k].x);
        let side = |s: usize, v: f64| {
            let l = d.basis().eval_in_span(s, v);
            (0..4).map(|j| l.d[1][j] * pc[l.index[j]]).sum::<f64>()
        };
        let mut line = format!("{k:2} φ_v (scaled) left | right of each front:");
        for v in f {
            let s = d.basis().span_of(v - 1e-9 * v.abs().max(1.0));
            line += &format!(" [{:+.4e} | {:+.4e}]", side(s, v), side(s + 1, v));
        }
        println!("{line}");
    }
    Ok(())
}

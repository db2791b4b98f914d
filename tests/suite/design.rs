//! The design search finds parameters that meet a plateau target.

use crate::scratch;

use braidmesh::internals::apps::design::Design;

/// The search, not the metrics: the target is the metrics of a design evaluated by the
/// same code (θ0 = 70°, d = 0.3 mm), and the search from elsewhere must find a design that
/// meets it.
#[test]
fn design_search_recovers_a_target_it_evaluated_itself() {
    let solves = recovers_target("", "nm", 80);
    eprintln!("Nelder–Mead search: {solves} path solves");
}

/// The same with `method = "gradient"`, in at most 12 path solves.
#[test]
fn gradient_design_search_recovers_the_target_in_few_solves() {
    let solves = recovers_target("method = \"gradient\"\n", "gradient", 12);
    eprintln!("gradient search: {solves} path solves");
}

/// A gradient search over a key without exact sensitivities is refused, naming the key.
#[test]
fn gradient_search_needs_keys_with_sensitivities() {
    let d = scratch::scratch("design", "gradient-keys");
    scratch::write(
        &d,
        "base.toml",
        include_str!("../../paper_cases/paper-darboux-clamped.toml"),
    );
    let spec = r#"
name = "g"
base = "base.toml"
[target]
plateau_force_n = 1.0
plateau_width_mm = 20.0
[vary]
"output.probe_v_fraction" = { min = 0.2, max = 0.5 }
[search]
method = "gradient"
"#;
    std::fs::write(d.join("g.toml"), spec).unwrap();
    let e = Design::from_file(&d.join("g.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("search.method") && e.contains("output.probe_v_fraction"),
        "{e}"
    );
}

/// Runs the recovery search with `search_extra` in `[search]`; returns the evaluations.
fn recovers_target(search_extra: &str, tag: &str, budget: usize) -> usize {
    let d = scratch::scratch("design", tag);
    let base = include_str!("../../paper_cases/paper-darboux-clamped.toml")
        .replace("coefficients = 43", "coefficients = 21")
        .replace("levels = 41", "levels = 21");
    std::fs::write(d.join("base.toml"), base).unwrap();
    // A target taken from a known design: θ0 = 70°, d = 0.3 mm.
    let probe = r#"
name = "probe"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[target]
plateau_force_n = 1.0
plateau_width_mm = 20.0
[vary]
"mesh.braid_angle_deg" = { min = 66.0, max = 76.0, start = 70.0 }
"fiber.diameter_mm" = { min = 0.24, max = 0.34, start = 0.3 }
[search]
max_evaluations = 1
"#;
    std::fs::write(d.join("probe.toml"), probe).unwrap();
    let pd = Design::from_file(&d.join("probe.toml")).unwrap();
    let m = pd.evaluate(&[70.0, 0.3]).metrics.unwrap();
    let (f, w) = (m.plateau_mean_force_n.unwrap(), m.plateau_width_mm.unwrap());
    let spec = probe
        .replace("plateau_force_n = 1.0", &format!("plateau_force_n = {f}"))
        .replace(
            "plateau_width_mm = 20.0",
            &format!("plateau_width_mm = {w}"),
        )
        .replace("start = 70.0", "start = 73.0")
        .replace("start = 0.3 ", "start = 0.26 ")
        .replace(
            "max_evaluations = 1",
            &format!("{search_extra}max_evaluations = {budget}"),
        );
    std::fs::write(d.join("design.toml"), spec).unwrap();
    let design = Design::from_file(&d.join("design.toml")).unwrap();
    let start = design.evaluate(&[73.0, 0.26]).misfit;
    let best = design.search().unwrap();
    assert!(
        best.misfit < 1e-2 * start,
        "misfit {} from {start}",
        best.misfit
    );
    assert!(best.misfit < 2e-3, "misfit {}", best.misfit);
    let bm = best.metrics.unwrap();
    assert!((bm.plateau_mean_force_n.unwrap() - f).abs() < 0.03 * f);
    let n = design.log.lock().unwrap().len();
    assert!(n <= budget);
    n
}

/// A budget that runs out inside a Nelder–Mead iteration (a shrink step evaluates every
/// vertex) ends the search normally: no panic, the budget respected, the best design logged.
#[test]
fn a_budget_that_runs_out_inside_an_iteration_ends_the_search() {
    let d = scratch::scratch("design", "budget");
    let base = include_str!("../../paper_cases/paper-darboux-clamped.toml")
        .replace("coefficients = 43", "coefficients = 11")
        .replace("levels = 41", "levels = 6");
    std::fs::write(d.join("base.toml"), base).unwrap();
    for (params, budgets) in [(1, [1u64, 2, 3, 5]), (2, [1, 2, 4, 7])] {
        for budget in budgets {
            let second = if params == 2 {
                "\"fiber.diameter_mm\" = { min = 0.24, max = 0.34 }\n"
            } else {
                ""
            };
            let spec = format!(
                "name = \"budget\"\nbase = \"base.toml\"\n\
                 unset = [\"mesh.theta_min_deg\", \"mesh.theta_max_deg\"]\n\
                 [target]\nplateau_force_n = 1.0\nplateau_width_mm = 20.0\n\
                 [vary]\n\"mesh.braid_angle_deg\" = {{ min = 66.0, max = 76.0 }}\n{second}\
                 [search]\nmax_evaluations = {budget}\n"
            );
            let file = d.join(format!("budget-{params}-{budget}.toml"));
            std::fs::write(&file, spec).unwrap();
            let design = Design::from_file(&file).unwrap();
            let best = design.search();
            let used = design.log.lock().unwrap().len() as u64;
            assert!(
                best.is_ok(),
                "{params} parameter(s), budget {budget}: {best:?}"
            );
            assert!(
                used >= 1 && used <= budget,
                "{used} evaluations, budget {budget}"
            );
        }
    }
}

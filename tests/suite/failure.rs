//! Solver failure and reproducibility, through the binary: a level that does not converge,
//! an unreachable level and a snap-through each stop the run with one line naming the
//! level and the reason; path.csv keeps the solved levels, run.toml records the failure,
//! no NaN is written; and two runs give identical files (except timings).

use crate::hc_common;
use hc_common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::scratch;
use scratch::{read, BIN};

const PHIFREE: &str = include_str!("../../paper_cases/paper-phifree-clamped.toml");

struct Run {
    ok: bool,
    stdout: String,
    stderr: String,
    out: PathBuf,
}

fn run(dir: &Path, name: &str, toml: &str) -> Run {
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, toml).unwrap();
    let out = dir.join(name);
    let o = Command::new(BIN)
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    Run {
        ok: o.status.success(),
        stdout: String::from_utf8_lossy(&o.stdout).into(),
        stderr: String::from_utf8_lossy(&o.stderr).into(),
        out,
    }
}

/// Checks common to every failed run; returns (levels in path.csv, run.toml).
fn failed(r: &Run, level: usize, needles: &[&str]) -> (usize, toml::Table) {
    assert!(!r.ok, "{}", r.stdout);
    let line = r.stderr.trim_end();
    assert_eq!(line.lines().count(), 1, "{line}");
    assert!(line.contains(&format!("level {level}")), "{line}");
    for n in needles {
        assert!(line.contains(n), "`{n}` not in {line}");
    }
    let path = read(&r.out.join("path.csv"));
    let rows: Vec<&str> = path.lines().skip(1).collect();
    assert_eq!(
        rows.len(),
        level,
        "path.csv keeps the levels before {level}"
    );
    for (k, row) in rows.iter().enumerate() {
        assert!(row.starts_with(&format!("{k},")));
    }
    for f in ["path.csv", "profiles.csv", "run.toml", "scene.toml"] {
        let t = read(&r.out.join(f)).to_lowercase();
        assert!(
            !t.contains("nan") && !t.contains(",inf") && !t.contains(",-inf"),
            "{f}"
        );
    }
    let meta: toml::Table = read(&r.out.join("run.toml"))
        .parse()
        .expect("run.toml is TOML");
    assert_eq!(meta["status"].as_str(), Some("failed"));
    assert_eq!(meta["levels_solved"].as_integer(), Some(level as i64));
    let failure = meta["failure"].as_str().unwrap();
    assert!(failure.contains(&format!("level {level}")), "{failure}");
    (rows.len(), meta)
}

#[test]
fn a_level_that_does_not_converge_stops_the_run() {
    let dir = scratch::scratch("fail", "no_convergence");
    let toml = with(
        PAPER,
        &[
            ("solver.max_newton_iterations", "1"),
            ("loading.levels", "5"),
        ],
    );
    let r = run(&dir, "s", &toml);
    failed(&r, 1, &["did not converge", "iterations"]);
}

#[test]
fn an_unreachable_level_stops_the_run_and_the_range_is_printed() {
    let dir = scratch::scratch("fail", "unreachable");
    let toml = with(
        PAPER,
        &[
            ("loading.final_displacement_mm", "80.0"),
            ("loading.levels", "5"),
        ],
    );
    let r = run(&dir, "s", &toml);
    assert!(r.stdout.contains("reachable heights"), "{}", r.stdout);
    let (_, meta) = failed(&r, 4, &["unreachable", "80.0"]);
    assert!(meta["failure"].as_str().unwrap().contains("unreachable"));
}

#[test]
fn a_snap_through_under_force_control_stops_the_run() {
    let dir = scratch::scratch("fail", "snap");
    let toml = with(
        &unset(PHIFREE, "loading.final_displacement_mm"),
        &[
            ("loading.control", "\"force\""),
            ("loading.final_force_n", "1.5"),
            ("loading.levels", "26"),
            ("loading.continuation", "\"levels\""),
        ],
    );
    let r = run(&dir, "s", &toml);
    failed(
        &r,
        15,
        &["snap-through", "level 14", "displacement control"],
    );
}

/// path.csv without its timing column, and run.toml without its timing line.
fn untimed(out: &Path) -> (String, String, String, String) {
    let path = read(&out.join("path.csv"));
    let header: Vec<&str> = path.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|c| *c == "solve_ms").unwrap();
    let strip = |l: &str| {
        l.split(',')
            .enumerate()
            .filter(|(i, _)| *i != col)
            .map(|(_, f)| f)
            .collect::<Vec<_>>()
            .join(",")
    };
    let path: String = path.lines().map(|l| strip(l) + "\n").collect();
    let meta: String = read(&out.join("run.toml"))
        .lines()
        .filter(|l| !l.starts_with("solve_seconds") && !l.starts_with("total_seconds"))
        .map(|l| l.to_string() + "\n")
        .collect();
    (
        path,
        read(&out.join("profiles.csv")),
        read(&out.join("scene.toml")),
        meta,
    )
}

#[test]
fn results_are_identical_bit_for_bit_from_run_to_run() {
    let dir = scratch::scratch("fail", "determinism");
    for (name, toml) in [
        ("darboux", PAPER.to_string()),
        ("phifree", PHIFREE.to_string()),
    ] {
        let a = run(&dir, &format!("{name}-a"), &toml);
        let b = run(&dir, &format!("{name}-b"), &toml);
        assert!(a.ok && b.ok, "{}{}", a.stderr, b.stderr);
        let (ua, ub) = (untimed(&a.out), untimed(&b.out));
        assert!(ua.0.lines().count() == 42);
        assert_eq!(ua.0, ub.0, "{name}: path.csv differs");
        assert_eq!(ua.1, ub.1, "{name}: profiles.csv differs");
        assert_eq!(ua.2, ub.2, "{name}: scene.toml differs");
        assert_eq!(ua.3, ub.3, "{name}: run.toml differs");
    }
    // The library too: two runs give identical states, forces and iteration counts.
    let s = sim(PHIFREE);
    let (p, q) = (run_ok(&s), run_ok(&s));
    for (a, b) in p.points.iter().zip(&q.points) {
        assert_eq!(a.x, b.x);
        assert_eq!(a.force.to_bits(), b.force.to_bits());
        assert_eq!(a.newton_iterations, b.newton_iterations);
    }
}

/// The clamped paper case at its compressive limits, through the binary. The lowest
/// admissible height (the infimum of h, from the library, where the end layers reach
/// z_v = 0; `tests/suite/hard_cases.rs` checks it against the continuum closed form) is named in
/// mm by a level just past it, which is unreachable. Short of it the elastic path ends
/// first: at 62.0 mm (32 levels) every level converges; at 65.0 mm (inside the admissible
/// range, 2.5 mm steps) the level at 62.5 mm is unreachable past the elastic limit δ*,
/// where the equilibrium's end layer folds flat (z_v → 0 with finite energy): the message
/// names δ* (located by bisection to the height tolerance), the fold and the infimum, and
/// `run.toml [reach]` holds δ* as a number.
#[test]
fn the_clamped_paper_case_at_its_compressive_limits() {
    let dir = scratch::scratch("fail", "limits");
    let s = sim(PAPER);
    let r = s.reachable();
    let h0 = s.problem().disc().basis().length();
    let mm = 4.0; // R0 = 4 mm: scaled lengths to mm
    let inf = format!("{:.6} mm", r.min * mm);

    let inside = with(
        PAPER,
        &[
            ("loading.final_displacement_mm", "62.0"),
            ("loading.levels", "32"),
        ],
    );
    let ok = run(&dir, "inside", &inside);
    assert!(ok.ok, "{}", ok.stderr);
    assert_eq!(read(&ok.out.join("path.csv")).lines().count(), 33);

    let past = (h0 - r.min + 3.0 * s.scene().height_tolerance() * h0) * mm;
    let toml = with(
        PAPER,
        &[
            ("loading.final_displacement_mm", &format!("{past:?}")),
            ("loading.levels", "2"),
        ],
    );
    let rp = run(&dir, "past", &toml);
    failed(&rp, 1, &["unreachable", &inf, "infimum"]);

    let toml = with(
        PAPER,
        &[
            ("loading.final_displacement_mm", "65.0"),
            ("loading.levels", "27"),
        ],
    );
    let rf = run(&dir, "folds", &toml);
    let (solved, meta) = failed(
        &rf,
        25,
        &[
            "unreachable",
            "elastic limit",
            "folding flat",
            "z_v → 0 at v = ",
            &inf,
        ],
    );
    assert_eq!(solved, 25);
    let reach = meta["reach"].as_table().unwrap();
    let limit = reach["elastic_limit_mm"].as_float().unwrap();
    let height = reach["elastic_limit_height_mm"].as_float().unwrap();
    assert!((limit + height - 95.0).abs() < 1e-9, "{limit} {height}");
    // between the last solved level (60 mm) and the failed one, short of the infimum
    assert!(limit > 60.0 && limit < 62.5, "{limit}");
    assert!(limit < reach["max_compression_mm"].as_float().unwrap());
    assert!(
        rf.stderr
            .contains(&format!("δ* = {limit:.6} mm (height {height:.6} mm")),
        "{}",
        rf.stderr
    );
    // the bracket: δ* + (at most one height tolerance, 9.5e-9 mm) fails
    let tol = s.scene().height_tolerance() * 95.0;
    let step: f64 = rf
        .stderr
        .split("δ* + ")
        .nth(1)
        .unwrap()
        .split(" mm fails")
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(step > 0.0 && step <= tol * 1.05, "{step} {tol}");
    // the reason is known: no hint at a wrong derivative
    assert!(!rf.stderr.contains("hint"), "{}", rf.stderr);
}

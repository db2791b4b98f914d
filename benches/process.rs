//! Whole-process cost against the path solve alone: does a run cost what its solve costs?
//!
//! Run with `cargo bench --bench process`. It measures, in one run on the same machine:
//! 1. `braidmesh run SCENE --out DIR --force` as a whole process (parse, build, solve,
//!    report, write, exit) for both paper cases, against `Simulation::solve_path` of the
//!    same scene in this process (the continuation alone, reach checks included where a
//!    level needs them);
//! 2. `braidmesh sweep sweeps/bench-1000.toml --jobs 1` per point, against the sum of the
//!    points' `solve_path` times on one thread.
//!
//! Each timing is the median of repeats (the sweep: one run each). Two baselines are
//! given for `run`: the warm path solve in this process (as `cargo bench --bench paper`
//! measures it), and the solve time that the measured process itself recorded in its
//! `run.toml` (`solve_seconds`: the same solves, cold, inside the whole run). The ratios
//! whole / solve are the figures issue 9 asks to keep at most 1.3.

use braidmesh::internals::apps::sweep::Sweep;
use braidmesh::{Scene, Simulation};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const REPEATS: usize = 21;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_braidmesh"))
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("braidmesh-bench-process-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// Median wall time of `braidmesh ARGS` (stdout discarded), in s, and the median of the
/// `solve_seconds` recorded in `run_toml` after each repeat (if given).
fn process_seconds(args: &[&str], repeats: usize, run_toml: Option<&Path>) -> (f64, f64) {
    let mut solves = Vec::new();
    let times = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            let out = Command::new(binary())
                .args(args)
                .current_dir(root())
                .output()
                .expect("braidmesh runs");
            let t = t0.elapsed().as_secs_f64();
            assert!(
                out.status.success(),
                "braidmesh {args:?} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            if let Some(f) = run_toml {
                let meta: toml::Table = std::fs::read_to_string(f)
                    .expect("run.toml")
                    .parse()
                    .expect("run.toml parses");
                solves.push(meta["solve_seconds"].as_float().expect("solve_seconds"));
            }
            t
        })
        .collect();
    let solve = if solves.is_empty() {
        f64::NAN
    } else {
        median(solves)
    };
    (median(times), solve)
}

/// Median time of the path solve alone of a scene file, in s.
fn solve_seconds(scene: &Path, repeats: usize) -> f64 {
    let s = Scene::from_file(scene).expect("scene parses");
    let sim = Simulation::new(&s.resolve().expect("scene resolves")).expect("simulation");
    let times = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            let out = sim.solve_path(|_| {});
            let t = t0.elapsed().as_secs_f64();
            assert!(out.failure.is_none());
            t
        })
        .collect();
    median(times)
}

fn main() {
    let dir = scratch();
    println!("whole process against the path solve alone (medians of {REPEATS})");
    println!(
        "{:<38} {:>11} {:>11} {:>7} {:>14} {:>7}",
        "case", "whole [ms]", "solve [ms]", "ratio", "in-run [ms]", "ratio"
    );
    for case in ["paper-darboux-clamped", "paper-phifree-clamped"] {
        let scene = root().join("paper_cases").join(format!("{case}.toml"));
        let out = dir.join(case);
        let scene_arg = scene.display().to_string();
        let out_arg = out.display().to_string();
        let (whole, in_run) = process_seconds(
            &["run", &scene_arg, "--out", &out_arg, "--force"],
            REPEATS,
            Some(&out.join("run.toml")),
        );
        let solve = solve_seconds(&scene, REPEATS);
        println!(
            "{:<38} {:>11.2} {:>11.2} {:>7.3} {:>14.2} {:>7.3}",
            format!("braidmesh run {case}"),
            whole * 1e3,
            solve * 1e3,
            whole / solve,
            in_run * 1e3,
            whole / in_run
        );
    }
    // The sweep: whole process per point against the points' solves, one thread each.
    let file = root().join("sweeps/bench-1000.toml");
    let sweep = Sweep::from_file(&file).expect("sweep file");
    let n = sweep.len();
    let mut solve = 0.0;
    for i in 0..n {
        let Ok(sim) = sweep
            .scene(i)
            .and_then(|s| s.resolve())
            .and_then(|r| Simulation::new(&r))
        else {
            continue;
        };
        let t0 = Instant::now();
        let _ = sim.solve_path(|_| {});
        solve += t0.elapsed().as_secs_f64();
    }
    let out = dir.join("sweep");
    let (file_arg, out_arg) = (file.display().to_string(), out.display().to_string());
    let (whole, _) = process_seconds(
        &[
            "sweep", &file_arg, "--out", &out_arg, "--force", "--jobs", "1",
        ],
        1,
        None,
    );
    println!(
        "{:<38} {:>11.2} {:>11.2} {:>7.3}",
        format!("braidmesh sweep bench-1000 (/point)"),
        whole * 1e3 / n as f64,
        solve * 1e3 / n as f64,
        whole / solve
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! Sweeps: shards cover the grid exactly once and merge to the full run; an interrupted
//! sweep resumes without redoing finished points; a different sweep is not mixed in.

use crate::scratch;

use braidmesh::internals::apps::sweep::{merge, run, Progress, Shard, Sweep};
use std::collections::BTreeMap;
use std::path::Path;

fn setup(name: &str) -> (scratch::Scratch, Sweep) {
    let d = scratch::scratch("sweep", name);
    let base = include_str!("../../paper_cases/paper-darboux-clamped.toml")
        .replace("coefficients = 43", "coefficients = 15")
        .replace("levels = 41", "levels = 9");
    std::fs::write(d.join("base.toml"), base).unwrap();
    let spec = r#"
name = "tiny"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[grid]
"mesh.braid_angle_deg" = { from = 68.0, to = 74.0, steps = 3 }
"model.ends" = ["clamped", "pinned"]
"#;
    std::fs::write(d.join("sweep.toml"), spec).unwrap();
    let s = Sweep::from_file(&d.join("sweep.toml")).unwrap();
    (d, s)
}

/// Rows by index, without the timing column.
fn rows(path: &Path) -> BTreeMap<usize, String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let t = header.iter().position(|c| *c == "solve_ms").unwrap();
    lines
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(t);
            (f[0].parse().unwrap(), f.join(","))
        })
        .collect()
}

fn quiet(_: Progress) {}

#[test]
fn grid_points_and_scenes() {
    let (_d, s) = setup("grid");
    assert_eq!(s.len(), 6);
    assert_eq!(s.point(0)[1].as_str(), Some("clamped"));
    assert_eq!(s.point(1)[1].as_str(), Some("pinned"));
    assert_eq!(s.point(5)[0].as_float(), Some(74.0));
    let r = s.scene(5).unwrap().resolve().unwrap();
    assert!((r.theta0().to_degrees() - 74.0).abs() < 1e-12);
    assert!(
        (r.theta_min().to_degrees() - 16.0).abs() < 1e-9,
        "θmin follows θ0 when unset"
    );
}

#[test]
fn shards_cover_the_grid_and_merge_to_the_full_run() {
    let (d, s) = setup("shard");
    let full = d.join("full");
    let rep = run(&s, &full, Shard::ALL, 2, &quiet).unwrap();
    assert_eq!(rep.computed, 6);
    let sharded = d.join("sharded");
    let mut total = 0;
    for k in 1..=4 {
        let r = run(&s, &sharded, Shard { k, n: 4 }, 1, &quiet).unwrap();
        total += r.computed;
    }
    assert_eq!(total, 6, "every point in exactly one shard");
    // merging refuses while a shard is missing
    let partial = d.join("partial");
    run(&s, &partial, Shard { k: 1, n: 2 }, 1, &quiet).unwrap();
    assert!(merge(&s, &partial)
        .unwrap_err()
        .to_string()
        .contains("no row yet"));
    let merged = merge(&s, &sharded).unwrap();
    assert_eq!(rows(&merged), rows(&full.join("points.csv")));
    let all = rows(&merged);
    assert!(all.values().all(|r| r.contains(",ok,")), "{all:?}");
}

#[test]
fn an_interrupted_sweep_resumes_without_redoing_points() {
    let (d, s) = setup("resume");
    let reference = d.join("ref");
    run(&s, &reference, Shard::ALL, 2, &quiet).unwrap();
    let out = d.join("out");
    run(&s, &out, Shard::ALL, 2, &quiet).unwrap();
    // Simulate an interruption: keep the header and 3 rows, plus half of a 4th row.
    let file = out.join("points.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept_rows: Vec<usize> = lines[1..4]
        .iter()
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let cut = format!(
        "{}\n{}",
        lines[..4].join("\n"),
        &lines[4][..lines[4].len() / 2]
    );
    std::fs::write(&file, cut).unwrap();
    let rep = run(&s, &out, Shard::ALL, 2, &quiet).unwrap();
    assert!(rep.dropped_partial_row);
    assert_eq!(rep.already_done, 3);
    assert_eq!(rep.computed, 3, "only the unfinished points are run");
    let after = std::fs::read_to_string(&file).unwrap();
    assert_eq!(after.lines().count(), 7, "header + each point once");
    for (k, l) in after.lines().skip(1).take(3).enumerate() {
        assert!(
            l.starts_with(&format!("{},", kept_rows[k])),
            "finished rows kept as they were"
        );
    }
    assert_eq!(rows(&file), rows(&reference.join("points.csv")));
    // a finished sweep resumes to nothing
    assert_eq!(run(&s, &out, Shard::ALL, 2, &quiet).unwrap().computed, 0);
}

#[test]
fn a_different_sweep_is_not_mixed_into_a_folder() {
    let (d, s) = setup("mix");
    let out = d.join("out");
    run(&s, &out, Shard::ALL, 1, &quiet).unwrap();
    let other = std::fs::read_to_string(d.join("sweep.toml"))
        .unwrap()
        .replace("steps = 3", "steps = 2");
    std::fs::write(d.join("other.toml"), other).unwrap();
    let s2 = Sweep::from_file(&d.join("other.toml")).unwrap();
    let e = run(&s2, &out, Shard::ALL, 1, &quiet).unwrap_err();
    assert!(e.to_string().contains("different sweep"), "{e}");
}

#[test]
fn a_sweep_in_memory_equals_its_points_csv() {
    let (d, s) = setup("memory");
    let out = d.join("out");
    run(&s, &out, Shard::ALL, 2, &quiet).unwrap();
    let mem = braidmesh::internals::apps::sweep::run_in_memory(&s, 2).unwrap();
    assert_eq!(mem.len(), 6);
    let text = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let mut file: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    file.sort_by_key(|f| f[0].parse::<usize>().unwrap());
    // The file writes each number to 12 significant digits, in its shortest form.
    let written = |v: f64| -> f64 { format!("{v:.11e}").parse().unwrap() };
    for (k, (p, f)) in mem.iter().zip(&file).enumerate() {
        assert_eq!(p.index, k, "index order");
        let angle: f64 = f[col("mesh.braid_angle_deg")].parse().unwrap();
        assert_eq!(Some(angle), p.values[0].as_float(), "point {k}");
        assert_eq!(f[col("model.ends")], p.values[1].as_str().unwrap());
        assert_eq!(f[col("status")], p.status);
        assert_eq!(f[col("levels_solved")], p.levels_solved.to_string());
        let force: f64 = f[col("final_force_n")].parse().unwrap();
        assert_eq!(
            Some(force),
            p.metrics.final_force_n.map(written),
            "point {k}: to the digits written"
        );
        let start: Option<f64> = f[col("plateau_start_mm")].parse().ok();
        assert_eq!(start, p.metrics.plateau_start_mm.map(written), "point {k}");
    }
}

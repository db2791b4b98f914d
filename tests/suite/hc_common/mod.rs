//! Scene builders shared by the integration tests.
#![allow(dead_code)]

use braidmesh::internals::model::energy::EnergyDensity;
use braidmesh::internals::path::continuation::{PathOutcome, PathPoint};
use braidmesh::internals::run::simulation::Simulation;
use braidmesh::internals::scene::{Resolved, Scene};

/// The paper's case (Darboux hypothesis, clamped ends, 43 coefficients, 41 levels).
pub const PAPER: &str = include_str!("../../../paper_cases/paper-darboux-clamped.toml");

/// Replace the line `key = ...` of `toml` by `key = value` (the first one), or insert it
/// after the table header `[table]` if `key` is `table.key` and absent.
pub fn set(toml: &str, key: &str, value: &str) -> String {
    let (table, name) = match key.rsplit_once('.') {
        Some((t, n)) => (Some(t), n),
        None => (None, key),
    };
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    let mut done = false;
    for line in toml.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            if !done && current.as_deref() == table && table.is_some() {
                out.push(format!("{name} = {value}"));
                done = true;
            }
            current = Some(t.trim_matches(|c| c == '[' || c == ']').to_string());
        }
        let here = current.as_deref() == table;
        if !done && here && t.split('=').next().map(str::trim) == Some(name) && t.contains('=') {
            out.push(format!("{name} = {value}"));
            done = true;
            continue;
        }
        out.push(line.to_string());
    }
    if !done {
        if current.as_deref() == table && table.is_some() {
            out.push(format!("{name} = {value}"));
        } else if let Some(t) = table {
            out.push(format!("[{t}]"));
            out.push(format!("{name} = {value}"));
        } else {
            out.insert(0, format!("{name} = {value}"));
        }
    }
    out.join("\n") + "\n"
}

/// Remove the line `key = ...` from table `table` (key given as `table.key`).
pub fn unset(toml: &str, key: &str) -> String {
    let (table, name) = key.rsplit_once('.').unwrap();
    let mut out = Vec::new();
    let mut current = String::new();
    for line in toml.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            current = t.trim_matches(|c| c == '[' || c == ']').to_string();
        }
        if current == table && t.split('=').next().map(str::trim) == Some(name) {
            continue;
        }
        out.push(line.to_string());
    }
    out.join("\n") + "\n"
}

/// Apply several `set`s.
pub fn with(toml: &str, changes: &[(&str, &str)]) -> String {
    changes
        .iter()
        .fold(toml.to_string(), |t, (k, v)| set(&t, k, v))
}

pub fn resolve(toml: &str) -> Resolved {
    Scene::from_toml(toml, "test")
        .and_then(|s| s.resolve())
        .unwrap_or_else(|e| panic!("{e}\n{toml}"))
}

pub fn sim(toml: &str) -> Simulation {
    Simulation::new(&resolve(toml)).unwrap()
}

/// θ even and φ odd about mid-height, to `tol` [rad], at 201 points.
pub fn assert_symmetric<W: EnergyDensity>(s: &Simulation<W>, pt: &PathPoint, tol: f64) {
    let p = s.problem();
    let h0 = p.disc().basis().length();
    for k in 0..=200 {
        let v = h0 * k as f64 / 200.0;
        let a = p.fields_at(&pt.x, v);
        let b = p.fields_at(&pt.x, h0 - v);
        assert!(
            (a[0] - b[0]).abs() <= tol,
            "level {}: θ not even about mid-height at v = {v}: {} vs {}",
            pt.level,
            a[0],
            b[0]
        );
        assert!(
            (a[3] + b[3]).abs() <= tol,
            "level {}: φ not odd about mid-height at v = {v}: {} vs {}",
            pt.level,
            a[3],
            b[3]
        );
    }
}

/// Every solved level is finite and symmetric.
pub fn assert_good<W: EnergyDensity>(s: &Simulation<W>, out: &PathOutcome, tol: f64) {
    for pt in &out.points {
        assert!(pt.force.is_finite() && pt.energy.is_finite() && pt.displacement.is_finite());
        assert!(pt.x.iter().all(|v| v.is_finite()));
        assert_symmetric(s, pt, tol);
    }
}

/// Run and require every level to converge.
pub fn run_ok<W: EnergyDensity>(s: &Simulation<W>) -> PathOutcome {
    let out = s.solve_path(|_| {});
    if let Some(e) = &out.failure {
        panic!("{e}");
    }
    assert_eq!(out.points.len(), s.scene().levels());
    out
}

/// Force of the last level [N].
pub fn last_force_n<W>(s: &Simulation<W>, out: &PathOutcome) -> f64 {
    out.points.last().unwrap().force * s.scales().force()
}

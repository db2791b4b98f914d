//! The one pipeline as a library user sees it: SI results, the written files equal to the
//! result, the reachable range only when needed, failures as values, no panic paths.

use braidmesh::internals::assembly::BraidProblem;
use braidmesh::internals::discretization::Discretization;
use braidmesh::internals::model::geometry::Reference;
use braidmesh::{
    run, Ends, FailureKind, LevelRow, PhiMode, Quadratic, Reach, RunOptions, Scene, Simulation,
    Stiffness, PAPER_CASE,
};

fn paper() -> Scene {
    Scene::from_toml(PAPER_CASE, "paper case").expect("the paper case parses")
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

/// The paper case in SI units: the force at 50 mm, the plateau and the lock onset, as
/// `cargo run --release` prints them (4 to 5 significant digits).
#[test]
fn paper_case_in_si_units() {
    let r = run(&paper()).expect("valid scene");
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert_eq!(r.rows.len(), 41);
    let last = r.rows.last().unwrap();
    assert!(close(last.displacement_mm, 50.0, 1e-12));
    assert!(
        close(last.force_n, 4.27870, 2e-6),
        "F(50 mm) = {}",
        last.force_n
    );
    assert!(
        close(last.locked_length_mm, 43.129, 1e-4),
        "{}",
        last.locked_length_mm
    );
    let m = r.metrics.as_ref().expect("plateau metrics");
    assert!(close(m.initial_stiffness_n_per_mm, 0.27149, 2e-5));
    assert!(close(m.plateau_start_mm.unwrap(), 13.23, 5e-4));
    assert!(close(m.plateau_end_mm.unwrap(), 34.04, 5e-4));
    assert!(close(m.plateau_mean_force_n.unwrap(), 1.2467, 5e-5));
    assert!(close(m.lock_onset_mm.unwrap(), 35.00, 5e-4));
    // the same through a column, and the nearest level
    let f = r.column("force_N").unwrap();
    assert_eq!(f.last().copied(), Some(last.force_n));
    assert_eq!(r.nearest(49.0).map(|x| x.level), Some(39));
    assert!(r.column("no_such_column").is_none());
    // profiles at the scene's six displacements, 201 points each, z(0) = 0, z(H0) = h (to the
    // quadrature error of the solver's 3-point rule per span, up to ≈ 2e-8 relative here)
    assert_eq!(r.profiles.len(), 6);
    for p in &r.profiles {
        assert_eq!(p.points.len(), 201);
        let row = &r.rows[p.level];
        assert_eq!(p.points[0].z_mm, 0.0);
        let top = p.points.last().unwrap().z_mm;
        assert!(
            close(top, row.height_mm, 1e-7),
            "{top} vs {}",
            row.height_mm
        );
    }
}

/// The exact span-by-span extremes agree with a dense sampling of the profile.
#[test]
fn exact_extremes_match_dense_sampling() {
    let mut s = paper();
    s.model.phi = PhiMode::Free;
    s.output.profile_points = 20001;
    let r = run(&s).unwrap();
    for p in &r.profiles {
        let row = &r.rows[p.level];
        let min = p
            .points
            .iter()
            .map(|q| q.theta_deg)
            .fold(f64::INFINITY, f64::min);
        let phi = p.points.iter().map(|q| q.phi_deg.abs()).fold(0.0, f64::max);
        assert!(row.min_theta_deg <= min + 1e-12 && min - row.min_theta_deg < 1e-6);
        // With fitted lock fronts φ is joined C⁰ at the fronts and its maximum can sit on
        // that corner, where dense sampling misses it to first order in the spacing
        // (4.75 µm here: 2.2e-6° seen at 50 mm); elsewhere to second order.
        let tol = if r.fitted[p.level].is_some() {
            1e-5
        } else {
            1e-6
        };
        assert!(
            row.max_abs_phi_deg >= phi - 1e-12 && row.max_abs_phi_deg - phi < tol,
            "level {}: {} vs {}",
            p.level,
            row.max_abs_phi_deg,
            phi
        );
    }
}

/// The fields of `rows` as csv writes them at full precision (ryu's shortest round trip).
fn full_fields<T: serde::Serialize>(rows: &[T]) -> Vec<Vec<String>> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(vec![]);
    for r in rows {
        w.serialize(r).unwrap();
    }
    let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
    text.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// Each field of a written table against the result's own: a float to 12 significant
/// digits (what the files write), every other field (integers, words) exactly.
fn assert_written(file: &str, name: &str, want: &[Vec<String>]) {
    let got: Vec<Vec<&str>> = file
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(got.len(), want.len(), "{name}: rows");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.len(), w.len(), "{name} row {i}");
        for (a, b) in g.iter().zip(w) {
            if b.contains(['.', 'e']) && b.parse::<f64>().is_ok() {
                let full: f64 = b.parse().unwrap();
                let rounded: f64 = format!("{full:.11e}").parse().unwrap();
                assert_eq!(
                    a.parse::<f64>().ok(),
                    Some(rounded),
                    "{name} row {i}: {a} for {b}"
                );
            } else {
                assert_eq!(a, b, "{name} row {i}");
            }
        }
    }
}

/// `path.csv` and `profiles.csv` hold the result's values: floats to 12 significant
/// digits, integers and words exactly; and they read back as the result's rows.
#[test]
fn written_files_equal_the_result() {
    let dir = std::env::temp_dir().join(format!("braidmesh-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut s = paper();
    s.loading.levels = 11;
    let r = run(&s).unwrap();
    braidmesh::internals::output::prepare_dir(&dir, braidmesh::internals::output::Overwrite::Never)
        .unwrap();
    braidmesh::internals::output::write_run(&dir, &s.with_defaults().unwrap(), &r).unwrap();
    let path = std::fs::read_to_string(dir.join("path.csv")).unwrap();
    assert_written(&path, "path.csv", &full_fields(&r.rows));
    let mut rd = csv::Reader::from_path(dir.join("path.csv")).unwrap();
    let rows: Vec<LevelRow> = rd.deserialize().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), r.rows.len());
    let want: Vec<_> = r.profiles.iter().flat_map(|p| p.points.clone()).collect();
    let profiles = std::fs::read_to_string(dir.join("profiles.csv")).unwrap();
    assert_written(&profiles, "profiles.csv", &full_fields(&want));
    let meta: toml::Table = std::fs::read_to_string(dir.join("run.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(meta["status"].as_str(), Some("complete"));
    assert_eq!(meta["levels_solved"].as_integer(), Some(11));
    assert!(meta.get("reach").is_none(), "no reach was computed");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reachable range: not computed when every level is certainly reachable, computed on
/// request, and reported (with the failing level) when a level lies beyond it.
#[test]
fn reach_only_when_needed_and_failures_are_values() {
    let mut s = paper();
    s.loading.levels = 5;
    s.loading.final_displacement_mm = Some(20.0);
    let sim = Simulation::new(&s.resolve().unwrap()).unwrap();
    assert!(sim.run().reach.is_none());
    let asked = sim.run_with(
        &RunOptions {
            reach: Reach::Always,
            ..RunOptions::default()
        },
        |_| {},
    );
    let range = asked.reach.expect("asked for");
    assert!(close(range.max_compression_mm, 65.5592, 1e-5), "{range:?}");
    assert!(!range.min_attained && range.max_attained);

    s.loading.final_displacement_mm = Some(80.0);
    let r = run(&s).unwrap();
    let f = r
        .failure
        .as_ref()
        .expect("80 mm is beyond the reachable range");
    assert_eq!((f.kind, f.level), (FailureKind::Unreachable, 4));
    assert_eq!(r.rows.len(), 4);
    assert!(r.reach.is_some());
    assert!(
        f.message.starts_with("level 4: unreachable"),
        "{}",
        f.message
    );
}

/// A problem cannot be built with bounds that make the reference infeasible: an error that
/// names the field, not a panic in the solver.
#[test]
fn inverted_bounds_are_an_error() {
    let t0 = 71f64.to_radians();
    let disc = Discretization::new(11, 3, 95.0 / 4.0, Ends::Clamped, PhiMode::Zero, t0).unwrap();
    let e = BraidProblem::new(
        Reference::new(1.0, t0),
        Stiffness { b: [1.0, 1.0, 0.7] },
        Quadratic,
        disc,
        (80f64.to_radians(), t0),
    );
    let Err(e) = e else {
        panic!("θmin > θ0 must be refused")
    };
    assert!(e.to_string().contains("mesh.theta_min_deg"), "{e}");
}

/// `theta_probe_deg` is θ at v = probe_v_fraction · H0 (0.36 · 95 mm = 34.2 mm, the
/// paper's probe): at every level with a profile it equals the profile's θ there (a grid
/// point of the 201-point profile, interpolated linearly if it were not), far from θ at the
/// ends and at mid-height once the mesh deforms.
#[test]
fn theta_probe_is_theta_at_the_probe_height() {
    let r = run(&paper()).expect("valid scene");
    let v_probe = 0.36 * 95.0;
    for p in &r.profiles {
        let row = &r.rows[p.level];
        let k = p
            .points
            .windows(2)
            .position(|w| w[0].v_mm <= v_probe && v_probe <= w[1].v_mm)
            .expect("probe inside the profile");
        let (a, b) = (&p.points[k], &p.points[k + 1]);
        let t = (v_probe - a.v_mm) / (b.v_mm - a.v_mm);
        let theta = a.theta_deg + t * (b.theta_deg - a.theta_deg);
        assert!(
            (row.theta_probe_deg - theta).abs()
                < 1e-6 * theta.abs() + 1e-3 * (b.theta_deg - a.theta_deg).abs(),
            "level {}: theta_probe_deg {} vs the profile's θ({v_probe} mm) = {theta}",
            p.level,
            row.theta_probe_deg
        );
    }
}

/// `solve_ms` is each level's solve time in milliseconds: the levels' sum is part of the
/// wall time of the whole `run` call around it (so at most that), and most of it (the rest
/// of a run, the reach, metrics and profiles, is small next to 41 solves; a 10 % floor
/// leaves room for any load). A ratio within one run, not a speed limit.
#[test]
fn solve_ms_is_the_solve_time_in_milliseconds() {
    let t = std::time::Instant::now();
    let r = run(&paper()).expect("valid scene");
    let wall_ms = t.elapsed().as_secs_f64() * 1e3;
    let solve_ms: f64 = r.rows.iter().map(|row| row.solve_ms).sum();
    assert!(
        solve_ms <= wall_ms && solve_ms >= 0.1 * wall_ms,
        "Σ solve_ms = {solve_ms} ms against the run's wall time {wall_ms} ms"
    );
}

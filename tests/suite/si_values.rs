//! SI results pinned against independent values, through the library API and through the
//! binary:
//! - periodic ends: force (N), energy and its parts (J) against the uniform-helix closed
//!   forms, with the rod stiffnesses computed here from E, d and ν;
//! - the two paper cases (φ ≡ 0 and φ free, clamped ends, n = 43): F(δ) at every level
//!   against a finely resolved run committed in `tests/data/paper_reference.csv` (written by
//!   the ignored test `write_reference`, command below), tightly before locking, and as
//!   close as n = 43 gets after;
//! - the stiffness column against the force column (Simpson's rule on k reproduces the
//!   differences of F) at every level away from the lock onset;
//! - the plateau metrics of the paper case against the same definitions evaluated here on
//!   the fine reference rows.

use braidmesh::{LevelRow, RunOptions, RunResult, Scene, Simulation, PAPER_CASE};

const PHIFREE: &str = include_str!("../../paper_cases/paper-phifree-clamped.toml");
const REFERENCE: &str = include_str!("../data/paper_reference.csv");
use crate::scratch;

fn scene(text: &str, edit: impl FnOnce(&mut Scene)) -> Scene {
    let mut s = Scene::from_toml(text, "test").expect("scene parses");
    edit(&mut s);
    s
}

fn run_rows(s: &Scene) -> RunResult {
    let r = Simulation::new(&s.resolve().expect("resolves"))
        .expect("builds")
        .run_with(
            &RunOptions {
                profiles: false,
                ..RunOptions::default()
            },
            |_| {},
        );
    assert!(r.failure.is_none(), "{:?}", r.failure);
    r
}

/// Regenerates `tests/data/paper_reference.csv`, the fine runs the paper cases are judged
/// against:
/// `cargo test --release --test suite -- --ignored --nocapture si_values::write_reference`.
/// It also prints how far n = 43 and n = 341 are from the reference (n = 683).
#[test]
#[ignore]
fn write_reference() {
    let mut out = String::from(
        "case,n,level,displacement_mm,force_N,stiffness_N_per_mm,energy_J,min_theta_deg\n",
    );
    for (case, text) in [("darboux", PAPER_CASE), ("phifree", PHIFREE)] {
        let mut runs = Vec::new();
        for n in [43i64, 341, 683] {
            let t = std::time::Instant::now();
            let r = run_rows(&scene(text, |s| s.discretization.coefficients = n));
            eprintln!("{case} n = {n}: {:.1} s", t.elapsed().as_secs_f64());
            runs.push((n, r));
        }
        let fine = &runs[2].1.rows;
        for (n, r) in &runs {
            let worst = r
                .rows
                .iter()
                .zip(fine)
                .skip(1)
                .map(|(a, b)| (a.displacement_mm, (a.force_n - b.force_n) / b.force_n))
                .collect::<Vec<_>>();
            eprintln!("{case} n = {n}: relative F error per level {worst:?}");
        }
        for (n, r) in runs.iter().skip(1) {
            out += &reference_lines(case, *n, r);
        }
    }
    // keep the rows of the other cases (`write_extension_reference`)
    for line in REFERENCE.lines().skip(1) {
        if !line.starts_with("darboux,") && !line.starts_with("phifree,") {
            out += line;
            out.push('\n');
        }
    }
    std::fs::write(reference_path(), out).unwrap();
}

fn reference_path() -> String {
    format!(
        "{}/tests/data/paper_reference.csv",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// The rows of one run in the reference file's format.
fn reference_lines(case: &str, n: i64, r: &RunResult) -> String {
    let mut out = String::new();
    for row in &r.rows {
        out += &format!(
            "{case},{n},{},{:?},{:?},{:?},{:?},{:?}\n",
            row.level,
            row.displacement_mm,
            row.force_n,
            row.stiffness_n_per_mm,
            row.energy_j,
            row.min_theta_deg
        );
    }
    out
}

/// Clamped extension: the paper case with θmax = 85° (θ0 = 71°) extended to 2 mm in
/// 0.5 mm steps, well short of its tallest shape (3.95 mm of extension).
fn extension_scene(n: i64) -> Scene {
    scene(PAPER_CASE, |s| {
        s.mesh.theta_max_deg = Some(85.0);
        s.loading.final_displacement_mm = Some(-2.0);
        s.loading.levels = 5;
        s.discretization.coefficients = n;
    })
}

/// Adds (or replaces) the clamped-extension rows `extension` of
/// `tests/data/paper_reference.csv` (n = 341 and 683), keeping the other rows:
/// `cargo test --release --test suite -- --ignored --nocapture si_values::write_extension_reference`.
/// It prints the relative force error of n = 43 and n = 341 against n = 683 per level.
#[test]
#[ignore]
fn write_extension_reference() {
    let runs: Vec<(i64, RunResult)> = [43i64, 341, 683]
        .into_iter()
        .map(|n| (n, run_rows(&extension_scene(n))))
        .collect();
    let fine = &runs[2].1.rows;
    for (n, r) in &runs {
        let rel: Vec<(f64, f64)> = r
            .rows
            .iter()
            .zip(fine)
            .skip(1)
            .map(|(a, b)| (a.displacement_mm, (a.force_n - b.force_n) / b.force_n))
            .collect();
        eprintln!("extension n = {n}: relative F error per level {rel:?}");
    }
    let mut out = String::new();
    for line in REFERENCE.lines() {
        if !line.starts_with("extension,") {
            out += line;
            out.push('\n');
        }
    }
    for (n, r) in runs.iter().skip(1) {
        out += &reference_lines("extension", *n, r);
    }
    std::fs::write(reference_path(), out).unwrap();
}

// ---- periodic ends: the uniform helix in SI units ----

/// The paper's mesh and fiber in SI units, computed here from the scene's numbers.
struct Si {
    r0: f64,
    h0: f64,
    nf: f64,
    t0: f64,
    b: [f64; 3],
}

fn paper_si() -> Si {
    let (d, e, nu): (f64, f64, f64) = (0.275e-3, 4.0e9, 0.43);
    let b1 = e * std::f64::consts::PI * d.powi(4) / 64.0;
    Si {
        r0: 4.0e-3,
        h0: 95.0e-3,
        nf: 144.0,
        t0: 71f64.to_radians(),
        b: [b1, b1, b1 / (1.0 + nu)],
    }
}

/// A uniform helix at braiding angle θ: each fiber has radius r = R0 cosθ/cosθ0, normal
/// curvature cos²θ/r and geodesic torsion sinθ cosθ/r, so the strain deviations from the
/// stress-free helix (Eq. 28) are Δu2 = cosθ0 (cosθ0 − cosθ)/R0 and
/// Δu3 = cosθ0 (sinθ − sinθ0)/R0, and Δu1 = 0. With W = Σ ½ Bᵢ Δuᵢ² + ¼ Cᵢ Δuᵢ⁴ the
/// energy is E = Nf H0/sinθ0 · W and, since δ = H0 (1 − sinθ/sinθ0),
/// F = dE/dδ = −(Nf/cosθ) Σ (Bᵢ Δuᵢ + Cᵢ Δuᵢ³) dΔuᵢ/dθ.
/// Returns (F in N, [bend2, twist] quadratic energy parts in J, total energy in J).
fn helix_si(m: &Si, c: [f64; 3], h: f64) -> (f64, [f64; 2], f64) {
    let th = (h / m.h0 * m.t0.sin()).asin();
    let (c0, s0) = (m.t0.cos(), m.t0.sin());
    let du2 = c0 * (c0 - th.cos()) / m.r0;
    let du3 = c0 * (th.sin() - s0) / m.r0;
    let (d2, d3) = (c0 * th.sin() / m.r0, c0 * th.cos() / m.r0);
    let len = m.nf * m.h0 / s0;
    // The density's parts: W along each strain alone, ½ Bᵢ Δuᵢ² + ¼ Cᵢ Δuᵢ⁴ (they sum to E).
    let parts = [
        len * (0.5 * m.b[1] * du2 * du2 + 0.25 * c[1] * du2.powi(4)),
        len * (0.5 * m.b[2] * du3 * du3 + 0.25 * c[2] * du3.powi(4)),
    ];
    let quartic = 0.0;
    let f = -(m.nf / th.cos())
        * ((m.b[1] * du2 + c[1] * du2.powi(3)) * d2 + (m.b[2] * du3 + c[2] * du3.powi(3)) * d3);
    (f, parts, parts[0] + parts[1] + quartic)
}

/// Every row against the helix: F to 1e-7 of the largest force (the solver's height
/// tolerance), energies to 1e-9 of their own size, bend 1 zero.
fn check_helix_rows(rows: &[LevelRow], c: [f64; 3], what: &str) {
    let m = paper_si();
    let fmax = rows.iter().map(|r| r.force_n.abs()).fold(0.0, f64::max);
    assert!(fmax > 0.1, "{what}: no load");
    for r in rows {
        assert!(
            (r.height_mm - (95.0 - r.displacement_mm)).abs() <= 1e-9 * 95.0,
            "{what}: height {} at δ = {}",
            r.height_mm,
            r.displacement_mm
        );
        let (f, parts, e) = helix_si(&m, c, r.height_mm * 1e-3);
        assert!(
            (r.force_n - f).abs() <= 1e-7 * fmax,
            "{what}, δ = {} mm: F = {} N, helix {f} N",
            r.displacement_mm,
            r.force_n
        );
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs() + 1e-18;
        assert!(
            close(r.energy_j, e),
            "{what}: E = {} J vs {e} J",
            r.energy_j
        );
        assert!(
            close(r.energy_bend2_j, parts[0]) && close(r.energy_twist_j, parts[1]),
            "{what}: parts {} {} J vs {parts:?}",
            r.energy_bend2_j,
            r.energy_twist_j
        );
        assert!(
            r.energy_bend1_j.abs() <= 1e-12 * e.abs() + 1e-18,
            "{what}: bend 1"
        );
    }
}

fn periodic_text(quartic: Option<[f64; 3]>) -> String {
    let mut t = PAPER_CASE
        .replace("ends = \"clamped\"", "ends = \"periodic\"")
        .replace("coefficients = 43", "coefficients = 12")
        .replace("levels = 41", "levels = 9")
        .replace(
            "final_displacement_mm = 50.0",
            "final_displacement_mm = 40.0",
        );
    if let Some(c) = quartic {
        t = t.replace(
            "[discretization]",
            &format!(
                "[model.superquadratic]\nquartic_nm4 = [{:?}, {:?}, {:?}]\n\n[discretization]",
                c[0], c[1], c[2]
            ),
        );
        t = t.replace(
            "ends = \"periodic\"",
            "ends = \"periodic\"\nenergy = \"superquadratic\"",
        );
    }
    t
}

/// Quartic coefficients (N m⁴) that make the quartic part of W comparable to the
/// quadratic one at δ = 40 mm (Δu ≈ 25 1/m, B ≈ 1e-6 N m²).
const QUARTIC: [f64; 3] = [1.0e-9, 2.0e-9, 3.0e-9];

#[test]
fn periodic_helix_force_and_energy_in_si_units_through_the_library() {
    for c in [None, Some(QUARTIC)] {
        let text = periodic_text(c);
        let r = run_rows(&Scene::from_toml(&text, "periodic").unwrap());
        assert_eq!(r.rows.len(), 9);
        check_helix_rows(&r.rows, c.unwrap_or([0.0; 3]), "library");
        // the quartic term is visible: F(40 mm) differs from the quadratic helix
        if let Some(q) = c {
            let last = r.rows.last().unwrap();
            let (fq, _, _) = helix_si(&paper_si(), [0.0; 3], last.height_mm * 1e-3);
            let (fc, _, _) = helix_si(&paper_si(), q, last.height_mm * 1e-3);
            assert!(
                (fc - fq).abs() > 0.1 * fq,
                "quartic too small to test: {fc} vs {fq}"
            );
        }
    }
}

/// Run `braidmesh run` on `text`; the rows of `path.csv`, `metrics.json` and the rows of
/// `profiles.csv`.
fn run_binary(
    tag: &str,
    text: &str,
) -> (
    Vec<LevelRow>,
    serde_json::Value,
    Vec<braidmesh::ProfilePoint>,
) {
    let dir = scratch::scratch("si", tag);
    scratch::write(&dir, "scene.toml", text);
    let out = dir.join("out");
    let o = scratch::bin(&dir, &["run", "scene.toml", "--out", "out"]);
    assert!(o.status.success(), "{}", scratch::text(&o).1);
    let mut rd = csv::Reader::from_path(out.join("path.csv")).unwrap();
    let rows = rd.deserialize().map(|r| r.unwrap()).collect();
    let metrics =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let mut rd = csv::Reader::from_path(out.join("profiles.csv")).unwrap();
    let profiles = rd.deserialize().map(|r| r.unwrap()).collect();
    (rows, metrics, profiles)
}

#[test]
fn periodic_helix_force_and_energy_in_si_units_through_the_binary() {
    for (tag, c) in [("quadratic", None), ("quartic", Some(QUARTIC))] {
        let (rows, _, profiles) = run_binary(tag, &periodic_text(c));
        assert_eq!(rows.len(), 9);
        check_helix_rows(&rows, c.unwrap_or([0.0; 3]), tag);
        // profiles of the uniform helix: θ from h = H0 sinθ/sinθ0, r = R0 cosθ/cosθ0, z = v h/H0
        let m = paper_si();
        assert!(profiles.len() >= 201);
        for p in &profiles {
            let h = 95.0 - p.displacement_mm;
            let th = (h / 95.0 * m.t0.sin()).asin();
            assert!((p.theta_deg - th.to_degrees()).abs() < 1e-6, "{p:?}");
            let r = 4.0 * th.cos() / m.t0.cos();
            assert!((p.r_mm - r).abs() <= 1e-8 * r, "{p:?}: r = {r} mm");
            assert!((p.z_mm - p.v_mm * h / 95.0).abs() <= 1e-8 * 95.0, "{p:?}");
        }
    }
}

// ---- the paper cases against the fine reference ----

/// One row of `tests/data/paper_reference.csv`.
#[derive(Clone, Copy, Debug, serde::Deserialize)]
struct RefRow {
    #[allow(dead_code)]
    level: usize,
    displacement_mm: f64,
    #[serde(rename = "force_N")]
    force_n: f64,
    #[serde(rename = "stiffness_N_per_mm")]
    stiffness_n_per_mm: f64,
    #[serde(rename = "energy_J")]
    energy_j: f64,
    min_theta_deg: f64,
}

/// The committed reference rows of `case` at `n` coefficients (41 levels, 0 to 50 mm).
fn reference(case: &str, n: usize) -> Vec<RefRow> {
    let rows = reference_rows(case, n);
    assert_eq!(rows.len(), 41, "{case} n = {n} in the reference");
    rows
}

/// The committed reference rows of `case` at `n` coefficients, any number of levels.
fn reference_rows(case: &str, n: usize) -> Vec<RefRow> {
    let mut rd = csv::Reader::from_reader(REFERENCE.as_bytes());
    let mut out = Vec::new();
    for rec in rd.records() {
        let rec = rec.unwrap();
        if &rec[0] == case && rec[1].parse::<usize>().unwrap() == n {
            let row: RefRow = rec
                .deserialize(Some(&csv::StringRecord::from(vec![
                    "case",
                    "n",
                    "level",
                    "displacement_mm",
                    "force_N",
                    "stiffness_N_per_mm",
                    "energy_J",
                    "min_theta_deg",
                ])))
                .unwrap();
            out.push(row);
        }
    }
    out
}

/// The finest reference run (n = 683) and the next (n = 341), for convergence.
const FINE: usize = 683;
const NEXT: usize = 341;

/// θmin of the paper cases (degrees) and the lock tolerance of `min_theta_deg` (1e-3 rad).
const THETA_MIN_DEG: f64 = 19.0;
const LOCK_TOL_DEG: f64 = 1e-3 * 180.0 / std::f64::consts::PI;

/// Before locking (the reference's min θ more than 0.5° above θmin at the level) n = 43 is
/// within 1.2e-5 of the converged force (`write_reference` prints it), so `FREE_TOL` = 2e-5,
/// which a 1e-4 scale error fails. After, the lock front sits between coefficients
/// (docs/accuracy.md) and n = 43 is within 4.5e-3 (φ ≡ 0) and 1.1e-2 (φ free) of the
/// converged force: `locked_tol`.
const FREE_TOL: f64 = 2e-5;
fn locked_tol(case: &str) -> f64 {
    if case == "darboux" {
        6e-3
    } else {
        1.5e-2
    }
}

fn is_free(r: &RefRow) -> bool {
    r.min_theta_deg > THETA_MIN_DEG + 0.5
}

/// The rows of an n = 43 run of `case` against the reference, level by level: F and E.
fn check_paper_rows(case: &str, rows: &[LevelRow], what: &str) {
    let fine = reference(case, FINE);
    let next = reference(case, NEXT);
    assert_eq!(rows.len(), fine.len(), "{what}: levels");
    let mut free = 0;
    for ((r, f), g) in rows.iter().zip(&fine).zip(&next).skip(1) {
        assert!(
            (r.displacement_mm - f.displacement_mm).abs() <= 1e-12 * 50.0,
            "{what}: level {} at δ = {}",
            r.level,
            r.displacement_mm
        );
        let tol = if is_free(f) {
            FREE_TOL
        } else {
            locked_tol(case)
        };
        free += usize::from(is_free(f));
        // the reference is converged well below the tolerance it is used with
        assert!(
            (g.force_n - f.force_n).abs() <= 0.1 * tol * f.force_n.abs(),
            "{case}: reference not converged at δ = {}: n = {NEXT} {} N, n = {FINE} {} N",
            f.displacement_mm,
            g.force_n,
            f.force_n
        );
        assert!(
            (r.force_n - f.force_n).abs() <= tol * f.force_n.abs(),
            "{what}, δ = {} mm: F = {} N, converged {} N (rel. {:.2e}, tol {tol:.0e})",
            r.displacement_mm,
            r.force_n,
            f.force_n,
            (r.force_n - f.force_n) / f.force_n
        );
        assert!(
            (r.energy_j - f.energy_j).abs() <= tol * f.energy_j.abs(),
            "{what}, δ = {} mm: E = {} J, converged {} J",
            r.displacement_mm,
            r.energy_j,
            f.energy_j
        );
    }
    assert!(free >= 20, "{what}: only {free} levels before locking");
}

/// Simpson's rule on the stiffness column reproduces the differences of the force column,
/// F(δ+h) − F(δ−h) = h/3 [k(δ−h) + 4k(δ) + k(δ+h)] + O(h⁵ k⁗), at every level whose
/// neighbours are before the lock onset (where k is smooth), to `SIMPSON_TOL` of ∫|k| dδ:
/// a wrong unit or factor of the stiffness column fails.
fn check_stiffness_column(rows: &[LevelRow], what: &str) {
    let onset = rows
        .iter()
        .position(|r| r.min_theta_deg <= THETA_MIN_DEG + 0.5)
        .unwrap_or(rows.len());
    let mut checked = 0;
    for i in 2..onset.saturating_sub(2) {
        let (a, b, c) = (&rows[i - 1], &rows[i], &rows[i + 1]);
        let h = 0.5 * (c.displacement_mm - a.displacement_mm);
        let df = c.force_n - a.force_n;
        let k: Vec<f64> = rows[i - 2..=i + 2]
            .iter()
            .map(|r| r.stiffness_n_per_mm)
            .collect();
        let simpson = h / 3.0 * (k[1] + 4.0 * k[2] + k[3]);
        // Simpson's error −h⁵ k⁗/90, with h⁴ k⁗ from the fourth difference of k
        let correction = -h / 90.0 * (k[0] - 4.0 * k[1] + 6.0 * k[2] - 4.0 * k[3] + k[4]);
        // judged against ∫|k| dδ over the two steps (ΔF itself passes through 0 where k
        // changes sign, φ free)
        let size = h / 3.0 * (k[1].abs() + 4.0 * k[2].abs() + k[3].abs());
        let residual = df - simpson - correction;
        assert!(
            residual.abs() <= SIMPSON_TOL * size + 0.5 * correction.abs(),
            "{what}, δ = {} mm: ΔF = {df} N, Simpson on k {} N (rel. {:.1e})",
            b.displacement_mm,
            simpson + correction,
            residual / size
        );
        checked += 1;
    }
    assert!(checked >= 15, "{what}: {checked} levels checked");
}
const SIMPSON_TOL: f64 = 1e-6;

/// The plateau metrics' definitions (docs/sweeps-and-design.md), written again here and
/// evaluated on the fine reference rows: k0, plateau start and end (k crossing 0.1 k0,
/// linear between levels), the mean force over the plateau (trapezoids, F linear between
/// levels) and the lock onset (min θ reaching θmin + 1e-3 rad, linear between levels).
struct Plateau {
    k0: f64,
    start: f64,
    end: f64,
    mean: f64,
    onset: f64,
}

fn plateau_of(rows: &[RefRow]) -> Plateau {
    let d: Vec<f64> = rows.iter().map(|r| r.displacement_mm).collect();
    let k: Vec<f64> = rows.iter().map(|r| r.stiffness_n_per_mm).collect();
    let f: Vec<f64> = rows.iter().map(|r| r.force_n).collect();
    let cross = |y: &[f64], target: f64, from: usize, below: bool| -> f64 {
        let i = (from..y.len())
            .find(|&i| (y[i] < target) == below)
            .expect("a crossing");
        d[i - 1] + (target - y[i - 1]) / (y[i] - y[i - 1]) * (d[i] - d[i - 1])
    };
    let k0 = k[0];
    let start = cross(&k, 0.1 * k0, 1, true);
    let i0 = d.iter().position(|&x| x > start).unwrap();
    let end = cross(&k, 0.1 * k0, i0, false);
    let f_at = |x: f64| {
        let i = d.iter().position(|&y| y >= x).unwrap();
        f[i - 1] + (x - d[i - 1]) / (d[i] - d[i - 1]) * (f[i] - f[i - 1])
    };
    let mut xs = vec![start];
    xs.extend(d.iter().copied().filter(|&x| x > start && x < end));
    xs.push(end);
    let integral: f64 = xs
        .windows(2)
        .map(|w| 0.5 * (w[1] - w[0]) * (f_at(w[0]) + f_at(w[1])))
        .sum();
    let th: Vec<f64> = rows.iter().map(|r| r.min_theta_deg).collect();
    let onset = cross(&th, THETA_MIN_DEG + LOCK_TOL_DEG, 1, true);
    Plateau {
        k0,
        start,
        end,
        mean: integral / (end - start),
        onset,
    }
}

/// The plateau metrics of an n = 43 run against the definitions evaluated on the fine
/// reference (`plateau_of`), each to the accuracy n = 43 has for it.
fn check_metrics(get: impl Fn(&str) -> f64, what: &str) {
    let p = plateau_of(&reference("darboux", FINE));
    for (name, want, tol) in [
        ("initial_stiffness_n_per_mm", p.k0, FREE_TOL * p.k0),
        ("plateau_start_mm", p.start, START_TOL_MM),
        ("plateau_end_mm", p.end, END_TOL_MM),
        (
            "plateau_width_mm",
            p.end - p.start,
            START_TOL_MM + END_TOL_MM,
        ),
        ("plateau_mean_force_n", p.mean, MEAN_TOL * p.mean),
        ("lock_onset_mm", p.onset, ONSET_TOL_MM),
    ] {
        let got = get(name);
        eprintln!("{what}: {name} = {got}, reference {want} (tol {tol:.1e})");
        assert!(
            (got - want).abs() <= tol,
            "{what}: {name} = {got}, reference {want} (tol {tol:.1e})"
        );
    }
}
/// What n = 43 achieves for each metric: the plateau start (a pre-lock quantity) to
/// 1.4e-4 mm; the end, where k jumps as the first coefficient locks, is 1.26 mm early (the
/// lock front is resolved to a coefficient), which takes the mean force 0.6 % low; the lock
/// onset is 0.2 mm late.
const START_TOL_MM: f64 = 1e-3;
const END_TOL_MM: f64 = 1.5;
const MEAN_TOL: f64 = 1e-2;
const ONSET_TOL_MM: f64 = 0.3;

#[test]
fn paper_cases_in_si_units_against_the_fine_reference_through_the_library() {
    for (case, text) in [("darboux", PAPER_CASE), ("phifree", PHIFREE)] {
        let r = run_rows(&scene(text, |_| {}));
        check_paper_rows(case, &r.rows, case);
        check_stiffness_column(&r.rows, case);
        if case == "darboux" {
            let m = r.metrics.expect("metrics");
            assert!(!m.plateau_open);
            check_metrics(
                |name| match name {
                    "initial_stiffness_n_per_mm" => m.initial_stiffness_n_per_mm,
                    "plateau_start_mm" => m.plateau_start_mm.unwrap(),
                    "plateau_end_mm" => m.plateau_end_mm.unwrap(),
                    "plateau_width_mm" => m.plateau_width_mm.unwrap(),
                    "plateau_mean_force_n" => m.plateau_mean_force_n.unwrap(),
                    "lock_onset_mm" => m.lock_onset_mm.unwrap(),
                    _ => unreachable!(),
                },
                "library",
            );
        }
    }
}

#[test]
fn paper_case_in_si_units_against_the_fine_reference_through_the_binary() {
    let (rows, metrics, _) = run_binary("paper", PAPER_CASE);
    check_paper_rows("darboux", &rows, "binary");
    check_stiffness_column(&rows, "binary");
    check_metrics(
        |name| {
            metrics[name]
                .as_f64()
                .unwrap_or_else(|| panic!("metrics.json: {name}"))
        },
        "binary",
    );
}

/// B2 ≠ B1 (scenes always give B1 = B2, so b2 = B2/B1 = 1 there): the energy of a uniform
/// θ field with hand-built stiffnesses against the helix closed form in scaled units
/// (R0 = 1, Nf = 1), E = H0/sinθ0 · (½ b2 Δu2² + ½ b3 Δu3²).
#[test]
fn uniform_helix_energy_with_b2_different_from_b1() {
    use braidmesh::internals::assembly::BraidProblem;
    use braidmesh::internals::discretization::Discretization;
    use braidmesh::internals::model::geometry::Reference;
    use braidmesh::{Ends, PhiMode, Quadratic, Stiffness};
    let t0 = 71f64.to_radians();
    let h0 = 95.0 / 4.0;
    let b = [1.0, 0.45, 0.7];
    let disc = Discretization::new(11, 3, h0, Ends::Periodic, PhiMode::Zero, t0).unwrap();
    let p = BraidProblem::new(
        Reference::new(1.0, t0),
        Stiffness { b },
        Quadratic,
        disc,
        (19f64.to_radians(), t0),
    )
    .unwrap();
    for deg in [25.0f64, 50.0, 70.0] {
        let th = deg.to_radians();
        let (e, _) = p.energy_and_height(&p.disc().uniform_state(th)).unwrap();
        let du2 = t0.cos() * (t0.cos() - th.cos());
        let du3 = t0.cos() * (th.sin() - t0.sin());
        let want = h0 / t0.sin() * 0.5 * (b[1] * du2 * du2 + b[2] * du3 * du3);
        assert!(
            (e - want).abs() <= 1e-12 * want,
            "θ = {deg}°: {e} vs {want}"
        );
    }
}

/// n = 43 is within 3.2e-5 of the n = 683 force at 0.5 to 2 mm of clamped extension
/// (`write_extension_reference` prints it: 1.7e-5, 2.0e-5, 2.4e-5, 3.2e-5), so
/// `EXTENSION_TOL` = 5e-5, which a 1e-4 scale error fails; n = 341 is within 6e-9 of
/// n = 683.
const EXTENSION_TOL: f64 = 5e-5;

#[test]
fn clamped_extension_in_si_units_against_the_fine_reference() {
    let fine = reference_rows("extension", FINE);
    let next = reference_rows("extension", NEXT);
    assert_eq!(fine.len(), 5, "extension rows in the reference");
    let r = run_rows(&extension_scene(43));
    assert_eq!(r.rows.len(), fine.len());
    for ((row, f), g) in r.rows.iter().zip(&fine).zip(&next).skip(1) {
        assert!((row.displacement_mm - f.displacement_mm).abs() <= 1e-12 * 95.0);
        assert!(f.force_n < 0.0, "tension under extension: {}", f.force_n);
        assert!(
            (g.force_n - f.force_n).abs() <= 0.1 * EXTENSION_TOL * f.force_n.abs(),
            "reference not converged at δ = {}",
            f.displacement_mm
        );
        assert!(
            (row.force_n - f.force_n).abs() <= EXTENSION_TOL * f.force_n.abs(),
            "δ = {} mm: F = {} N, converged {} N (rel. {:.2e})",
            row.displacement_mm,
            row.force_n,
            f.force_n,
            (row.force_n - f.force_n) / f.force_n
        );
    }
}

//! The file layer under faults, through the binary: kills of `run` and `sweep` followed by
//! a rerun or resume, injected write failures (disk full), concurrent writers, random
//! scenes, and the inputs of issue 14 that were accepted or silently wrong. Each checks:
//! no panic, no NaN written, earlier results intact, the resumed result equal to the
//! uninterrupted one.

use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use crate::scratch;

use scratch::{bin, read, sane, small, sweep_rows, text, write, BIN};

/// `path.csv` without its timing column, and no non-finite field.
fn path_rows(dir: &Path) -> Vec<String> {
    let t = read(&dir.join("path.csv"));
    let mut lines = t.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let ms = header.iter().position(|c| *c == "solve_ms").unwrap();
    lines
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            for (x, name) in f.iter().zip(&header) {
                if braidmesh::internals::run::report::PATH_TEXT_COLUMNS.contains(name) {
                    continue; // a text column (`event`)
                }
                assert!(x.parse::<f64>().is_ok_and(f64::is_finite), "{name}: {l}");
            }
            f.remove(ms);
            f.join(",")
        })
        .collect()
}

/// A run folder's files without their timings.
fn folder(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("path.csv".into(), path_rows(dir).join("\n"));
    for f in ["profiles.csv", "scene.toml", "metrics.json"] {
        m.insert(f.into(), read(&dir.join(f)));
    }
    let meta: String = read(&dir.join("run.toml"))
        .lines()
        .filter(|l| !l.starts_with("solve_seconds") && !l.starts_with("total_seconds"))
        .collect::<Vec<_>>()
        .join("\n");
    m.insert("run.toml".into(), meta);
    m
}

/// Start `braidmesh ARGS`, wait for `lines` lines of stdout, kill it.
fn kill_after_lines(dir: &Path, args: &[&str], lines: usize) {
    let mut child = Command::new(BIN)
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let mut r = BufReader::new(out);
    let mut s = String::new();
    for _ in 0..lines {
        s.clear();
        if r.read_line(&mut s).unwrap() == 0 {
            break;
        }
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// Issue 14, item 3: a killed rerun leaves the earlier results as they were and its own
/// solved levels in the working folder; the next run says where they are and gives the
/// uninterrupted result.
#[test]
fn a_killed_run_keeps_earlier_results_and_its_levels() {
    let d = scratch::scratch("faults", "kill");
    let quick = write(&d, "quick.toml", &small(5));
    let long = write(&d, "long.toml", &small(100_000));
    let o = bin(&d, &["run", "quick.toml", "--out", "out"]);
    sane(&o);
    assert!(o.status.success());
    let before = folder(&d.join("out"));
    let mut rng = rand::rngs::StdRng::seed_from_u64(14);
    for _ in 0..2 {
        kill_after_lines(
            &d,
            &["run", long.to_str().unwrap(), "--out", "out", "--force"],
            rng.random_range(4..12),
        );
        assert_eq!(folder(&d.join("out")), before, "earlier results intact");
        let work = d.join(".out.partial");
        let meta: toml::Table = read(&work.join("run.toml")).parse().unwrap();
        assert_eq!(meta["status"].as_str(), Some("running"));
        let rows = path_rows(&work);
        assert!(!rows.is_empty(), "the killed run's solved levels are kept");
        assert!(meta["levels_solved"].as_integer().unwrap() as usize <= rows.len());
        assert!(read(&work.join("scene.toml")).contains("levels = 100000"));
        // The next run moves them aside and says where.
        let o = bin(
            &d,
            &["run", quick.to_str().unwrap(), "--out", "out", "--force"],
        );
        sane(&o);
        let (out, _) = text(&o);
        assert!(
            out.contains("an interrupted run into out had solved"),
            "{out}"
        );
        assert!(out.contains(".out.interrupted"), "{out}");
        assert_eq!(
            path_rows(&d.join(".out.interrupted")).len(),
            rows.len(),
            "kept as they were"
        );
        assert_eq!(
            folder(&d.join("out")),
            before,
            "rerun equals the uninterrupted run"
        );
    }
}

/// Issue 14, item 6: a full disk leaves the earlier results intact, no temporary file,
/// and the working folder with its run.toml and path.csv.
#[test]
fn a_full_disk_leaves_earlier_results_intact() {
    let d = scratch::scratch("faults", "full");
    write(&d, "s.toml", &small(5));
    sane(&bin(&d, &["run", "s.toml", "--out", "out"]));
    let before = folder(&d.join("out"));
    for file in ["profiles.csv", "path.csv", "run.toml", "metrics.json"] {
        let o = Command::new(BIN)
            .current_dir(&d)
            .args(["run", "s.toml", "--out", "out", "--force"])
            .env("BRAIDMESH_TEST_FAIL_WRITE", file)
            .output()
            .unwrap();
        sane(&o);
        let (out, err) = text(&o);
        assert!(!o.status.success(), "{file}: {out}");
        assert!(err.contains("No space left on device"), "{file}: {err}");
        assert!(err.contains(file), "{file}: {err}");
        assert_eq!(
            folder(&d.join("out")),
            before,
            "{file}: earlier results intact"
        );
        // The working folder of a run that ended at a write error (issue 25, row 10).
        let work = d.join(".out.failed");
        let tmp: Vec<_> = std::fs::read_dir(&work)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(tmp.is_empty(), "{file}: {tmp:?}");
        if file != "run.toml" {
            assert!(work.join("run.toml").exists(), "{file}");
        }
        if file != "path.csv" && file != "run.toml" {
            assert!(work.join("path.csv").exists(), "{file}");
        }
    }
    // And without the fault, the run goes through.
    let o = bin(&d, &["run", "s.toml", "--out", "out", "--force"]);
    sane(&o);
    assert!(o.status.success());
    assert_eq!(folder(&d.join("out")), before);
}

/// Issue 14, item 2: a second writer is refused while the first holds the folder, and
/// concurrent runs into one folder leave one run's files, never a mix.
#[test]
fn concurrent_writers_never_mix_a_folder() {
    let d = scratch::scratch("faults", "concurrent");
    write(&d, "a.toml", &small(5));
    write(
        &d,
        "b.toml",
        &small(5).replace(
            "final_displacement_mm = 50.0",
            "final_displacement_mm = 30.0",
        ),
    );
    // Hold the lock as another writer would.
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(d.join(".out.lock"))
        .unwrap();
    lock.try_lock().unwrap();
    let o = bin(&d, &["run", "a.toml", "--out", "out"]);
    sane(&o);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("another braidmesh process is writing out"),
        "{err}"
    );
    assert!(!d.join("out").exists());
    drop(lock);
    for round in 0..3 {
        let spawn = |s: &str| {
            Command::new(BIN)
                .current_dir(&d)
                .args(["run", s, "--out", "out", "--force"])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn("a.toml"), spawn("b.toml"));
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        for o in [&a, &b] {
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                o.status.success() || err.contains("another braidmesh process"),
                "round {round}: {err}"
            );
        }
        assert!(a.status.success() || b.status.success());
        let scene = read(&d.join("out/scene.toml"));
        let last = path_rows(&d.join("out")).last().unwrap().clone();
        let delta: f64 = last.split(',').nth(1).unwrap().parse().unwrap();
        let want = if scene.contains("final_displacement_mm = 30.0") {
            30.0
        } else {
            50.0
        };
        assert!(
            (delta - want).abs() < 1e-6,
            "round {round}: {scene} with {last}"
        );
    }
}

fn sweep_setup(d: &Path, steps: usize) {
    write(d, "base.toml", &small(9));
    write(
        d,
        "sweep.toml",
        &format!(
            r#"
name = "faults"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[grid]
"mesh.braid_angle_deg" = {{ from = 66.0, to = 74.0, steps = {steps} }}
"model.ends" = ["clamped", "pinned"]
"#
        ),
    );
}

/// Issue 14, item 8, and kills of a sweep: a killed sweep resumes to the uninterrupted
/// result; after the base scene is edited, a resume refuses instead of mixing rows.
#[test]
fn a_killed_sweep_resumes_to_the_full_result_and_an_edited_base_is_refused() {
    let d = scratch::scratch("faults", "sweep");
    sweep_setup(&d, 12);
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "ref", "--jobs", "1"]);
    sane(&o);
    assert!(o.status.success());
    let reference = sweep_rows(&d.join("ref/points.csv"));
    assert_eq!(reference.len(), 24);
    let (out, _) = text(&o);
    assert!(out.contains(" ok, ") && out.contains("of 24 rows"), "{out}");
    let mut child = Command::new(BIN)
        .current_dir(&d)
        .args(["sweep", "sweep.toml", "--out", "out", "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let file = d.join("out/points.csv");
    for _ in 0..2000 {
        if std::fs::read_to_string(&file).is_ok_and(|t| t.lines().count() >= 4) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "out", "--jobs", "2"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(sweep_rows(&file), reference, "resumed = uninterrupted");
    // Edit the base scene: every point's scene changes.
    let base = read(&d.join("base.toml")).replace("fibers = 144", "fibers = 120");
    write(&d, "base.toml", &base);
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "out"]);
    sane(&o);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("24 of the 24 rows"), "{err}");
    assert!(err.contains("different sweep or base scene"), "{err}");
    assert_eq!(sweep_rows(&file), reference, "nothing mixed in");
}

/// Issue 14, items 1 and 17: `--merge --force` keeps the shard files and merges; the
/// metric columns of points.csv are the keys of metrics.json.
#[test]
fn merge_with_force_keeps_the_shards() {
    let d = scratch::scratch("faults", "merge");
    sweep_setup(&d, 2);
    for k in ["1/2", "2/2"] {
        sane(&bin(
            &d,
            &["sweep", "sweep.toml", "--out", "o", "--shard", k],
        ));
    }
    for _ in 0..2 {
        let o = bin(
            &d,
            &["sweep", "sweep.toml", "--out", "o", "--merge", "--force"],
        );
        sane(&o);
        assert!(o.status.success(), "{:?}", text(&o));
        assert!(d.join("o/points.shard-1-of-2.csv").exists());
    }
    let merged = sweep_rows(&d.join("o/points.csv"));
    assert_eq!(merged.len(), 4);
    let header = read(&d.join("o/points.csv"))
        .lines()
        .next()
        .unwrap()
        .to_string();
    sane(&bin(&d, &["run", "base.toml", "--out", "run"]));
    let metrics: serde_json::Value =
        serde_json::from_str(&read(&d.join("run/metrics.json"))).unwrap();
    for k in metrics.as_object().unwrap().keys() {
        if k != "fraction" && k != "levels" {
            assert!(header.split(',').any(|c| c == k), "{k} not in {header}");
        }
    }
    // Rows under the former column names still read.
    let old = "initial_stiffness_N_per_mm,plateau_mean_force_N,min_stiffness_N_per_mm,final_force_N\n1.5,2.5,0.5,3.5\n";
    let mut rdr = csv::Reader::from_reader(old.as_bytes());
    let m: braidmesh::internals::run::metrics::MetricColumns =
        rdr.deserialize().next().unwrap().unwrap();
    assert_eq!(m.plateau_mean_force_n, Some(2.5));
    assert_eq!(m.final_force_n, Some(3.5));
}

/// Issue 14, items 9, 10, 15, 16: sweeps and inputs that were accepted without a word.
#[test]
fn bad_sweeps_and_limits_are_refused_naming_the_field() {
    let d = scratch::scratch("faults", "limits");
    sweep_setup(&d, 2);
    let refused = |args: &[&str], needles: &[&str]| {
        let o = bin(&d, args);
        sane(&o);
        let (out, err) = text(&o);
        assert!(!o.status.success(), "{args:?}: {out}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
        }
    };
    let sweep = |name: &str, body: &str| {
        write(
            &d,
            name,
            &format!(
                "name = \"{}\"\nbase = \"base.toml\"\n{body}",
                name.trim_end_matches(".toml")
            ),
        );
    };
    sweep(
        "huge.toml",
        "[grid]\n\"mesh.fibers\" = { from = 2, to = 200, steps = 65536 }\n\"mesh.radius_mm\" = { from = 2, to = 5, steps = 65536 }\n\"mesh.height_mm\" = { from = 90, to = 95, steps = 65536 }\n\"fiber.diameter_mm\" = { from = 0.2, to = 0.3, steps = 65536 }\n",
    );
    refused(
        &["sweep", "huge.toml", "--out", "h"],
        &["grid", "65536 × 65536", "more than"],
    );
    sweep(
        "typo.toml",
        "[grid]\n\"mesh.braid_angel_deg\" = [60.0, 70.0]\n",
    );
    refused(
        &["sweep", "typo.toml", "--out", "t"],
        &["grid.\"mesh.braid_angel_deg\"", "braid_angel_deg"],
    );
    assert!(!d.join("t/points.csv").exists());
    write(
        &d,
        "escape.toml",
        "name = \"../../escape\"\nbase = \"base.toml\"\n[grid]\n\"mesh.fibers\" = [100]\n",
    );
    refused(&["sweep", "escape.toml"], &["`name`", "folder name"]);
    refused(
        &["sweep", "sweep.toml", "--out", "j", "--jobs", "5000"],
        &["--jobs", "at most 1024"],
    );
    let scene = |name: &str, from: &str, to: &str| {
        let t = small(3);
        assert!(t.contains(from), "{from}");
        write(&d, name, &t.replacen(from, to, 1));
    };
    scene(
        "nl.toml",
        "name = \"paper-darboux-clamped\"",
        "name = \"a\\nb\"",
    );
    refused(
        &["run", "nl.toml", "--out", "x"],
        &["`name`", "control characters"],
    );
    write(
        &d,
        "htol.toml",
        &format!("{}\n[solver]\nheight_tolerance = 1e10\n", small(3)),
    );
    refused(
        &["run", "htol.toml", "--out", "x"],
        &["solver.height_tolerance", "at most"],
    );
    scene(
        "e.toml",
        "young_modulus_gpa = 4.0",
        "young_modulus_gpa = 1e300",
    );
    refused(
        &["run", "e.toml", "--out", "x"],
        &["fiber.young_modulus_gpa", "double precision"],
    );
    for dmm in ["1e-100", "1e100"] {
        scene(
            "d.toml",
            "diameter_mm = 0.275",
            &format!("diameter_mm = {dmm}"),
        );
        refused(
            &["run", "d.toml", "--out", "x"],
            &["fiber.diameter_mm", "double precision"],
        );
    }
    scene(
        "far.toml",
        "profiles_at_mm = [0, 10, 20, 30, 40, 50]",
        "profiles_at_mm = [0, 80]",
    );
    let o = bin(&d, &["run", "far.toml", "--out", "far"]);
    sane(&o);
    let (out, _) = text(&o);
    assert!(
        out.contains("output.profiles_at_mm[1] = 80 mm is outside the solved path"),
        "{out}"
    );
}

/// Issue 14, items 4 and 17: `--force` works without `--out`, and the unloaded level is
/// written at δ = 0 exactly.
#[test]
fn force_without_out_and_an_exact_unloaded_level() {
    let d = scratch::scratch("faults", "default");
    write(&d, "s.toml", &small(3));
    std::fs::create_dir_all(d.join("results/paper-darboux-clamped/study-accuracy")).unwrap();
    let o = bin(&d, &["run", "s.toml"]);
    sane(&o);
    assert!(
        !o.status.success(),
        "a foreign folder inside is not replaced silently"
    );
    let o = bin(&d, &["run", "s.toml", "--force"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let dir = d.join("results/paper-darboux-clamped");
    assert!(
        dir.join("study-accuracy").is_dir(),
        "--force keeps other files"
    );
    let path = read(&dir.join("path.csv"));
    let level0: Vec<&str> = path.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(level0[1], "0", "{path}");
    assert_eq!(level0[2], "95", "{path}");
    let profiles = read(&dir.join("profiles.csv"));
    assert!(
        profiles.lines().nth(1).unwrap().starts_with("0,"),
        "{profiles}"
    );
    write(
        &d,
        "sw.toml",
        &small(3).replace("name = \"paper-darboux-clamped\"", "name = \"sweeps\""),
    );
    let o = bin(&d, &["run", "sw.toml"]);
    sane(&o);
    assert!(text(&o).1.contains("folder of another command"));
}

/// Issue 14, item 5: force control into tension with θmax = θ0 stops with a reason, keeps
/// the solved level and run.toml, and writes no NaN.
#[test]
fn tension_at_theta_max_stops_with_a_reason() {
    let d = scratch::scratch("faults", "tension");
    let s = small(5)
        .replace("control = \"displacement\"", "control = \"force\"")
        .replace("final_displacement_mm = 50.0", "final_force_n = -5.0");
    write(&d, "t.toml", &s);
    let o = bin(&d, &["run", "t.toml", "--out", "t"]);
    sane(&o);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("level 1: unreachable"), "{err}");
    assert!(err.contains("θmax"), "{err}");
    assert_eq!(path_rows(&d.join("t")).len(), 1);
    let meta: toml::Table = read(&d.join("t/run.toml")).parse().unwrap();
    assert_eq!(meta["status"].as_str(), Some("failed"));
    assert_eq!(meta["failure_level"].as_integer(), Some(1));
}

/// Issue 14, item 12: free ends under 2.5 N in one step is not a snap-through (the
/// path is monotone with 41 levels).
#[test]
fn one_large_force_step_with_free_ends_is_no_snap() {
    let d = scratch::scratch("faults", "snap");
    let s = small(2)
        .replace("control = \"displacement\"", "control = \"force\"")
        .replace("final_displacement_mm = 50.0", "final_force_n = 2.5")
        .replace("ends = \"clamped\"", "ends = \"free\"");
    // The level-by-level path and its snap check (the item): two levels, no snap.
    let levels = s.replace(
        "control = \"force\"",
        "control = \"force\"\ncontinuation = \"levels\"",
    );
    write(&d, "s.toml", &levels);
    let o = bin(&d, &["run", "s.toml", "--out", "s"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(path_rows(&d.join("s")).len(), 2);
    // The default, pseudo-arclength: it reaches 2.5 N in adaptive steps, with no fold.
    write(&d, "a.toml", &s);
    let o = bin(&d, &["run", "a.toml", "--out", "a"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let rows = path_rows(&d.join("a"));
    assert!(rows.len() >= 2);
    assert!(rows.iter().all(|r| !r.contains("fold")), "{rows:?}");
    let last: f64 = rows
        .last()
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!((last - 2.5).abs() < 1e-9, "final force {last}");
}

/// Random scenes: every run ends with results or one line naming the reason, never a
/// panic or a NaN; a failed run still writes its folder.
#[test]
fn random_scenes_never_panic_or_write_nan() {
    let d = scratch::scratch("faults", "random");
    let mut rng = rand::rngs::StdRng::seed_from_u64(2026);
    for k in 0..12 {
        let ends = ["clamped", "pinned", "free", "periodic"][rng.random_range(0..4)];
        let phi = ["zero", "free"][rng.random_range(0..2)];
        let t0: f64 = rng.random_range(50.0..85.0);
        let control = rng.random_bool(0.7);
        let load = if control {
            format!(
                "final_displacement_mm = {:.3}",
                rng.random_range(-20.0..80.0)
            )
        } else {
            format!("final_force_n = {:.3}", rng.random_range(-3.0..6.0))
        };
        let s = format!(
            "name = \"r{k}\"\n[mesh]\nradius_mm = {:.3}\nheight_mm = {:.3}\nfibers = {}\nbraid_angle_deg = {t0:.3}\ntheta_max_deg = {:.3}\n\
             [fiber]\ndiameter_mm = {:.3}\nyoung_modulus_gpa = {:.3}\npoisson_ratio = 0.4\n\
             [model]\nphi = \"{phi}\"\nends = \"{ends}\"\n[discretization]\ncoefficients = {}\n\
             [loading]\ncontrol = \"{}\"\n{load}\nlevels = {}\n",
            rng.random_range(2.0..8.0),
            rng.random_range(40.0..120.0),
            2 * rng.random_range(4..80),
            rng.random_range(t0..89.0),
            rng.random_range(0.1..0.5),
            rng.random_range(0.5..10.0),
            rng.random_range(7..16),
            if control { "displacement" } else { "force" },
            rng.random_range(2..8),
        );
        write(&d, &format!("r{k}.toml"), &s);
        let o = bin(
            &d,
            &["run", &format!("r{k}.toml"), "--out", &format!("r{k}")],
        );
        sane(&o);
        let out = d.join(format!("r{k}"));
        if o.status.success() || out.join("run.toml").exists() {
            let rows = path_rows(&out);
            let meta: toml::Table = read(&out.join("run.toml")).parse().unwrap();
            assert_eq!(
                meta["levels_solved"].as_integer(),
                Some(rows.len() as i64),
                "{s}"
            );
            assert_eq!(
                meta["status"].as_str(),
                Some(if o.status.success() {
                    "complete"
                } else {
                    "failed"
                }),
                "{s}"
            );
        } else {
            // Refused before solving: a scene error naming a field.
            assert!(text(&o).1.contains("scene"), "{s}\n{:?}", text(&o));
        }
    }
}

/// Issue 14, item 14: every n that validation accepts converges at the default
/// tolerances (n = 1000 with free ends here; the largest, 4096, in docs/hard-cases.md;
/// periodic ends up to 400), and n beyond is refused with the reason.
#[test]
fn the_largest_accepted_n_converges_and_beyond_is_refused() {
    let d = scratch::scratch("faults", "n");
    let s = small(3)
        .replace("coefficients = 11", "coefficients = 1000")
        .replace("ends = \"clamped\"", "ends = \"free\"");
    write(&d, "n.toml", &s);
    let o = bin(&d, &["run", "n.toml", "--out", "n"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(path_rows(&d.join("n")).len(), 3);
    for (ends, n, max) in [("clamped", 4097, "4096"), ("periodic", 401, "400")] {
        let s = small(3)
            .replace("coefficients = 11", &format!("coefficients = {n}"))
            .replace("ends = \"clamped\"", &format!("ends = \"{ends}\""));
        write(&d, "big.toml", &s);
        let o = bin(&d, &["run", "big.toml", "--out", "big"]);
        sane(&o);
        let (_, err) = text(&o);
        assert!(!o.status.success());
        assert!(err.contains("discretization.coefficients"), "{err}");
        assert!(err.contains(&format!("..={max}")), "{err}");
        assert!(
            err.contains("do not converge") || err.contains("no longer"),
            "{err}"
        );
    }
}

/// Issue 14, leftover of item 13: with θmax = θ0 the reachable range has no extension,
/// and run.toml says exactly 0 (not the rounding of the extreme search).
#[test]
fn no_extension_is_written_as_exactly_zero() {
    let d = scratch::scratch("faults", "noext");
    write(&d, "n.toml", &small(2));
    let o = bin(&d, &["run", "n.toml", "--out", "n", "--reach"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let meta: toml::Table = read(&d.join("n/run.toml")).parse().unwrap();
    let reach = meta["reach"].as_table().expect("[reach] in run.toml");
    assert_eq!(reach["max_extension_mm"].as_float(), Some(0.0), "{reach:?}");
    assert!(
        reach["max_compression_mm"].as_float().unwrap() > 50.0,
        "{reach:?}"
    );
}

/// Issue 14, leftover of item 17: `evaluations.csv` of a design uses the documented
/// column name `plateau_mean_force_n`.
#[test]
fn design_evaluations_use_the_documented_force_column() {
    let d = scratch::scratch("faults", "evalcols");
    write(&d, "base.toml", &small(11));
    let spec = r#"
name = "probe"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[target]
plateau_force_n = 1.0
plateau_width_mm = 20.0
[vary]
"mesh.braid_angle_deg" = { min = 66.0, max = 76.0, start = 70.0 }
[search]
max_evaluations = 1
"#;
    let design =
        braidmesh::internals::apps::design::Design::from_file(&write(&d, "probe.toml", spec))
            .unwrap();
    design.evaluate(&[70.0]);
    let log = braidmesh::internals::apps::design::log_csv(&design).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"plateau_mean_force_n"), "{header:?}");
    assert!(!header.contains(&"plateau_mean_force_N"), "{header:?}");
}

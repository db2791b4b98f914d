//! Issue 25, "Nothing lost, second round": the file layer tried as a hostile user would.
//! One test per row of the issue's table: `--force` on sweeps and runs, a folder whose
//! files cannot be moved or removed, concurrent designs and studies, planted symbolic
//! links, `/` and the working directory as output, unbounded inputs, a full disk,
//! duplicated rows, integer design keys, progress of the reach search, and messages.
//!
//! The binary under test is `braidmesh` of this build, or the one named by the variable
//! `BRAIDMESH_TEST_BIN` (to see these tests fail on an earlier release).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::scratch::{self, read, sane, small, sweep_rows, text, write, BIN};

/// The binary under test.
fn exe() -> String {
    std::env::var("BRAIDMESH_TEST_BIN").unwrap_or_else(|_| BIN.to_string())
}

/// `braidmesh ARGS` in `dir`, with the environment `env`.
fn cmd(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Command {
    let mut c = Command::new(exe());
    c.current_dir(dir).args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c
}

/// Run `braidmesh ARGS` in `dir` to its end.
fn bin(dir: &Path, args: &[&str]) -> Output {
    cmd(dir, args, &[]).output().unwrap()
}

/// Run `braidmesh ARGS` with the environment `env`.
fn bin_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    cmd(dir, args, env).output().unwrap()
}

/// Wait for `child` at most `limit`; killed (and `None`) if it takes longer.
fn wait_at_most(mut child: Child, limit: Duration) -> Option<Output> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// A refusal: exit 1, one line on stderr containing every needle; the stderr.
fn refused(o: &Output, needles: &[&str]) -> String {
    sane(o);
    let (out, err) = text(o);
    assert!(!o.status.success(), "accepted: {out}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    err
}

/// The names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A folder `out` with an earlier run's results, the user's `notes.txt` and a subfolder
/// `sub/` holding `analysis.ipynb`.
fn results_with_user_files(d: &Path) {
    write(d, "s.toml", &small(5));
    let o = bin(d, &["run", "s.toml", "--out", "out"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    write(&d.join("out"), "notes.txt", "my notes");
    std::fs::create_dir_all(d.join("out/sub")).unwrap();
    write(&d.join("out/sub"), "analysis.ipynb", "{}");
}

/// The user's files of [`results_with_user_files`] are in `out`, as they were.
fn user_files_in_place(d: &Path, when: &str) {
    assert_eq!(read(&d.join("out/notes.txt")), "my notes", "{when}");
    assert_eq!(read(&d.join("out/sub/analysis.ipynb")), "{}", "{when}");
}

/// A sweep `sweep.toml` over `base.toml` whose shard K/3 (K = 1, 2, 3) has 2 points of
/// `levels[K − 1]` levels each.
fn sweep_of_three_shards(d: &Path, levels: [usize; 3]) {
    write(d, "base.toml", &small(9));
    write(
        d,
        "sweep.toml",
        &format!(
            r#"
name = "shards"
base = "base.toml"
[grid]
"mesh.braid_angle_deg" = [70.0, 71.0]
"loading.levels" = [{}, {}, {}]
"#,
            levels[0], levels[1], levels[2]
        ),
    );
}

/// Data rows of a CSV file.
fn data_rows(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

/// Row 1: `sweep --force` removes only its own shard's file, under that file's lock: a
/// running shard's file is never touched (and that shard ends with all its rows), a
/// second writer of the same shard is refused, and a user's own `points-*.csv` stays.
#[test]
fn sweep_force_replaces_only_its_own_shard_file() {
    let d = scratch::scratch("lost", "sweep-force");
    sweep_of_three_shards(&d, [5, 2000, 5]);
    let o = bin(
        &d,
        &["sweep", "sweep.toml", "--out", "cc", "--shard", "1/3"],
    );
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    write(&d.join("cc"), "points-final-paper.csv", "my table\n");
    let shard2 = d.join("cc/points.shard-2-of-3.csv");
    let running = cmd(
        &d,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "cc",
            "--shard",
            "2/3",
            "--jobs",
            "1",
        ],
        &[],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let t0 = Instant::now();
    while !shard2.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(shard2.exists(), "shard 2 started");
    // Shard 1 starts over while shard 2 runs; a requeued shard 2 is refused.
    let o = bin(
        &d,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "cc",
            "--shard",
            "1/3",
            "--force",
        ],
    );
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let busy = bin(
        &d,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "cc",
            "--shard",
            "2/3",
            "--force",
        ],
    );
    refused(&busy, &["another braidmesh process is writing"]);
    assert!(shard2.exists(), "the running shard's file is kept");
    let o = wait_at_most(running, Duration::from_secs(300)).expect("shard 2 ends");
    sane(&o);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}{err}");
    assert!(
        out.contains("2 ok, 0 failed (path stopped early), 0 invalid (scene rejected) of 2 rows"),
        "{out}"
    );
    assert_eq!(data_rows(&shard2), 2, "shard 2's rows are all there");
    assert_eq!(read(&d.join("cc/points-final-paper.csv")), "my table\n");
    assert_eq!(data_rows(&d.join("cc/points.shard-1-of-3.csv")), 2);
    assert!(d.join("cc/sweep.toml").exists());
}

/// Row 2: `run --force` into a folder whose subfolder cannot be moved (a mount point,
/// injected): the user's files stay where they were, and "unchanged" is true; a commit
/// killed while it carried the user's files over is repaired by the next run.
#[test]
fn run_force_never_loses_the_users_files() {
    let d = scratch::scratch("lost", "run-force");
    results_with_user_files(&d);
    let before = read(&d.join("out/path.csv"));
    write(&d, "t.toml", &small(7));
    for round in 0..2 {
        let o = bin_env(
            &d,
            &["run", "t.toml", "--out", "out", "--force"],
            &[("BRAIDMESH_TEST_FAIL_MOVE", "sub")],
        );
        refused(&o, &["sub", "cannot carry it into the new results folder"]);
        let (out, _) = text(&o);
        assert!(out.contains("out is unchanged"), "round {round}: {out}");
        user_files_in_place(&d, "after a failed commit");
        assert_eq!(read(&d.join("out/path.csv")), before, "unchanged indeed");
    }
    // Later runs (without the fault) carry the user's files over.
    for _ in 0..2 {
        let o = bin(&d, &["run", "t.toml", "--out", "out", "--force"]);
        sane(&o);
        assert!(o.status.success(), "{:?}", text(&o));
        user_files_in_place(&d, "after a run");
    }
    assert_eq!(data_rows(&d.join("out/path.csv")), 7);
    // A commit killed after it had moved the user's files into the working folder.
    std::fs::create_dir_all(d.join(".out.partial")).unwrap();
    for n in ["notes.txt", "sub"] {
        std::fs::rename(d.join("out").join(n), d.join(".out.partial").join(n)).unwrap();
    }
    for _ in 0..3 {
        let o = bin(&d, &["run", "s.toml", "--out", "out", "--force"]);
        sane(&o);
        assert!(o.status.success(), "{:?}", text(&o));
        user_files_in_place(&d, "after the repair");
    }
}

/// Row 3: an earlier copy `.out.old` that cannot be removed after the swap: the run
/// succeeds and says so (not "unchanged"), and later runs are not stopped by it; a
/// leftover `.out.old` holding a file braidmesh did not write is kept, not deleted.
#[test]
fn an_old_copy_that_cannot_be_removed_neither_fails_nor_lies() {
    let d = scratch::scratch("lost", "old-copy");
    write(&d, "s.toml", &small(5));
    write(&d, "t.toml", &small(7));
    sane(&bin(&d, &["run", "s.toml", "--out", "out"]));
    for _ in 0..2 {
        let o = bin_env(
            &d,
            &["run", "t.toml", "--out", "out", "--force"],
            &[("BRAIDMESH_TEST_FAIL_REMOVE", ".out.old")],
        );
        sane(&o);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}{err}");
        assert!(!out.contains("unchanged"), "{out}");
        assert!(out.contains("note:"), "{out}");
        assert_eq!(data_rows(&d.join("out/path.csv")), 7, "the new results");
    }
    // A leftover copy with a file of the user's in it.
    std::fs::create_dir_all(d.join(".out.old")).unwrap();
    write(&d.join(".out.old"), "keep.txt", "mine");
    let o = bin(&d, &["run", "s.toml", "--out", "out", "--force"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(data_rows(&d.join("out/path.csv")), 5);
    let kept: Vec<PathBuf> = std::fs::read_dir(&*d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("keep.txt").exists())
        .collect();
    assert_eq!(kept.len(), 1, "keep.txt kept: {:?}", names(&d));
    assert_eq!(read(&kept[0].join("keep.txt")), "mine");
}

/// A design file over the braid angle in `[lo, hi]` with target force `force`.
fn design_file(lo: f64, hi: f64, force: f64, evals: usize) -> String {
    format!(
        r#"
name = "d"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[target]
plateau_force_n = {force}
plateau_width_mm = 20.0
[vary]
"mesh.braid_angle_deg" = {{ min = {lo}, max = {hi} }}
[search]
max_evaluations = {evals}
"#
    )
}

/// Row 4: two designs into one `--out`: one is refused with a clear message, and the
/// folder holds one design's files only; `study accuracy` holds its folder's lock.
#[test]
fn concurrent_designs_are_refused_never_mixed() {
    let d = scratch::scratch("lost", "designs");
    write(
        &d,
        "base.toml",
        &small(21).replace(
            "final_displacement_mm = 50.0",
            "final_displacement_mm = 30.0",
        ),
    );
    write(&d, "a.toml", &design_file(66.0, 68.0, 1.0, 6));
    write(&d, "b.toml", &design_file(72.0, 74.0, 2.0, 6));
    for round in 0..3 {
        let spawn = |f: &str| {
            cmd(&d, &["design", f, "--out", "o", "--force"], &[])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn("a.toml"), spawn("b.toml"));
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let ok: Vec<bool> = [&a, &b].iter().map(|o| o.status.success()).collect();
        assert_eq!(
            ok.iter().filter(|x| **x).count(),
            1,
            "round {round}: one design runs, one is refused: {:?} {:?}",
            text(&a),
            text(&b)
        );
        let loser = if ok[0] { &b } else { &a };
        refused(loser, &["another braidmesh process is writing o"]);
        let summary: toml::Table = read(&d.join("o/design.toml")).parse().unwrap();
        let force = summary["target_plateau_force_n"].as_float().unwrap();
        let angle = summary["parameters"]["mesh.braid_angle_deg"]
            .as_float()
            .unwrap();
        let scene: toml::Table = read(&d.join("o/scene.toml")).parse().unwrap();
        let used = scene["mesh"]["braid_angle_deg"].as_float().unwrap();
        assert_eq!(used, angle, "round {round}: scene.toml is the design's");
        let from_a = (66.0..=68.0).contains(&angle);
        assert_eq!(from_a, force == 1.0, "round {round}: {angle} with {force}");
        assert_eq!(ok[0], from_a, "round {round}: the winner's files");
    }
    // `study accuracy` takes the lock of its folder.
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(d.join(".st.lock"))
        .unwrap();
    lock.try_lock().unwrap();
    let child = cmd(&d, &["study", "accuracy", "base.toml", "--out", "st"], &[])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_at_most(child, Duration::from_secs(30)).expect("refused at once");
    refused(&o, &["another braidmesh process is writing st"]);
}

/// Row 5: a symbolic link planted as a lock file is refused, and its target untouched
/// (for a run's folder lock and a sweep's file lock).
#[test]
fn a_planted_symlink_lock_is_refused_and_its_target_untouched() {
    let d = scratch::scratch("lost", "symlink-lock");
    write(&d, "s.toml", &small(5));
    write(&d, "precious.txt", "precious");
    std::os::unix::fs::symlink(d.join("precious.txt"), d.join(".z.lock")).unwrap();
    let o = bin(&d, &["run", "s.toml", "--out", "z"]);
    refused(&o, &[".z.lock", "symbolic link"]);
    assert_eq!(read(&d.join("precious.txt")), "precious");
    assert!(!d.join("z").exists());
    sweep_of_three_shards(&d, [5, 5, 5]);
    std::fs::create_dir_all(d.join("sw")).unwrap();
    std::os::unix::fs::symlink(d.join("precious.txt"), d.join("sw/.points.csv.lock")).unwrap();
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "sw"]);
    refused(&o, &[".points.csv.lock", "symbolic link"]);
    assert_eq!(read(&d.join("precious.txt")), "precious");
    assert!(!d.join("sw/points.csv").exists());
}

/// Rows 6 and 7: `/` and the working directory (or a folder holding it) are refused as
/// output by every writing command, naming the option; nothing is written.
#[test]
fn root_and_the_working_directory_are_refused_as_output() {
    let d = scratch::scratch("lost", "root-cwd");
    write(&d, "s.toml", &small(5));
    sweep_of_three_shards(&d, [5, 5, 5]);
    write(&d, "design.toml", &design_file(66.0, 68.0, 1.0, 1));
    let sub = d.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let before = names(&d);
    let root_before: Vec<bool> = ["/points.csv", "/sweep.toml", "/.points.csv.lock"]
        .iter()
        .map(|p| Path::new(p).exists())
        .collect();
    let commands: [&[&str]; 4] = [
        &["run", "s.toml", "--force"],
        &["sweep", "sweep.toml", "--force"],
        &["design", "design.toml", "--force"],
        &["study", "accuracy", "s.toml"],
    ];
    for c in commands {
        for (out, why) in [("/", "root folder"), (".", "working directory")] {
            let mut args = c.to_vec();
            args.extend(["--out", out]);
            let o = bin(&d, &args);
            refused(&o, &["option `--out`", why]);
        }
        // From a subfolder, its parent holds the working directory.
        let mut args: Vec<String> = c
            .iter()
            .map(|a| {
                if a.ends_with(".toml") {
                    format!("../{a}")
                } else {
                    a.to_string()
                }
            })
            .collect();
        args.extend(["--out".into(), d.to_string_lossy().into_owned()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&bin(&sub, &args), &["working directory"]);
    }
    assert_eq!(names(&d), before, "nothing written");
    assert!(names(&sub).is_empty());
    for (p, was) in ["/points.csv", "/sweep.toml", "/.points.csv.lock"]
        .iter()
        .zip(root_before)
    {
        if !was && Path::new(p).exists() {
            let _ = std::fs::remove_file(p);
            panic!("{p} was written");
        }
    }
}

/// Row 8: an `--out` that is a symbolic link to a folder is refused: the link stays a
/// link, and the folder it points to keeps its results.
#[test]
fn a_symlinked_out_is_refused_not_replaced() {
    let d = scratch::scratch("lost", "symlink-out");
    write(&d, "s.toml", &small(5));
    write(&d, "t.toml", &small(7));
    sane(&bin(&d, &["run", "s.toml", "--out", "real"]));
    let before = read(&d.join("real/path.csv"));
    std::os::unix::fs::symlink(d.join("real"), d.join("L")).unwrap();
    for args in [
        &["run", "t.toml", "--out", "L", "--force"][..],
        &["sweep", "sweep.toml", "--out", "L"][..],
    ] {
        if args[0] == "sweep" {
            sweep_of_three_shards(&d, [5, 5, 5]);
        }
        let o = bin(&d, args);
        refused(&o, &["option `--out`", "symbolic link"]);
        assert!(std::fs::symlink_metadata(d.join("L"))
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(read(&d.join("real/path.csv")), before);
        assert!(!d.join("real/points.csv").exists());
    }
}

/// Row 9: input files are read up to a limit: `run /dev/zero` (and a design whose base
/// is `/dev/zero`) are refused at once with the limit in the message, as is a scene of
/// 5 MB.
#[test]
fn inputs_are_limited_before_they_are_read() {
    let d = scratch::scratch("lost", "limits");
    let t0 = Instant::now();
    let child = cmd(&d, &["run", "/dev/zero"], &[])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_at_most(child, Duration::from_secs(20)).expect("refused, not read for ever");
    refused(&o, &["/dev/zero", "4 MiB"]);
    assert!(t0.elapsed() < Duration::from_secs(20));
    let mut big = small(5);
    big.push_str(&format!("# {}\n", "x".repeat(5 << 20)));
    write(&d, "big.toml", &big);
    refused(&bin(&d, &["run", "big.toml"]), &["big.toml", "4 MiB"]);
    write(
        &d,
        "design.toml",
        &design_file(66.0, 68.0, 1.0, 1).replace("base.toml", "/dev/zero"),
    );
    let child = cmd(&d, &["design", "design.toml"], &[])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_at_most(child, Duration::from_secs(20)).expect("refused, not read for ever");
    refused(&o, &["/dev/zero", "4 MiB"]);
}

/// Row 10: a run that ended at a write error (disk full) is not called "interrupted" by
/// the next run; its working folder records the cause.
#[test]
fn a_full_disk_run_is_not_called_interrupted_and_its_cause_is_kept() {
    let d = scratch::scratch("lost", "full-disk");
    write(&d, "s.toml", &small(5));
    sane(&bin(&d, &["run", "s.toml", "--out", "out"]));
    let o = bin_env(
        &d,
        &["run", "s.toml", "--out", "out", "--force"],
        &[("BRAIDMESH_TEST_FAIL_WRITE", "profiles.csv")],
    );
    refused(&o, &["No space left on device", "profiles.csv"]);
    let failed = d.join(".out.failed");
    let meta: toml::Table = read(&failed.join("run.toml")).parse().unwrap();
    assert_eq!(meta["status"].as_str(), Some("write_failed"));
    assert!(meta["failure"]
        .as_str()
        .unwrap()
        .contains("No space left on device"));
    assert_eq!(data_rows(&failed.join("path.csv")), 5);
    let o = bin(&d, &["run", "s.toml", "--out", "out", "--force"]);
    sane(&o);
    let (out, _) = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(!out.contains("interrupted"), "{out}");
}

/// Row 12: a sweep's points file with a duplicated row is refused on resume and on
/// merge, naming the point; the merge refusal of a stale shard names the shard to rerun,
/// not a `--force` that does not help there (row 16).
#[test]
fn duplicated_rows_are_refused_on_resume_and_merge() {
    let d = scratch::scratch("lost", "duplicates");
    sweep_of_three_shards(&d, [5, 5, 5]);
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "one"]);
    sane(&o);
    assert!(o.status.success());
    let file = d.join("one/points.csv");
    let t = read(&file);
    let second = t.lines().nth(2).unwrap().to_string();
    let i = second.split(',').next().unwrap();
    std::fs::write(&file, format!("{t}{second}\n")).unwrap();
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "one"]);
    refused(&o, &[&format!("two rows of point {i}")]);
    for k in ["1/3", "2/3", "3/3"] {
        sane(&bin(
            &d,
            &["sweep", "sweep.toml", "--out", "sh", "--shard", k],
        ));
    }
    let s2 = d.join("sh/points.shard-2-of-3.csv");
    let t = read(&s2);
    let row = t.lines().nth(1).unwrap().to_string();
    let i = row.split(',').next().unwrap();
    std::fs::write(&s2, format!("{t}{row}\n")).unwrap();
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "sh", "--merge"]);
    refused(&o, &[&format!("two rows of point {i}")]);
    assert!(!d.join("sh/points.csv").exists());
    // A shard of another sweep: merge names the shard to rerun.
    std::fs::write(&s2, &t).unwrap();
    write(
        &d,
        "base.toml",
        &small(9).replace("fibers = 144", "fibers = 120"),
    );
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "sh", "--merge"]);
    let err = refused(&o, &["--shard 1/3 --force"]);
    assert!(!err.contains("start over with --force"), "{err}");
}

/// Row 13: a design over an integer key varies it as an integer (the values written are
/// the ones used); a `start` outside the bounds and `max_evaluations = 0` are refused as
/// field errors.
#[test]
fn design_over_an_integer_key_keeps_integers() {
    let d = scratch::scratch("lost", "integer-design");
    write(&d, "base.toml", &small(9));
    let spec = r#"
name = "fibers"
base = "base.toml"
[target]
plateau_force_n = 1.0
plateau_width_mm = 20.0
[vary]
"mesh.fibers" = { min = 90, max = 150, start = 94.4 }
[search]
max_evaluations = 5
"#;
    write(&d, "f.toml", spec);
    let o = bin(&d, &["design", "f.toml", "--out", "o"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let summary: toml::Table = read(&d.join("o/design.toml")).parse().unwrap();
    let best = summary["parameters"]["mesh.fibers"].as_integer();
    let scene: toml::Table = read(&d.join("o/scene.toml")).parse().unwrap();
    assert_eq!(best, scene["mesh"]["fibers"].as_integer(), "{summary}");
    let log = read(&d.join("o/evaluations.csv"));
    let mut rows = log.lines().skip(1);
    let first: f64 = rows
        .next()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(first, 94.0, "the start as used");
    for r in log.lines().skip(1) {
        let v: f64 = r.split(',').nth(1).unwrap().parse().unwrap();
        assert_eq!(v, v.round(), "{r}");
    }
    write(&d, "g.toml", &spec.replace("start = 94.4", "start = 200"));
    refused(
        &bin(&d, &["design", "g.toml", "--out", "g"]),
        &["vary.\"mesh.fibers\".start", "outside"],
    );
    write(
        &d,
        "h.toml",
        &spec.replace("max_evaluations = 5", "max_evaluations = 0"),
    );
    let err = refused(
        &bin(&d, &["design", "h.toml", "--out", "h"]),
        &["search.max_evaluations"],
    );
    assert!(!err.contains("did not converge"), "{err}");
}

/// Row 15: the reach search reports before it starts, on the terminal and under
/// `--trace`, not after the last level.
#[test]
fn the_reach_search_reports_progress_before_the_levels() {
    let d = scratch::scratch("lost", "reach");
    write(&d, "s.toml", &small(3));
    let o = bin(&d, &["run", "s.toml", "--out", "o", "--reach", "--trace"]);
    sane(&o);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let say = out
        .find("searching the reachable height range")
        .expect(&out);
    let header = out.find("lock [mm]").unwrap();
    assert!(say < header, "{out}");
    let start = err.find("reach: searching").expect("a trace line");
    let done = err.find("reach: heights").expect("a trace line");
    assert!(start < done);
}

/// Row 16: messages: a command-line option is named as an option, not as a scene field;
/// a scene that is not UTF-8 is refused naming the byte position.
#[test]
fn messages_name_options_and_byte_positions() {
    let d = scratch::scratch("lost", "messages");
    write(&d, "s.toml", &small(3));
    let err = refused(
        &bin(&d, &["run", "s.toml", "--out", "/"]),
        &["option `--out`"],
    );
    assert!(!err.contains("scene field"), "{err}");
    let mut bytes = small(3).into_bytes();
    let at = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    bytes.insert(at, 0xff);
    std::fs::write(d.join("bad.toml"), bytes).unwrap();
    refused(
        &bin(&d, &["run", "bad.toml"]),
        &["not UTF-8", &format!("at byte {at} (line 2)")],
    );
}

/// Row 11, the library's part: a run asked to stop ([`braidmesh::RunOptions::stop`], what
/// a Ctrl-C in Python sets) ends before its next level, keeping the levels solved, and
/// says why.
#[test]
fn a_run_asked_to_stop_ends_between_levels_with_its_levels() {
    use braidmesh::{PathErrorKind, RunOptions, Scene, Simulation, StopFlag};
    use std::sync::atomic::{AtomicBool, Ordering};
    static STOP: AtomicBool = AtomicBool::new(false);
    let scene = Scene::from_toml(&small(40), "stop").unwrap();
    let sim = Simulation::new(&scene.resolve().unwrap()).unwrap();
    let options = RunOptions {
        stop: Some(StopFlag(&STOP)),
        ..RunOptions::default()
    };
    let mut seen = 0;
    let r = sim.run_with(&options, |_| {
        seen += 1;
        if seen == 3 {
            STOP.store(true, Ordering::SeqCst);
        }
    });
    assert_eq!(r.rows.len(), 3);
    let f = r.failure.expect("stopped");
    assert_eq!(f.cause, Some(PathErrorKind::Interrupted));
    assert_eq!(f.level, 3);
    assert!(f.message.contains("interrupted"), "{}", f.message);
}

/// The stress test of the issue: the three shards of a sweep run together, are killed at
/// random moments and requeued, some with `--force`; once each has run to its end, the
/// merged table equals the unsharded run's.
#[test]
fn shards_killed_and_requeued_at_random_merge_to_the_unsharded_result() {
    use rand::{Rng, SeedableRng};
    let d = scratch::scratch("lost", "stress");
    write(&d, "base.toml", &small(9));
    write(
        &d,
        "sweep.toml",
        r#"
name = "stress"
base = "base.toml"
unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]
[grid]
"mesh.braid_angle_deg" = { from = 66.0, to = 74.0, steps = 6 }
"model.ends" = ["clamped", "pinned"]
"#,
    );
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "ref", "--jobs", "1"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    let reference = sweep_rows(&d.join("ref/points.csv"));
    assert_eq!(reference.len(), 12);
    let mut rng = rand::rngs::StdRng::seed_from_u64(25);
    let spawn = |k: usize, force: bool| {
        let shard = format!("{k}/3");
        let mut args = vec!["sweep", "sweep.toml", "--out", "st", "--shard", &shard];
        args.extend(["--jobs", "1"]);
        if force {
            args.push("--force");
        }
        cmd(&d, &args, &[])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    for round in 0..6 {
        let children: Vec<Child> = (1..=3).map(|k| spawn(k, rng.random_bool(0.3))).collect();
        std::thread::sleep(Duration::from_millis(rng.random_range(20..400)));
        for mut c in children {
            if rng.random_bool(0.7) {
                let _ = c.kill();
            }
            let o = c.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!err.contains("panicked"), "round {round}: {err}");
        }
    }
    for k in 1..=3 {
        let o = spawn(k, false).wait_with_output().unwrap();
        sane(&o);
        assert!(o.status.success(), "shard {k}: {:?}", text(&o));
    }
    let o = bin(&d, &["sweep", "sweep.toml", "--out", "st", "--merge"]);
    sane(&o);
    assert!(o.status.success(), "{:?}", text(&o));
    assert_eq!(sweep_rows(&d.join("st/points.csv")), reference);
}

//! Shared helpers of the tests that drive the `braidmesh` binary and write files: scratch
//! folders, scene files, running the binary and reading what it wrote.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test (built by cargo for the integration tests).
pub const BIN: &str = env!("CARGO_BIN_EXE_braidmesh");

/// An empty scratch folder `braidmesh-<suite>-<pid>-<tag>` in the system's temp folder
/// (emptied first, so that a rerun starts clean), removed when the returned guard is
/// dropped, unless the test is failing (then it stays for a look).
pub fn scratch(suite: &str, tag: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("braidmesh-{suite}-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// A scratch folder that removes itself on drop when the test passed (see [`scratch`]).
pub struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Write `text` to `dir/name`; the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    p
}

/// The text of a file, or a panic naming it.
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Run the binary in `dir` with `args`.
pub fn bin(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// Standard output and standard error of a finished command, as text.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

const PAPER: &str = include_str!("../../../paper_cases/paper-darboux-clamped.toml");

/// A small, fast variant of the paper case with `levels` levels.
pub fn small(levels: usize) -> String {
    PAPER
        .replace("coefficients = 43", "coefficients = 11")
        .replace("levels = 41", &format!("levels = {levels}"))
}

/// No panic, and a failure is one line on stderr.
pub fn sane(o: &Output) {
    let (out, err) = text(o);
    assert!(
        !err.contains("panicked") && !out.contains("panicked"),
        "{out}\n{err}"
    );
    assert!(matches!(o.status.code(), Some(0) | Some(1)), "{err}");
    if !o.status.success() {
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}

/// A sweep's points file by point index, each row without its timing column.
pub fn sweep_rows(path: &Path) -> std::collections::BTreeMap<usize, String> {
    let text = read(path);
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let header = rdr.headers().unwrap().clone();
    let ms = header.iter().position(|c| c == "solve_ms").unwrap();
    rdr.records()
        .map(|r| {
            let r = r.unwrap();
            let f: Vec<&str> = r
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != ms)
                .map(|(_, x)| x)
                .collect();
            (f[0].parse().unwrap(), f.join(","))
        })
        .collect()
}

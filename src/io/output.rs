//! Result folders: `path.csv`, `profiles.csv`, the resolved `scene.toml`, `run.toml`
//! (metadata) and `metrics.json` (plateau metrics). Files are written to a temporary name and renamed, so no file is ever
//! half-written; an existing folder is only replaced when the caller allows it.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The files a run writes.
pub const RUN_FILES: &[&str] = &[
    "path.csv",
    "profiles.csv",
    "scene.toml",
    "run.toml",
    "metrics.json",
];

/// What may happen to an existing, non-empty output folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overwrite {
    /// Refuse (the default for `--out DIR`).
    Never,
    /// Replace whatever run files are there (`--force`).
    Force,
    /// Replace it only if it holds nothing but an earlier run's files.
    OwnOutput,
}

/// Make sure `dir` can receive a run. Returns true if earlier output will be replaced.
pub fn prepare_dir(dir: &Path, policy: Overwrite) -> Result<bool> {
    let entries: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(Error::io(dir, e)),
    };
    let replacing = !entries.is_empty();
    if replacing {
        match policy {
            Overwrite::Force => {}
            Overwrite::Never => return Err(Error::OutputExists(dir.to_path_buf())),
            Overwrite::OwnOutput => {
                let own = entries.iter().all(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| RUN_FILES.contains(&n))
                });
                if !own {
                    return Err(Error::OutputExists(dir.to_path_buf()));
                }
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    // Probe writability now, before any solving.
    let probe = dir.join(".braidmesh-write-test");
    std::fs::write(&probe, b"").map_err(|e| Error::io(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(replacing)
}

/// Remove the run files of an earlier run in `dir` (before writing a new one).
pub fn clear_run_files(dir: &Path) -> Result<()> {
    for f in RUN_FILES {
        let p = dir.join(f);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(p, e)),
        }
    }
    Ok(())
}

/// Check that every data field of a CSV text (all lines after the header) is a finite
/// number or an integer; the error names the file, line and column.
pub fn ensure_finite_csv(name: &str, contents: &str) -> Result<()> {
    let header: Vec<&str> = contents.lines().next().unwrap_or("").split(',').collect();
    for (k, line) in contents.lines().enumerate().skip(1) {
        for (c, field) in line.split(',').enumerate() {
            let ok = field.trim().parse::<f64>().is_ok_and(f64::is_finite);
            if !ok {
                return Err(Error::NonFinite {
                    file: name.to_string(),
                    line: k + 1,
                    column: header.get(c).unwrap_or(&"?").to_string(),
                    value: field.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// The all-numeric result tables of a run, checked by [`write_atomic`].
pub const NUMERIC_CSV: &[&str] = &["path.csv", "profiles.csv"];

/// Write `contents` to `dir/name` atomically (temporary file, then rename). The result
/// tables of a run ([`NUMERIC_CSV`]) are checked first: a non-finite value is never
/// written into them.
pub fn write_atomic(dir: &Path, name: &str, contents: &str) -> Result<()> {
    if NUMERIC_CSV.contains(&name) {
        ensure_finite_csv(name, contents)?;
    }
    let tmp = dir.join(format!(".{name}.tmp"));
    let dst = dir.join(name);
    std::fs::write(&tmp, contents).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &dst).map_err(|e| Error::io(&dst, e))
}

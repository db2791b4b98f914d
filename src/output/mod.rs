//! The one writer of result files: every CSV, TOML and JSON file braidmesh writes goes
//! through serde here ([`csv_text`], [`toml_text`], [`json_text`]) and [`write_atomic`].
//!
//! A run's folder holds `path.csv`, `profiles.csv`, the resolved `scene.toml`, `run.toml`
//! (metadata) and `metrics.json` (plateau metrics), written by [`write_run`] from one
//! [`RunResult`]. Files are written to a temporary name and renamed, so no file is ever
//! half-written; an existing folder is only replaced when the caller allows it.

pub(crate) mod run_folder;

use crate::error::{Error, Result};
use crate::model::energy::DEFAULT_PARTS;
use crate::run::report::{path_columns, LevelRow, ProfilePoint, PATH_COLUMNS, PROFILE_COLUMNS};
use crate::run::{ReachableRange, RunResult};
use crate::scene::Scene;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The files a run writes.
pub(crate) const RUN_FILES: &[&str] = &[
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
pub(crate) fn clear_run_files(dir: &Path) -> Result<()> {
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
pub(crate) fn ensure_finite_csv(name: &str, contents: &str) -> Result<()> {
    let header: Vec<&str> = contents.lines().next().unwrap_or("").split(',').collect();
    for (k, line) in contents.lines().enumerate().skip(1) {
        for (c, field) in line.split(',').enumerate() {
            // Text columns (`event`) hold a word or nothing.
            let text = header
                .get(c)
                .is_some_and(|h| crate::run::report::PATH_TEXT_COLUMNS.contains(h));
            let ok = if text {
                field.chars().all(|ch| ch.is_ascii_alphabetic())
            } else {
                field.trim().parse::<f64>().is_ok_and(f64::is_finite)
            };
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
pub(crate) const NUMERIC_CSV: &[&str] = &["path.csv", "profiles.csv"];

/// Write `contents` to `dir/name` atomically (temporary file, then rename). The result
/// tables of a run (`NUMERIC_CSV`) are checked first: a non-finite value is never
/// written into them.
pub fn write_atomic(dir: &Path, name: &str, contents: &str) -> Result<()> {
    if NUMERIC_CSV.contains(&name) {
        ensure_finite_csv(name, contents)?;
    }
    write_unchecked(dir, name, contents)
}

/// [`write_atomic`] for contents already checked.
fn write_unchecked(dir: &Path, name: &str, contents: &str) -> Result<()> {
    let tmp = dir.join(format!(".{name}.tmp"));
    let dst = dir.join(name);
    std::fs::write(&tmp, contents).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &dst).map_err(|e| Error::io(&dst, e))
}

/// A CSV writer into memory that writes no header of its own (headers are written as
/// records, so that a table without rows still has one).
fn csv_writer(capacity: usize) -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::with_capacity(capacity))
}

fn csv_error(e: impl std::fmt::Display) -> Error {
    Error::Inadmissible(format!("CSV serialization: {e}"))
}

/// The CSV record of the given fields (quoted where needed), without a line end.
pub(crate) fn csv_header<S: AsRef<str>>(fields: &[S]) -> Result<String> {
    let mut w = csv_writer(0);
    w.write_record(fields.iter().map(|f| f.as_ref()))
        .map_err(csv_error)?;
    finish(w)
}

/// One serde-serialized CSV row (fields in declaration order; nested structs and
/// sequences are flattened into the row), without a line end.
pub(crate) fn csv_row<T: Serialize>(row: &T) -> Result<String> {
    let mut w = csv_writer(0);
    w.serialize(row).map_err(csv_error)?;
    finish(w)
}

fn finish(w: csv::Writer<Vec<u8>>) -> Result<String> {
    let bytes = w.into_inner().map_err(csv_error)?;
    let mut s = clean_csv(&String::from_utf8(bytes).map_err(csv_error)?)?;
    while s.ends_with(['\n', '\r']) {
        s.pop();
    }
    Ok(s)
}

/// A number as the result files write it: rounded to 12 significant digits (more than a
/// solve carries: its tolerances are 1e-9 to 1e-10 relative, and round-off in the
/// scaling back to mm and N leaves ~1e-14), then in the shortest form that reads back
/// as that value: `1.25`, not `1.2499999999999858`; `71`, not `70.99999999999999`;
/// `1.2345e-7` below 1e-5 and from 1e16; `0` for ±0. Non-finite values are written as
/// Rust writes them (`NaN`, `inf`; the run files refuse them, [`ensure_finite_csv`]).
pub(crate) fn clean_number(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    let r: f64 = format!("{v:.11e}").parse().unwrap_or(v);
    if (1e-5..1e16).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

/// Whether the field `text` is the float `v` as csv writes it (ryu's shortest form:
/// `1.0`, `1.2499999999999858`, `3.1e-8`), so neither an integer (`144`) nor text that
/// happens to parse as a number (a hexadecimal hash such as `00000000001e0000`).
fn written_float(v: f64, text: &str) -> bool {
    v.is_finite() && ryu::Buffer::new().format_finite(v) == text
}

/// A CSV text with each field that is a float as csv writes it (`1.2499999999999858`,
/// `1.0`, `3.1e-8`) rewritten by [`clean_number`]; integers, booleans, words, hashes
/// and empty fields stay as they are, and so does the quoting of text fields.
pub(crate) fn clean_csv(text: &str) -> Result<String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_writer(Vec::with_capacity(text.len()));
    for record in reader.records() {
        let record = record.map_err(csv_error)?;
        let fields = record.iter().map(|f| match f.parse::<f64>() {
            Ok(v) if written_float(v, f) => clean_number(v),
            _ => f.to_string(),
        });
        w.write_record(fields).map_err(csv_error)?;
    }
    let bytes = w.into_inner().map_err(csv_error)?;
    String::from_utf8(bytes).map_err(csv_error)
}

/// CSV text of `rows` under the header `columns` (comma-separated names; written even
/// when there are no rows), one serde-serialized row per line, floats to
/// 12 significant digits in their shortest form (`1.25`, not `1.2499999999999858`).
pub fn csv_text<T: Serialize>(columns: &str, rows: &[T]) -> Result<String> {
    let mut w = csv_writer(64 * (rows.len() + 1));
    w.write_record(columns.split(',')).map_err(csv_error)?;
    for r in rows {
        w.serialize(r).map_err(csv_error)?;
    }
    let bytes = w.into_inner().map_err(csv_error)?;
    clean_csv(&String::from_utf8(bytes).map_err(csv_error)?)
}

/// TOML text of a value.
pub(crate) fn toml_text<T: Serialize>(value: &T) -> Result<String> {
    toml::to_string(value).map_err(|e| Error::Inadmissible(format!("TOML serialization: {e}")))
}

/// Pretty JSON text of a value, with a final newline.
pub(crate) fn json_text<T: Serialize>(value: &T) -> Result<String> {
    serde_json::to_string_pretty(value)
        .map(|s| s + "\n")
        .map_err(|e| Error::Inadmissible(format!("JSON serialization: {e}")))
}

/// The contents of `run.toml`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct RunMeta {
    /// The braidmesh version that wrote the folder.
    pub braidmesh_version: String,
    /// The scene's name.
    pub scene: String,
    /// `"complete"` or `"failed"`.
    pub status: String,
    /// Levels the scene asks for.
    pub levels_requested: usize,
    /// Levels solved (rows of `path.csv`).
    pub levels_solved: usize,
    /// Newton iterations over the path.
    pub newton_iterations: u64,
    /// Wall time of the path's solves, in s.
    pub solve_seconds: f64,
    /// Wall time of the whole run (solves and reports), in s.
    pub total_seconds: f64,
    /// The problem's size and the effects simulated.
    pub problem: String,
    /// The failure message, if the path stopped early.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// The level that failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure_level: Option<usize>,
    /// The reachable range, when the run computed it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reach: Option<ReachableRange>,
}

impl RunMeta {
    /// The metadata of a run.
    pub(crate) fn of(result: &RunResult) -> Self {
        RunMeta {
            braidmesh_version: env!("CARGO_PKG_VERSION").to_string(),
            scene: result.scene.clone(),
            status: if result.failure.is_some() {
                "failed"
            } else {
                "complete"
            }
            .to_string(),
            levels_requested: result.levels_requested,
            levels_solved: result.rows.len(),
            newton_iterations: result.newton_iterations,
            solve_seconds: result.solve_seconds,
            total_seconds: result.total_seconds,
            problem: result.description.clone(),
            failure: result.failure.as_ref().map(|f| f.message.clone()),
            failure_level: result.failure.as_ref().map(|f| f.level),
            reach: result.reach,
        }
    }
}

/// The text of `path.csv`: one row per level under [`PATH_COLUMNS`] for a density with
/// the default energy parts, else with the three part columns replaced by
/// `energy_<name>_J` for each of the density's parts
/// (`crate::run::report::path_columns`).
pub fn path_csv(result: &RunResult) -> Result<String> {
    let default: Vec<String> = DEFAULT_PARTS.iter().map(|s| s.to_string()).collect();
    if result.part_names == default && result.sensitivity_keys.is_empty() {
        return csv_text::<LevelRow>(PATH_COLUMNS, &result.rows);
    }
    let mut columns = path_columns(&result.part_names);
    columns.extend(result.sensitivity_keys.iter().map(|k| k.column()));
    let first = PATH_COLUMNS
        .split(',')
        .position(|c| c == "energy_bend1_J")
        .unwrap_or(0);
    let mut w = csv_writer(64 * (result.rows.len() + 1));
    w.write_record(&columns).map_err(csv_error)?;
    for (i, (r, parts)) in result.rows.iter().zip(&result.part_energies).enumerate() {
        // The serde row (numbers only, no quoting), with the parts spliced in and the
        // sensitivities appended.
        let line = csv_row(r)?;
        let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
        fields.splice(first..first + 3, parts.iter().map(|v| clean_number(*v)));
        if let Some(s) = result.sensitivities.get(i) {
            fields.extend(s.iter().map(|v| clean_number(*v)));
        }
        w.write_record(&fields).map_err(csv_error)?;
    }
    let bytes = w.into_inner().map_err(csv_error)?;
    String::from_utf8(bytes).map_err(csv_error)
}

/// Write the result folder of a run into `dir` (which [`prepare_dir`] made ready):
/// `scene.toml` (`scene`, which should be the run's scene with every default written out,
/// [`Scene::with_defaults_of`]), `path.csv`, `profiles.csv`,
/// `metrics.json` (when the run has metrics) and `run.toml`, each atomically, after
/// removing the run files of an earlier run. The numeric tables are checked first: a
/// non-finite value is an error and nothing is replaced.
pub fn write_run(dir: &Path, scene: &Scene, result: &RunResult) -> Result<()> {
    let scene_text = toml_text(scene)?;
    let path = path_csv(result)?;
    ensure_finite_csv("path.csv", &path)?;
    let points: Vec<&ProfilePoint> = result.profiles.iter().flat_map(|p| &p.points).collect();
    let profiles = csv_text(PROFILE_COLUMNS, &points)?;
    ensure_finite_csv("profiles.csv", &profiles)?;
    let metrics = result.metrics.as_ref().map(json_text).transpose()?;
    let meta = toml_text(&RunMeta::of(result))?;
    clear_run_files(dir)?;
    write_unchecked(dir, "scene.toml", &scene_text)?;
    write_unchecked(dir, "path.csv", &path)?;
    write_unchecked(dir, "profiles.csv", &profiles)?;
    if let Some(m) = metrics {
        write_unchecked(dir, "metrics.json", &m)?;
    }
    write_unchecked(dir, "run.toml", &meta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_with_the_digits_they_carry() {
        assert_eq!(clean_number(1.2499999999999858), "1.25");
        assert_eq!(clean_number(70.99999999999999), "71");
        assert_eq!(clean_number(10.000000000000053), "10");
        assert_eq!(clean_number(0.1 + 0.2), "0.3");
        assert_eq!(clean_number(-0.0), "0");
        assert_eq!(clean_number(1.234_567_890_123_4e-7), "1.23456789012e-7");
        assert_eq!(clean_number(4.278_712_345_678_9), "4.27871234568");
        assert_eq!(clean_number(2.5e20), "2.5e20");
    }

    #[test]
    fn csv_floats_are_cleaned_and_integers_booleans_and_hashes_kept() {
        let rows = [(
            144usize,
            1.2499999999999858f64,
            true,
            "00000000001e0000",
            -3i64,
            1.0f64,
        )];
        let text = csv_text("n,d,fold,hash,k,x", &rows).unwrap();
        assert_eq!(
            text,
            "n,d,fold,hash,k,x\n144,1.25,true,00000000001e0000,-3,1\n"
        );
        // One row as the run and the sweep write it, without a line end.
        assert_eq!(
            csv_row(&(12u32, 29.580000000000002f64, "ok")).unwrap(),
            "12,29.58,ok"
        );
    }
}

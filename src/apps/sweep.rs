//! Parameter sweeps: a grid over any scene keys, run in parallel, one CSV row of plateau
//! metrics per grid point; resumable, and shardable for cluster job arrays.
//!
//! A sweep file names a base scene and the axes of the grid by their dotted scene keys:
//!
//! ```toml
//! name = "angle-diameter"
//! base = "../paper_cases/paper-darboux-clamped.toml"   # relative to this file
//!
//! unset = ["mesh.theta_min_deg", "mesh.theta_max_deg"]   # let their defaults follow θ0
//!
//! [grid]
//! "mesh.braid_angle_deg" = { from = 60.0, to = 80.0, steps = 5 }   # inclusive, equally spaced
//! "fiber.diameter_mm" = [0.2, 0.25, 0.3]                           # or explicit values
//! "model.ends" = ["clamped", "pinned"]                              # any scene key, any type
//!
//! [metrics]
//! plateau_fraction = 0.1
//! ```
//!
//! Points are numbered in row-major order (the last axis varies fastest). A point whose
//! scene is invalid, or whose path fails, gets a row with its status and message.

use super::spec::{load_base, plateau_of, read_toml, set_key, toml_number, MetricsSpec};
use crate::error::{Error, Result};
use crate::model::registry::Registry;
use crate::output::run_folder::{lock, write_file, FolderLock};
use crate::output::{csv_header, csv_row};
use crate::run::metrics::{MetricColumns, PlateauMetrics, METRIC_COLUMNS};
use crate::scene::Param;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The sweep file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Sweep name; point `i` is the scene named `{name}-{i}`.
    pub name: String,
    /// Base scene file, relative to the sweep file.
    pub base: String,
    /// `[grid]`: one axis per dotted scene key, either an array of values or
    /// `{ from, to, steps }` (inclusive, equally spaced); at least one axis.
    pub grid: toml::Table,
    /// Dotted keys removed from the base scene so that their defaults apply at every point
    /// (e.g. `mesh.theta_min_deg`, whose default 90° − θ0 follows a swept braid angle).
    #[serde(default)]
    pub unset: Vec<String>,
    /// `[metrics]`: the plateau threshold `plateau_fraction`, in (0, 1) (default 0.1,
    /// `crate::run::metrics::DEFAULT_FRACTION`).
    #[serde(default)]
    pub metrics: MetricsSpec,
}

/// The most points a sweep may have.
pub(crate) const MAX_POINTS: usize = 10_000_000;

/// The most worker threads `--jobs` may ask for.
pub(crate) const MAX_JOBS: usize = 1024;

/// The column of `points.csv` that identifies the computation behind a row: a hash of
/// the point's resolved scene and of the metric settings ([`Sweep::point_hash`]).
pub(crate) const HASH_COLUMN: &str = "scene_hash";

/// One axis of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The dotted scene key the axis sets (e.g. `mesh.braid_angle_deg`).
    pub key: Param,
    /// The values it takes, in order, in the scene file's units (never empty).
    pub values: Vec<toml::Value>,
}

/// A loaded sweep: its spec text, base scene table and axes.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The parsed sweep file.
    pub spec: SweepSpec,
    /// The sweep file's text (copied to `sweep.toml` in the output folder, for the
    /// record; a resume compares each point's [`Sweep::point_hash`]).
    pub text: String,
    /// The base scene as a TOML table, with the `unset` keys removed.
    pub base: toml::Table,
    /// The grid's axes, in the order of the `[grid]` table (the last varies fastest).
    pub axes: Vec<Axis>,
    /// The densities the points' scenes may name ([`Scene::resolve_with`]).
    pub registry: Registry,
}

fn axis_values(key: &str, v: &toml::Value) -> Result<Vec<toml::Value>> {
    let field = format!("grid.\"{key}\"");
    match v {
        toml::Value::Array(a) if !a.is_empty() => Ok(a.clone()),
        toml::Value::Array(_) => Err(Error::field(field, "has no values")),
        toml::Value::Table(t) => {
            let num = |name: &str| -> Result<f64> {
                t.get(name)
                    .and_then(toml_number)
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        Error::field(format!("{field}.{name}"), "must be a finite number")
                    })
            };
            for k in t.keys() {
                if !["from", "to", "steps"].contains(&k.as_str()) {
                    return Err(Error::field(
                        format!("{field}.{k}"),
                        "unknown: a range has from, to, steps",
                    ));
                }
            }
            let (a, b) = (num("from")?, num("to")?);
            let steps = match t.get("steps") {
                Some(toml::Value::Integer(s)) if *s >= 1 && *s <= 100_000 => *s as usize,
                _ => {
                    return Err(Error::field(
                        format!("{field}.steps"),
                        "must be an integer in 1..=100000",
                    ))
                }
            };
            Ok((0..steps)
                .map(|i| {
                    let x = if steps == 1 {
                        a
                    } else {
                        a + (b - a) * i as f64 / (steps - 1) as f64
                    };
                    toml::Value::Float(x)
                })
                .collect())
        }
        _ => Err(Error::field(
            field,
            "must be an array of values or { from, to, steps }",
        )),
    }
}

impl Sweep {
    /// Read a sweep file and its base scene (built-in densities only).
    pub fn from_file(path: &Path) -> Result<Sweep> {
        Sweep::from_file_with(path, Registry::new())
    }

    /// Read a sweep file and its base scene, whose density may be one of `registry`'s.
    pub fn from_file_with(path: &Path, registry: Registry) -> Result<Sweep> {
        let (spec, text): (SweepSpec, String) = read_toml(path)?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
        Sweep::new_with(spec, text, &base_path, registry)
    }

    /// Build from a parsed spec and the base scene's path (built-in densities only).
    pub fn new(spec: SweepSpec, text: String, base_path: &Path) -> Result<Sweep> {
        Sweep::new_with(spec, text, base_path, Registry::new())
    }

    /// Build from a parsed spec and the base scene's path, the scenes resolved with
    /// `registry`.
    pub fn new_with(
        spec: SweepSpec,
        text: String,
        base_path: &Path,
        registry: Registry,
    ) -> Result<Sweep> {
        let base = load_base(base_path, &spec.unset, &registry)?;
        if spec.grid.is_empty() {
            return Err(Error::field("grid", "needs at least one axis"));
        }
        if !(spec.metrics.plateau_fraction > 0.0 && spec.metrics.plateau_fraction < 1.0) {
            return Err(Error::field(
                "metrics.plateau_fraction",
                "must be in (0, 1)",
            ));
        }
        crate::scene::check_folder_name("name", &spec.name)?;
        let axes = spec
            .grid
            .iter()
            .map(|(k, v)| {
                Ok(Axis {
                    key: k
                        .parse()
                        .map_err(|e: String| Error::field(format!("grid.\"{k}\""), e))?,
                    values: axis_values(k, v)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let mut points: usize = 1;
        for a in &axes {
            points = points
                .checked_mul(a.values.len())
                .filter(|&n| n <= MAX_POINTS)
                .ok_or_else(|| {
                    let sizes: Vec<String> =
                        axes.iter().map(|a| a.values.len().to_string()).collect();
                    Error::field(
                        "grid",
                        format!(
                            "has {} points, more than the {MAX_POINTS} a sweep allows",
                            sizes.join(" × ")
                        ),
                    )
                })?;
        }
        let sweep = Sweep {
            spec,
            text,
            base,
            axes,
            registry,
        };
        // A key the scene does not know (a typo) makes every point invalid: refuse the
        // sweep, naming the key, before any point runs.
        for (k, a) in sweep.axes.iter().enumerate() {
            let mut t = sweep.base.clone();
            set_key(&mut t, &a.key, a.values[0].clone())?;
            t.insert("name".into(), toml::Value::String(sweep.spec.name.clone()));
            let text = toml::to_string(&t).map_err(|e| Error::field("grid", e.to_string()))?;
            if let Err(e @ Error::SceneParse { .. }) =
                Scene::from_toml(&text, &format!("the base scene with grid axis {}", k + 1))
            {
                return Err(Error::field(format!("grid.\"{}\"", a.key), e.to_string()));
            }
        }
        Ok(sweep)
    }

    /// Number of grid points (at most [`MAX_POINTS`]).
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }
    /// Whether the grid is empty (never: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis values of point `index` (row-major, last axis fastest).
    pub fn point(&self, index: usize) -> Vec<toml::Value> {
        let mut rest = index;
        let mut out = vec![toml::Value::Integer(0); self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            out[k] = a.values[rest % a.values.len()].clone();
            rest /= a.values.len();
        }
        out
    }

    /// The scene of point `index`.
    pub fn scene(&self, index: usize) -> Result<Scene> {
        let mut t = self.base.clone();
        for (a, v) in self.axes.iter().zip(self.point(index)) {
            set_key(&mut t, &a.key, v)?;
        }
        t.insert(
            "name".into(),
            toml::Value::String(format!("{}-{index}", self.spec.name)),
        );
        let text = toml::to_string(&t).map_err(|e| Error::field("grid", e.to_string()))?;
        Scene::from_toml(&text, &format!("sweep point {index}"))
    }

    /// CSV header of the result rows.
    pub fn header(&self) -> String {
        let mut cols: Vec<String> = vec!["index".into()];
        cols.extend(self.axes.iter().map(|a| a.key.to_string()));
        cols.extend(["status".into(), "levels_solved".into()]);
        cols.extend(METRIC_COLUMNS.split(',').map(String::from));
        cols.extend(["solve_ms".into(), "message".into(), HASH_COLUMN.into()]);
        csv_header(&cols).unwrap_or_default()
    }

    /// The hash of what point `index` computes: its scene with every default written
    /// out (or the error that makes it invalid) and the plateau fraction, as 16 hex
    /// digits (FNV-1a, 64 bits). A resumed sweep keeps a row only if this is unchanged.
    pub fn point_hash(&self, index: usize) -> String {
        let scene = self
            .scene(index)
            .and_then(|s| Ok(s.with_defaults_of(&s.resolve_with(&self.registry)?)))
            .map(|s| s.to_toml())
            .unwrap_or_else(|e| format!("invalid: {e}"));
        let text = format!(
            "{scene}\n[metrics]\nplateau_fraction = {:e}\n",
            self.spec.metrics.plateau_fraction
        );
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{h:016x}")
    }

    /// Run point `index` and return its CSV row (without newline).
    pub fn run_point(&self, index: usize) -> String {
        let p = self.point_result(index);
        let row = PointRow {
            index,
            values: p.values.iter().map(value_str).collect(),
            status: p.status,
            levels_solved: p.levels_solved,
            metrics: p.metrics,
            solve_ms: p.solve_ms,
            message: p.message.replace('\n', " "),
            scene_hash: self.point_hash(index),
        };
        csv_row(&row).unwrap_or_else(|e| format!("{index},{e}"))
    }

    /// Run point `index` and return its result in memory (the fields of its `points.csv`
    /// row, without writing anything).
    pub fn point_result(&self, index: usize) -> PointResult {
        let start = std::time::Instant::now();
        let (status, levels_solved, metrics, message) = match self.evaluate(index) {
            Ok((m, n, None)) => ("ok", n, m.columns(), String::new()),
            Ok((m, n, Some(e))) => ("failed", n, m.columns(), e),
            Err(e) => ("invalid", 0, MetricColumns::default(), e.to_string()),
        };
        PointResult {
            index,
            values: self.point(index),
            status,
            levels_solved,
            metrics,
            solve_ms: start.elapsed().as_secs_f64() * 1e3,
            message,
        }
    }

    /// Metrics of point `index`, the levels solved and the failure message, if any.
    pub fn evaluate(&self, index: usize) -> Result<(PlateauMetrics, usize, Option<String>)> {
        plateau_of(
            &self.scene(index)?,
            &self.registry,
            self.spec.metrics.plateau_fraction,
        )
    }
}

/// One grid point's result in memory: the fields of its `points.csv` row, with the axis
/// values as TOML values ([`Sweep::point_result`], [`run_in_memory`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// The point's index (row-major, last axis fastest).
    pub index: usize,
    /// The axis values, one per axis, in the sweep file's units.
    pub values: Vec<toml::Value>,
    /// `"ok"`, `"failed"` (the path stopped early; metrics of the solved levels) or
    /// `"invalid"` (the point's scene is invalid; no metrics).
    pub status: &'static str,
    /// Levels solved.
    pub levels_solved: usize,
    /// The plateau metrics (every field `None` for an invalid point).
    pub metrics: MetricColumns,
    /// Wall time of the point, in ms.
    pub solve_ms: f64,
    /// The failure or error message, empty for `"ok"`.
    pub message: String,
}

/// Run every point of a sweep in memory, with `jobs` threads (0 = all cores; one thread
/// without the `parallel` feature), and return the results in index order. Nothing is
/// written: no output folder, no resume, no shards (for those, [`run`]).
pub fn run_in_memory(sweep: &Sweep, jobs: usize) -> Result<Vec<PointResult>> {
    #[cfg(feature = "parallel")]
    {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| Error::field("jobs", e.to_string()))?;
        Ok(pool.install(|| {
            use rayon::prelude::*;
            (0..sweep.len())
                .into_par_iter()
                .map(|i| sweep.point_result(i))
                .collect()
        }))
    }
    #[cfg(not(feature = "parallel"))]
    {
        let _ = jobs;
        Ok((0..sweep.len()).map(|i| sweep.point_result(i)).collect())
    }
}

/// One row of a sweep's `points.csv`.
#[derive(Serialize)]
struct PointRow<'a> {
    index: usize,
    /// The axis values, one column per axis.
    values: Vec<String>,
    status: &'a str,
    levels_solved: usize,
    metrics: MetricColumns,
    solve_ms: f64,
    message: String,
    scene_hash: String,
}

/// A grid value as written in its CSV column (strings without TOML quotes).
fn value_str(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A shard `K/N` (1 ≤ K ≤ N): the points with index ≡ K − 1 (mod N).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number K, 1-based (1 ≤ K ≤ N).
    pub k: usize,
    /// Number of shards N (≥ 1).
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (a, b) = s.split_once('/').ok_or("expected K/N, e.g. 3/10")?;
        let k: usize = a
            .trim()
            .parse()
            .map_err(|_| "K must be a positive integer")?;
        let n: usize = b
            .trim()
            .parse()
            .map_err(|_| "N must be a positive integer")?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("need 1 ≤ K ≤ N, got {k}/{n}"));
        }
        Ok(Shard { k, n })
    }
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { k: 1, n: 1 };
    /// Whether point `index` belongs to this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }
    /// The result file of this shard.
    pub fn file_name(&self) -> String {
        if self.n == 1 {
            "points.csv".into()
        } else {
            format!("points.shard-{}-of-{}.csv", self.k, self.n)
        }
    }
}

/// What a sweep run did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepReport {
    /// The shard's result file (`points.csv`, or `points.shard-K-of-N.csv`).
    pub file: PathBuf,
    /// Number of grid points in the shard.
    pub total_in_shard: usize,
    /// Points that already had a complete row (from an earlier run) and were skipped.
    pub already_done: usize,
    /// Points computed by this run.
    pub computed: usize,
    /// Whether an incomplete last row of an interrupted run was dropped (its point redone).
    pub dropped_partial_row: bool,
    /// Rows of the shard file with status `ok` (after this run).
    pub ok: usize,
    /// Rows with status `failed`: the path stopped early (metrics of the levels solved).
    pub failed: usize,
    /// Rows with status `invalid`: the point's scene is invalid (no metrics).
    pub invalid: usize,
}

/// The rows of a result file.
#[derive(Debug, Default)]
struct Rows {
    /// Index, status and scene hash of each complete row.
    rows: Vec<(usize, String, String)>,
    /// Whether an incomplete last row was found.
    partial: bool,
    /// Length of the file's complete lines, in bytes.
    keep: u64,
}

/// The complete rows of a result file (written under `header`).
fn read_rows(path: &Path, header: &str, hint: &str) -> Result<Rows> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Rows::default()),
        Err(e) => return Err(Error::io(path, e)),
    };
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    let partial = complete.len() < text.len();
    match complete.lines().next() {
        Some(h) if h == header => {}
        None => {
            return Ok(Rows {
                partial,
                ..Rows::default()
            })
        }
        Some(h) => {
            let why = if h.split(',').any(|c| c == HASH_COLUMN) {
                "header differs: another grid"
            } else {
                "written by an earlier braidmesh, without the scene_hash column"
            };
            return Err(Error::field(
                "sweep",
                format!(
                    "{} was written by a different sweep ({why}); {hint}",
                    path.display()
                ),
            ));
        }
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(complete.as_bytes());
    let ncols = header.split(',').count();
    let status_col = ncols - (METRIC_COLUMNS.split(',').count() + 5);
    let mut rows = Vec::new();
    for rec in reader.records() {
        let rec = rec.map_err(|e| Error::field("sweep", format!("{}: {e}", path.display())))?;
        let index = rec.get(0).and_then(|i| i.parse::<usize>().ok());
        let (Some(index), Some(hash)) = (index, rec.get(ncols - 1)) else {
            continue;
        };
        let status = rec.get(status_col).unwrap_or("").to_string();
        rows.push((index, status, hash.to_string()));
    }
    Ok(Rows {
        rows,
        partial,
        keep: complete.len() as u64,
    })
}

/// What to do about a shard file that cannot be resumed or merged: start the shard over.
fn rerun_hint(shard: Shard) -> String {
    let flag = if shard.n == 1 {
        String::new()
    } else {
        format!(" --shard {}/{}", shard.k, shard.n)
    };
    format!("start it over with `sweep{flag} --force` or use another --out")
}

/// The shard of a shard file's name `points.shard-K-of-N.csv`, if it is one.
fn shard_of(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("points.shard-")?.strip_suffix(".csv")?;
    let (k, n) = rest.split_once("-of-")?;
    Some(Shard {
        k: k.parse().ok()?,
        n: n.parse().ok()?,
    })
    .filter(|s| s.k >= 1 && s.k <= s.n)
}

/// Refuse a result file that has two rows of one point (a file edited or concatenated by
/// hand): which one counts is not known.
fn duplicates(file: &Path, rows: &[(usize, String, String)]) -> Result<()> {
    let mut seen: std::collections::BTreeMap<usize, usize> = Default::default();
    for (k, (i, _, _)) in rows.iter().enumerate() {
        if let Some(first) = seen.insert(*i, k) {
            return Err(Error::field(
                "sweep",
                format!(
                    "{} has two rows of point {i} (data rows {} and {}): remove one by hand, or start that shard over with --force",
                    file.display(),
                    first + 1,
                    k + 1
                ),
            ));
        }
    }
    Ok(())
}

/// The rows of `rows` whose point now computes something else (another scene or metric
/// settings): an error listing them, or `Ok`.
fn check_hashes(
    sweep: &Sweep,
    file: &Path,
    rows: &[(usize, String, String)],
    hint: &str,
) -> Result<()> {
    duplicates(file, rows)?;
    let stale: Vec<usize> = rows
        .iter()
        .filter(|(i, _, h)| *i >= sweep.len() || sweep.point_hash(*i) != *h)
        .map(|(i, _, _)| *i)
        .collect();
    if stale.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = stale.iter().take(10).map(|i| i.to_string()).collect();
    Err(Error::field(
        "sweep",
        format!(
            "{} of the {} rows of {} were computed by a different sweep or base scene: their points' scenes or metric \
             settings have changed since (points {}{}); {hint}",
            stale.len(),
            rows.len(),
            file.display(),
            list.join(", "),
            if stale.len() > 10 { ", …" } else { "" }
        ),
    ))
}

/// Run (or resume) shard `shard` of a sweep into `dir`, with `jobs` threads (0 = all
/// cores, at most `MAX_JOBS`). `progress` is told the number of points to do, then
/// each finished point.
///
/// A resumed sweep keeps a row only if its point's [`Sweep::point_hash`] is unchanged,
/// and refuses (naming the points) otherwise. The shard file is locked against a second
/// writer (`.points….csv.lock`).
pub fn run(
    sweep: &Sweep,
    dir: &Path,
    shard: Shard,
    jobs: usize,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SweepReport> {
    run_with(sweep, dir, shard, jobs, false, progress)
}

/// [`run`]; `force`: start the shard over (`--force`): its own result file is removed,
/// under that file's lock, and nothing else (other shards' files, a user's files, a
/// merged `points.csv` of another shard count) is touched.
pub(crate) fn run_with(
    sweep: &Sweep,
    dir: &Path,
    shard: Shard,
    jobs: usize,
    force: bool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<SweepReport> {
    if jobs > MAX_JOBS {
        return Err(Error::option(
            "--jobs",
            format!("must be at most {MAX_JOBS} worker threads (0 = all cores), got {jobs}"),
        ));
    }
    // The folder's lock, shared with the other shards (a `run` into the folder is
    // refused), then the shard file's own.
    let _folder = FolderLock::take_shared(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let file = dir.join(shard.file_name());
    let _lock = lock(&dir.join(format!(".{}.lock", shard.file_name())), &file)?;
    if force {
        match std::fs::remove_file(&file) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&file, e)),
        }
    }
    write_file(dir, "sweep.toml", &sweep.text)?;
    let header = sweep.header();
    let hint = rerun_hint(shard);
    let old = read_rows(&file, &header, &hint)?;
    check_hashes(sweep, &file, &old.rows, &hint)?;
    let done: BTreeSet<usize> = old.rows.iter().map(|r| r.0).collect();
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&file)
        .map_err(|e| Error::io(&file, e))?;
    if old.partial {
        // The last row of an interrupted run is incomplete: drop it (the point is redone).
        f.set_len(old.keep).map_err(|e| Error::io(&file, e))?;
    }
    if old.keep == 0 {
        writeln!(f, "{header}").map_err(|e| Error::io(&file, e))?;
    }
    let todo: Vec<usize> = (0..sweep.len())
        .filter(|&i| shard.contains(i) && !done.contains(&i))
        .collect();
    let total_in_shard = (0..sweep.len()).filter(|&i| shard.contains(i)).count();
    progress(Progress::Start {
        todo: todo.len() as u64,
    });
    let out = std::sync::Mutex::new(f);
    let write_err: std::sync::Mutex<Option<Error>> = std::sync::Mutex::new(None);
    let work = |i: usize| {
        let row = sweep.run_point(i);
        let mut g = out.lock().unwrap_or_else(|e| e.into_inner());
        if let Err(e) = g
            .write_all(format!("{row}\n").as_bytes())
            .and_then(|_| g.flush())
        {
            *write_err.lock().unwrap_or_else(|e| e.into_inner()) = Some(Error::io(&file, e));
        }
        progress(Progress::Done);
    };
    #[cfg(feature = "parallel")]
    {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| Error::option("--jobs", e.to_string()))?;
        pool.install(|| {
            use rayon::prelude::*;
            todo.par_iter().for_each(|&i| work(i));
        });
    }
    #[cfg(not(feature = "parallel"))]
    {
        // Without the `parallel` feature the points run on this thread.
        let _ = jobs;
        todo.iter().for_each(|&i| work(i));
    }
    if let Some(e) = write_err.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    drop(out);
    let now = read_rows(&file, &header, &hint)?;
    let count = |s: &str| now.rows.iter().filter(|r| r.1 == s).count();
    Ok(SweepReport {
        file,
        total_in_shard,
        already_done: done.len(),
        computed: todo.len(),
        dropped_partial_row: old.partial,
        ok: count("ok"),
        failed: count("failed"),
        invalid: count("invalid"),
    })
}

/// Progress events of [`run`].
#[derive(Clone, Copy, Debug)]
pub enum Progress {
    /// Sent once, before any point runs.
    Start {
        /// Number of points this run will compute.
        todo: u64,
    },
    /// One point finished (its row written).
    Done,
}

/// Merge the shard files of `dir` into `points.csv`, sorted by index. Fails, naming the
/// missing points, if the shards do not cover the grid, and refuses an existing
/// `points.csv` (`merge_with` can replace it).
pub fn merge(sweep: &Sweep, dir: &Path) -> Result<PathBuf> {
    merge_with(sweep, dir, false)
}

/// [`merge`]; `replace`: replace an existing `points.csv` (`--merge --force`). The shard
/// files are never removed, and their rows must carry the points' current scene hashes.
pub(crate) fn merge_with(sweep: &Sweep, dir: &Path, replace: bool) -> Result<PathBuf> {
    let header = sweep.header();
    let _folder = FolderLock::take_shared(dir)?;
    let merged = dir.join("points.csv");
    // The lock of points.csv: an unsharded run writing it (or another merge) is waited for.
    let _lock = lock(&dir.join(".points.csv.lock"), &merged)?;
    // Each row's line and the shard file it came from.
    let mut rows: std::collections::BTreeMap<usize, (String, String)> = Default::default();
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<(String, PathBuf)> = rd
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().to_string(), e.path()))
        .filter(|(n, _)| n.starts_with("points.shard-") && n.ends_with(".csv"))
        .collect();
    files.sort();
    for (name, path) in files {
        let hint = match shard_of(&name) {
            Some(s) => format!(
                "rerun that shard with `sweep --shard {}/{} --force`, then merge again",
                s.k, s.n
            ),
            None => "move that file out of the folder, then merge again".into(),
        };
        // A shard still running holds its file's lock: refused, not merged half-done.
        let _shard_lock = lock(&dir.join(format!(".{name}.lock")), &path)?;
        let parsed = read_rows(&path, &header, &hint)?;
        check_hashes(sweep, &path, &parsed.rows, &hint)?;
        let text = std::fs::read_to_string(&path).map_err(|er| Error::io(&path, er))?;
        let mut lines = text.lines();
        if lines.next() != Some(header.as_str()) {
            return Err(Error::field(
                "sweep",
                format!("{name} was written by a different sweep; {hint}"),
            ));
        }
        for l in lines {
            if let Some(i) = l.split(',').next().and_then(|i| i.parse::<usize>().ok()) {
                if let Some((_, other)) = rows.get(&i) {
                    return Err(Error::field(
                        "sweep",
                        format!(
                            "point {i} has a row in both {other} and {name} (shard files of different shard counts?): move the files of the other count out of the folder, then merge again"
                        ),
                    ));
                }
                rows.insert(i, (l.to_string(), name.clone()));
            }
        }
    }
    let missing: Vec<usize> = (0..sweep.len()).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        return Err(Error::field(
            "sweep",
            format!(
                "{} of {} points have no row yet (e.g. {}): run the missing shards first",
                missing.len(),
                sweep.len(),
                list.join(", ")
            ),
        ));
    }
    let mut text = header;
    text.push('\n');
    for (r, _) in rows.values() {
        text.push_str(r);
        text.push('\n');
    }
    if !replace && dir.join("points.csv").exists() {
        return Err(Error::OutputExists(dir.join("points.csv")));
    }
    crate::output::write_atomic(dir, "points.csv", &text)?;
    Ok(dir.join("points.csv"))
}

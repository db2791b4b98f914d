//! A run's result folder written as a unit, under a lock.
//!
//! [`RunFolder::open`] locks the target folder `DIR` (an advisory lock on the file
//! `.DIR.lock` beside it, released by the system when the process ends, however it ends; a completed run
//! removes the file)
//! and creates the working folder `.DIR.partial` beside it. The run writes there:
//! `scene.toml` first, then one `path.csv` row per solved level, flushed at once, with
//! `run.toml` rewritten as rows arrive (`status = "running"`, `levels_solved`, at most 0.2 s behind). When the
//! run is done, [`RunFolder::finish`] writes `profiles.csv`, `metrics.json` and the final
//! `run.toml`, and replaces `DIR` by the working folder in two renames. So:
//!
//! - a killed run leaves `DIR` as it was, and its solved levels in `.DIR.partial`; the next
//!   run into `DIR` moves them to `.DIR.interrupted` and says so;
//! - a second writer of `DIR` is refused while the first holds the lock;
//! - a failed write (disk full) leaves `DIR` as it was; the error names the file.
//!
//! For tests, the environment variable `BRAIDMESH_TEST_FAIL_WRITE=NAME` makes every write
//! of the file `NAME` (e.g. `profiles.csv`) fail as a full disk would.

// The streamed run folder ([`RunFolder`]) is the command line's; without the `cli` feature
// only the locks and atomic files that sweeps use are called.
#![cfg_attr(not(feature = "cli"), allow(dead_code))]

use crate::error::{Error, Result};
use crate::output::{
    csv_row, csv_text, ensure_finite_csv, json_text, toml_text, Overwrite, RunMeta, RUN_FILES,
};
use crate::run::report::{LevelRow, ProfilePoint, PATH_COLUMNS, PROFILE_COLUMNS};
use crate::run::RunResult;
use crate::scene::Scene;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// The environment variable of the injected write failures (tests only).
pub(crate) const FAIL_WRITE_ENV: &str = "BRAIDMESH_TEST_FAIL_WRITE";

/// An injected "disk full" error for writes of `name`, if the environment asks for one.
fn injected(name: &str) -> std::io::Result<()> {
    match std::env::var(FAIL_WRITE_ENV) {
        Ok(v) if v == name => Err(std::io::Error::new(
            std::io::ErrorKind::StorageFull,
            "No space left on device (injected by BRAIDMESH_TEST_FAIL_WRITE)",
        )),
        _ => Ok(()),
    }
}

/// Write `contents` to `dir/name` through a temporary file and a rename; the temporary
/// file is removed if the write fails.
pub(crate) fn write_file(dir: &Path, name: &str, contents: &str) -> Result<()> {
    let tmp = dir.join(format!(".{name}.tmp"));
    let dst = dir.join(name);
    let res = injected(name).and_then(|_| std::fs::write(&tmp, contents));
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(&dst, e));
    }
    std::fs::rename(&tmp, &dst).map_err(|e| Error::io(&dst, e))
}

/// The absolute, normalized form of a folder path, and its last component.
fn normalized(dir: &Path) -> Result<(PathBuf, String)> {
    let abs = std::path::absolute(dir).map_err(|e| Error::io(dir, e))?;
    let abs: PathBuf = abs
        .components()
        .filter(|c| *c != Component::CurDir)
        .collect();
    if abs.components().any(|c| c == Component::ParentDir) {
        return Err(Error::field(
            "--out",
            format!("{}: give the folder without `..`", dir.display()),
        ));
    }
    let name = abs
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| {
            Error::field(
                "--out",
                format!("{}: needs a folder name (UTF-8)", dir.display()),
            )
        })?
        .to_string();
    Ok((abs, name))
}

/// A file or folder beside `dir`: `.NAME.suffix` in its parent.
fn beside(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    dir.parent()
        .unwrap_or(Path::new("/"))
        .join(format!(".{name}.{suffix}"))
}

/// Take the advisory lock `lock` (created if missing). Errors with [`Error::Busy`] naming
/// `what` if another process holds it.
///
/// A finished run removes its lock file ([`release`]), so the lock taken must be on the
/// file that `lock` names now, not on one removed after it was opened: the lock is taken
/// again on the new file if the path no longer names the locked one.
pub(crate) fn lock(lock: &Path, what: &Path) -> Result<File> {
    for _ in 0..16 {
        let f = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(lock)
            .map_err(|e| Error::io(lock, e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::Busy {
                    folder: what.to_path_buf(),
                    lock: lock.to_path_buf(),
                })
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(lock, e)),
        }
        if !names_file(lock, &f) {
            continue;
        }
        // The writer's process id, for people who look (the lock itself is the flock).
        let _ = f.set_len(0);
        let _ = writeln!(&f, "{}", std::process::id());
        return Ok(f);
    }
    Err(Error::Busy {
        folder: what.to_path_buf(),
        lock: lock.to_path_buf(),
    })
}

/// Whether the path `p` names the open file `f` (the same device and inode).
#[cfg(unix)]
fn names_file(p: &Path, f: &File) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(p), f.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether the path `p` names the open file `f`: assumed elsewhere, where [`release`]
/// keeps the lock file.
#[cfg(not(unix))]
fn names_file(_: &Path, _: &File) -> bool {
    true
}

/// Release the lock `f` taken on `lock` by [`lock`] and remove its file, so that a
/// completed run leaves no `.DIR.lock` behind: the file is removed while still locked
/// (a writer that opened it before then finds it gone and locks the new one). Not on
/// systems without inode checks, where the file stays.
pub(crate) fn release(lock: &Path, f: File) {
    if cfg!(unix) && names_file(lock, &f) {
        let _ = std::fs::remove_file(lock);
    }
    drop(f);
}

/// Whether every entry of `entries` is a file a run writes (or a leftover temporary of
/// one).
fn all_own(entries: &[PathBuf]) -> bool {
    entries.iter().all(|p| {
        p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
            RUN_FILES.contains(&n)
                || RUN_FILES
                    .iter()
                    .any(|f| n == format!(".{f}.tmp") || n == ".braidmesh-write-test")
        })
    })
}

fn entries_of(dir: &Path) -> Result<Vec<PathBuf>> {
    match std::fs::read_dir(dir) {
        Ok(rd) => Ok(rd.filter_map(|e| e.ok().map(|e| e.path())).collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(Error::io(dir, e)),
    }
}

/// An earlier, interrupted run whose levels were kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Interrupted {
    /// Where its files are now (`.DIR.interrupted`).
    pub folder: PathBuf,
    /// The levels it had solved (rows of its `path.csv`).
    pub levels_solved: usize,
}

/// A run's result folder being written: see the [module](self) documentation.
#[derive(Debug)]
pub(crate) struct RunFolder {
    target: PathBuf,
    work: PathBuf,
    name: String,
    policy: Overwrite,
    replacing: bool,
    interrupted: Option<Interrupted>,
    path_csv: Option<File>,
    meta: Option<RunMeta>,
    rows: usize,
    error: Option<Error>,
    progress_at: std::time::Instant,
    /// The lock file and its lock (`None` once released).
    lock: Option<(PathBuf, File)>,
}

impl RunFolder {
    /// Lock `dir` and make its working folder, or refuse: another writer holds the lock
    /// ([`Error::Busy`]), or `dir` holds files that `policy` does not allow to replace
    /// ([`Error::OutputExists`]). Nothing of `dir` is changed.
    pub(crate) fn open(dir: &Path, policy: Overwrite) -> Result<RunFolder> {
        let (target, name) = normalized(dir)?;
        let parent = target.parent().unwrap_or(Path::new("/")).to_path_buf();
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(dir, e))?;
        let lock_path = beside(&target, &name, "lock");
        let lock_file = lock(&lock_path, dir)?;
        let old = beside(&target, &name, "old");
        if !target.exists() && old.is_dir() {
            // A run was killed between its two renames: the earlier results are back.
            std::fs::rename(&old, &target).map_err(|e| Error::io(&old, e))?;
        }
        let entries = entries_of(&target)?;
        // Replacing means an earlier run's files are there (a design writes its own files
        // into the folder before its best path's run).
        let replacing = entries.iter().any(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| RUN_FILES.contains(&n))
        });
        if !entries.is_empty() {
            let allowed = match policy {
                Overwrite::Force => true,
                Overwrite::Never => false,
                Overwrite::OwnOutput => all_own(&entries),
            };
            if !allowed {
                return Err(Error::OutputExists(dir.to_path_buf()));
            }
        }
        if target.exists() && !target.is_dir() {
            return Err(Error::field(
                "--out",
                format!("{} is a file, not a folder", dir.display()),
            ));
        }
        let work = beside(&target, &name, "partial");
        let mut interrupted = None;
        if work.exists() {
            let kept = beside(&target, &name, "interrupted");
            let levels_solved = std::fs::read_to_string(work.join("path.csv"))
                .map(|t| t.lines().count().saturating_sub(1))
                .unwrap_or(0);
            if kept.exists() {
                std::fs::remove_dir_all(&kept).map_err(|e| Error::io(&kept, e))?;
            }
            std::fs::rename(&work, &kept).map_err(|e| Error::io(&work, e))?;
            interrupted = Some(Interrupted {
                folder: kept,
                levels_solved,
            });
        }
        std::fs::create_dir(&work).map_err(|e| Error::io(&work, e))?;
        Ok(RunFolder {
            target,
            work,
            name,
            policy,
            replacing,
            interrupted,
            path_csv: None,
            meta: None,
            rows: 0,
            error: None,
            progress_at: std::time::Instant::now(),
            lock: Some((lock_path, lock_file)),
        })
    }

    /// Whether an earlier run's files will be replaced.
    pub(crate) fn replacing(&self) -> bool {
        self.replacing
    }
    /// The earlier, interrupted run found in the working folder, if any.
    pub(crate) fn interrupted(&self) -> Option<&Interrupted> {
        self.interrupted.as_ref()
    }
    /// The working folder.
    pub(crate) fn working(&self) -> &Path {
        &self.work
    }

    /// Start the run: write `scene.toml` (`scene`, which should be the run's scene with
    /// every default written out, [`Scene::with_defaults_of`]), a `run.toml` with
    /// `status = "running"` and the header of `path.csv` into the working folder. `meta`
    /// describes the run (its `levels_solved` and timings are updated as levels arrive).
    pub(crate) fn begin(&mut self, scene: &Scene, mut meta: RunMeta) -> Result<()> {
        write_file(&self.work, "scene.toml", &toml_text(scene)?)?;
        meta.status = "running".into();
        meta.levels_solved = 0;
        write_file(&self.work, "run.toml", &toml_text(&meta)?)?;
        let p = self.work.join("path.csv");
        injected("path.csv").map_err(|e| Error::io(&p, e))?;
        let mut f = File::create(&p).map_err(|e| Error::io(&p, e))?;
        writeln!(f, "{PATH_COLUMNS}").map_err(|e| Error::io(&p, e))?;
        self.path_csv = Some(f);
        self.meta = Some(meta);
        Ok(())
    }

    /// Append one solved level to `path.csv` (flushed) and record it in `run.toml`. After
    /// the first error (a non-finite value, a failed write) later rows are dropped and
    /// [`RunFolder::finish`] reports it.
    pub(crate) fn level(&mut self, row: &LevelRow) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.try_level(row) {
            self.error = Some(e);
        }
    }

    fn try_level(&mut self, row: &LevelRow) -> Result<()> {
        let line = csv_row(row)?;
        ensure_finite_csv("path.csv", &format!("{PATH_COLUMNS}\n{line}")).map_err(|e| match e {
            Error::NonFinite {
                file,
                column,
                value,
                ..
            } => Error::NonFinite {
                file,
                line: self.rows + 2,
                column,
                value,
            },
            other => other,
        })?;
        let p = self.work.join("path.csv");
        let f = self
            .path_csv
            .as_mut()
            .ok_or_else(|| Error::Inadmissible("RunFolder::level before begin".into()))?;
        injected("path.csv").map_err(|e| Error::io(&p, e))?;
        f.write_all(format!("{line}\n").as_bytes())
            .and_then(|_| f.flush())
            .map_err(|e| Error::io(&p, e))?;
        self.rows += 1;
        if let Some(m) = self.meta.as_mut() {
            m.levels_solved = self.rows;
            m.newton_iterations += row.iterations;
            m.solve_seconds += row.solve_ms * 1e-3;
            // At most every 0.2 s (and for the first level): a path of 10⁶ small levels
            // is not slowed by its progress record.
            if self.rows == 1 || self.progress_at.elapsed().as_secs_f64() > 0.2 {
                let text = toml_text(m)?;
                write_file(&self.work, "run.toml", &text)?;
                self.progress_at = std::time::Instant::now();
            }
        }
        Ok(())
    }

    /// The rows written so far.
    pub(crate) fn levels_written(&self) -> usize {
        self.rows
    }

    /// The first error of [`RunFolder::level`], if any (taken: reported once).
    pub(crate) fn take_error(&mut self) -> Option<Error> {
        self.error.take()
    }

    /// Finish the run: write `profiles.csv`, `metrics.json` (when the run has metrics)
    /// and the final `run.toml` (`meta`, with `levels_solved` the rows written) into the
    /// working folder, then replace the target folder by it. With [`Overwrite::Force`],
    /// files of the target that a run does not write are carried over. On an error the
    /// target is unchanged and the working folder keeps what was written.
    pub(crate) fn finish(mut self, result: &RunResult, mut meta: RunMeta) -> Result<PathBuf> {
        drop(self.path_csv.take());
        if result
            .part_names
            .iter()
            .map(String::as_str)
            .ne(crate::model::energy::DEFAULT_PARTS)
            || !result.sensitivity_keys.is_empty()
        {
            // A density with its own energy parts: the streamed rows had the default part
            // columns; the final path.csv has the density's ones.
            let text = crate::output::path_csv(result)?;
            ensure_finite_csv("path.csv", &text)?;
            write_file(&self.work, "path.csv", &text)?;
        }
        let points: Vec<&ProfilePoint> = result.profiles.iter().flat_map(|p| &p.points).collect();
        let profiles = csv_text(PROFILE_COLUMNS, &points)?;
        ensure_finite_csv("profiles.csv", &profiles)?;
        write_file(&self.work, "profiles.csv", &profiles)?;
        if let Some(m) = &result.metrics {
            write_file(&self.work, "metrics.json", &json_text(m)?)?;
        }
        meta.levels_solved = self.rows;
        write_file(&self.work, "run.toml", &toml_text(&meta)?)?;
        self.commit()?;
        if let Some((path, f)) = self.lock.take() {
            release(&path, f);
        }
        Ok(self.target.clone())
    }

    /// Replace the target by the working folder.
    fn commit(&mut self) -> Result<()> {
        if self.policy == Overwrite::Force {
            for p in entries_of(&self.target)? {
                let Some(n) = p.file_name() else { continue };
                let own = n.to_str().is_some_and(|n| RUN_FILES.contains(&n));
                let dst = self.work.join(n);
                if !own && !dst.exists() {
                    std::fs::rename(&p, &dst).map_err(|e| Error::io(&p, e))?;
                }
            }
        }
        let old = beside(&self.target, &self.name, "old");
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        let had_target = self.target.exists();
        if had_target {
            std::fs::rename(&self.target, &old).map_err(|e| Error::io(&self.target, e))?;
        }
        if let Err(e) = std::fs::rename(&self.work, &self.target) {
            if had_target {
                let _ = std::fs::rename(&old, &self.target);
            }
            return Err(Error::io(&self.target, e));
        }
        if had_target {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        Ok(())
    }
}

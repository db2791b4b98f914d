//! A run's result folder written as a unit, under a lock.
//!
//! [`FolderLock::take`] locks the target folder `DIR` (an advisory lock on the file
//! `.DIR.lock` beside it, released by the system when the process ends, however it ends)
//! and creates the working folder `.DIR.partial` beside it. The run writes there:
//! `scene.toml` first, then one `path.csv` row per solved level, flushed at once, with
//! `run.toml` rewritten as rows arrive (`status = "running"`, `levels_solved`, at most 0.2 s behind). When the
//! run is done, [`RunFolder::finish`] writes `profiles.csv`, `metrics.json` and the final
//! `run.toml`, and replaces `DIR` by the working folder in two renames. So:
//!
//! - a killed run leaves `DIR` as it was, and its solved levels in `.DIR.partial`; the next
//!   run into `DIR` moves them to `.DIR.interrupted` and says so;
//! - a second writer of `DIR` is refused while the first holds the lock;
//! - a failed write (disk full) leaves `DIR` as it was; the working folder, with the
//!   cause in its `run.toml` (`status = "write_failed"`), becomes `.DIR.failed`;
//! - with `--force`, the files in `DIR` that a run does not write (the user's) are carried
//!   into the new folder; if one cannot be moved, those already moved go back and `DIR` is
//!   unchanged; a commit killed half-way is repaired by the next run into `DIR`;
//! - braidmesh removes only folders it made (`.DIR.old`, `.DIR.interrupted`, `.DIR.failed`)
//!   and in them only the files it writes: a folder that holds anything else is kept.
//!
//! The output folder itself is checked by [`output_folder`]: `/`, the working directory
//! (or a folder holding it) and a symbolic link are refused. Lock files are created
//! exclusively and never followed through a symbolic link ([`lock`]).
//!
//! For tests, the environment variable `BRAIDMESH_TEST_FAIL_WRITE=NAME` makes every write
//! of the file `NAME` (e.g. `profiles.csv`) fail as a full disk would;
//! `BRAIDMESH_TEST_FAIL_MOVE=NAME` makes every move of an entry named `NAME` fail (as a
//! mount point would) and `BRAIDMESH_TEST_FAIL_REMOVE=NAME` the removal of a folder named
//! `NAME` (as a read-only subfolder would for a user without root's rights).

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
/// The environment variable of the injected move failures (tests only).
pub(crate) const FAIL_MOVE_ENV: &str = "BRAIDMESH_TEST_FAIL_MOVE";
/// The environment variable of the injected folder-removal failures (tests only).
pub(crate) const FAIL_REMOVE_ENV: &str = "BRAIDMESH_TEST_FAIL_REMOVE";

/// An injected error for `name` if the environment variable `var` names it.
fn injected_by(var: &str, name: &str, kind: std::io::ErrorKind, what: &str) -> std::io::Result<()> {
    match std::env::var(var) {
        Ok(v) if v == name => Err(std::io::Error::new(
            kind,
            format!("{what} (injected by {var})"),
        )),
        _ => Ok(()),
    }
}

/// An injected "disk full" error for writes of `name`, if the environment asks for one.
fn injected(name: &str) -> std::io::Result<()> {
    injected_by(
        FAIL_WRITE_ENV,
        name,
        std::io::ErrorKind::StorageFull,
        "No space left on device",
    )
}

/// The last component of `p` as text ("" if none).
fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `std::fs::rename`, with the injected failures of [`FAIL_MOVE_ENV`].
fn rename(from: &Path, to: &Path) -> std::io::Result<()> {
    injected_by(
        FAIL_MOVE_ENV,
        &file_name(from),
        std::io::ErrorKind::ResourceBusy,
        "Device or resource busy",
    )?;
    std::fs::rename(from, to)
}

/// Write `contents` to `dir/name` through a temporary file and a rename; the temporary
/// file is created anew (a symbolic link planted under its name is removed, never
/// followed) and removed if the write fails.
pub(crate) fn write_file(dir: &Path, name: &str, contents: &str) -> Result<()> {
    let tmp = dir.join(format!(".{name}.tmp"));
    let dst = dir.join(name);
    let _ = std::fs::remove_file(&tmp);
    let res = injected(name).and_then(|_| {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(contents.as_bytes())?;
        f.flush()
    });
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
        return Err(Error::option(
            "--out",
            format!("{}: give the folder without `..`", dir.display()),
        ));
    }
    if abs.parent().is_none() {
        return Err(Error::option(
            "--out",
            format!(
                "{} is the root folder: give a folder of its own for the results",
                dir.display()
            ),
        ));
    }
    let name = abs
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| {
            Error::option(
                "--out",
                format!("{}: needs a folder name (UTF-8)", dir.display()),
            )
        })?
        .to_string();
    Ok((abs, name))
}

/// The output folder `dir` of a command that writes it, as an absolute path with its
/// parent's symbolic links resolved (the parent is created), and its name. Refused
/// ([`Error::InvalidOption`] of `--out`): `/`, a path with `..`, the working directory
/// or a folder that holds it, and a symbolic link (which would be replaced by a folder
/// while its target kept stale results).
pub(crate) fn output_folder(dir: &Path) -> Result<(PathBuf, String)> {
    let (abs, name) = normalized(dir)?;
    let parent = abs.parent().unwrap_or(Path::new("/"));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(dir, e))?;
    let parent = parent.canonicalize().map_err(|e| Error::io(parent, e))?;
    let target = parent.join(&name);
    if let Ok(m) = std::fs::symlink_metadata(&target) {
        if m.file_type().is_symlink() {
            let to = std::fs::read_link(&target)
                .map(|t| format!(" (to {})", t.display()))
                .unwrap_or_default();
            return Err(Error::option(
                "--out",
                format!(
                    "{} is a symbolic link{to}: give the folder it points to, or another folder",
                    dir.display()
                ),
            ));
        }
    }
    if let Ok(cwd) = std::env::current_dir().and_then(|c| c.canonicalize()) {
        if cwd.starts_with(&target) {
            return Err(Error::option(
                "--out",
                format!(
                    "{} is the working directory or holds it: give a folder below it for the results",
                    dir.display()
                ),
            ));
        }
    }
    Ok((target, name))
}

/// A file or folder beside `dir`: `.NAME.suffix` in its parent.
fn beside(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    dir.parent()
        .unwrap_or(Path::new("/"))
        .join(format!(".{name}.{suffix}"))
}

/// Open the lock file `lock`: created exclusively if missing; an existing one is opened
/// without following a symbolic link, and must be a regular file.
fn open_lock(lock: &Path) -> Result<File> {
    match OpenOptions::new().write(true).create_new(true).open(lock) {
        Ok(f) => return Ok(f),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(Error::io(lock, e)),
    }
    let not_a_lock = |what: &str| {
        Error::io(
            lock,
            std::io::Error::other(format!(
                "is {what}, not a lock file braidmesh made; remove it (nothing was written through it)"
            )),
        )
    };
    match std::fs::symlink_metadata(lock) {
        Ok(m) if m.file_type().is_symlink() => return Err(not_a_lock("a symbolic link")),
        Ok(m) if !m.is_file() => return Err(not_a_lock("not a regular file")),
        _ => {}
    }
    let mut o = OpenOptions::new();
    o.write(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let f = o.open(lock).map_err(|e| {
        if std::fs::symlink_metadata(lock).is_ok_and(|m| m.file_type().is_symlink()) {
            not_a_lock("a symbolic link")
        } else {
            Error::io(lock, e)
        }
    })?;
    if !f.metadata().is_ok_and(|m| m.is_file()) {
        return Err(not_a_lock("not a regular file"));
    }
    Ok(f)
}

/// Take the advisory lock `lock` (created if missing, see [`open_lock`]). Errors with
/// [`Error::Busy`] naming `what` if another process holds it.
pub(crate) fn lock(lock: &Path, what: &Path) -> Result<File> {
    let f = open_lock(lock)?;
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
    // The writer's process id, for people who look (the lock itself is the flock).
    let _ = f.set_len(0);
    let _ = writeln!(&f, "{}", std::process::id());
    Ok(f)
}

/// Take the advisory lock `lock` shared: several holders at once (the shards of one
/// sweep), none while another process holds it exclusively ([`lock`]).
pub(crate) fn lock_shared(lock: &Path, what: &Path) -> Result<File> {
    let f = open_lock(lock)?;
    match f.try_lock_shared() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::Busy {
            folder: what.to_path_buf(),
            lock: lock.to_path_buf(),
        }),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(lock, e)),
    }
}

/// The lock of an output folder, held for the life of the command that writes it.
#[derive(Debug)]
pub(crate) struct FolderLock {
    target: PathBuf,
    name: String,
    given: PathBuf,
    _file: File,
}

impl FolderLock {
    /// Check `dir` ([`output_folder`]) and take its lock `.DIR.lock` (exclusive).
    pub(crate) fn take(dir: &Path) -> Result<FolderLock> {
        let (target, name) = output_folder(dir)?;
        let file = lock(&beside(&target, &name, "lock"), dir)?;
        Ok(FolderLock {
            target,
            name,
            given: dir.to_path_buf(),
            _file: file,
        })
    }

    /// Check `dir` ([`output_folder`]) and take its lock shared ([`lock_shared`]): the
    /// shards of a sweep write one folder together, each under its own file's lock.
    pub(crate) fn take_shared(dir: &Path) -> Result<FolderLock> {
        let (target, name) = output_folder(dir)?;
        let file = lock_shared(&beside(&target, &name, "lock"), dir)?;
        Ok(FolderLock {
            target,
            name,
            given: dir.to_path_buf(),
            _file: file,
        })
    }

    /// Whether the folder holds anything, and refuse ([`Error::OutputExists`]) if it holds
    /// files that `policy` does not allow to replace; the files of `extra` count as the
    /// command's own, beside a run's.
    pub(crate) fn check(&self, policy: Overwrite, extra: &[&str]) -> Result<bool> {
        let entries = entries_of(&self.target)?;
        if self.target.exists() && !self.target.is_dir() {
            return Err(Error::option(
                "--out",
                format!("{} is a file, not a folder", self.given.display()),
            ));
        }
        let own = own_names(extra);
        let replacing = !entries.is_empty();
        if replacing {
            let allowed = match policy {
                Overwrite::Force => true,
                Overwrite::Never => false,
                Overwrite::OwnOutput => entries.iter().all(|p| is_own(&file_name(p), &own)),
            };
            if !allowed {
                return Err(Error::OutputExists(self.given.clone()));
            }
        }
        Ok(replacing)
    }
}

/// The names of a run's files and of `extra`.
fn own_names(extra: &[&str]) -> Vec<String> {
    RUN_FILES
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect()
}

/// Whether `name` is one of the files `own` (or a leftover temporary of one).
fn is_own(name: &str, own: &[String]) -> bool {
    name == ".braidmesh-write-test" || own.iter().any(|f| name == f || name == format!(".{f}.tmp"))
}

fn entries_of(dir: &Path) -> Result<Vec<PathBuf>> {
    match std::fs::read_dir(dir) {
        Ok(rd) => Ok(rd.filter_map(|e| e.ok().map(|e| e.path())).collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => Ok(Vec::new()),
        Err(e) => Err(Error::io(dir, e)),
    }
}

/// Remove a folder braidmesh made beside an output folder (`.DIR.old`,
/// `.DIR.interrupted`, `.DIR.failed`): the files of `own` in it, then the folder if it is
/// empty. A folder that holds anything else is kept, and the error names what is left.
fn remove_own(dir: &Path, own: &[String]) -> Result<()> {
    injected_by(
        FAIL_REMOVE_ENV,
        &file_name(dir),
        std::io::ErrorKind::PermissionDenied,
        "Permission denied",
    )
    .map_err(|e| Error::io(dir, e))?;
    let mut others = Vec::new();
    for p in entries_of(dir)? {
        let n = file_name(&p);
        let is_file = std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file());
        if is_file && is_own(&n, own) {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        } else {
            others.push(n);
        }
    }
    if !others.is_empty() {
        others.sort();
        return Err(Error::io(
            dir,
            std::io::Error::other(format!(
                "holds files braidmesh did not write ({}): kept; move them, then remove the folder",
                others.join(", ")
            )),
        ));
    }
    match std::fs::remove_dir(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(dir, e)),
    }
}

/// Move the entries of `from` that are not in `own` back into `to` (where a name is
/// free): the user's files that a commit killed half-way had carried into the working
/// folder. Returns how many were moved.
fn carry_back(from: &Path, to: &Path, own: &[String]) -> Result<usize> {
    let mut n = 0;
    for p in entries_of(from)? {
        let name = file_name(&p);
        let dst = to.join(&name);
        if !is_own(&name, own) && std::fs::symlink_metadata(&dst).is_err() {
            std::fs::create_dir_all(to).map_err(|e| Error::io(to, e))?;
            rename(&p, &dst).map_err(|e| Error::io(&p, e))?;
            n += 1;
        }
    }
    Ok(n)
}

/// An earlier, interrupted run whose levels were kept.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Interrupted {
    /// Where its files are now (`.DIR.interrupted`).
    pub folder: PathBuf,
    /// The levels it had solved (rows of its `path.csv`).
    pub levels_solved: usize,
}

/// A commit that did not complete: the error, and what became of the folders (checked,
/// not assumed).
#[derive(Debug)]
pub(crate) struct Unfinished {
    /// What failed.
    pub error: Error,
    /// Where the results and the earlier folder are, in a sentence.
    pub state: String,
}

/// A run's result folder being written: see the [module](self) documentation.
#[derive(Debug)]
pub(crate) struct RunFolder {
    target: PathBuf,
    work: PathBuf,
    name: String,
    given: PathBuf,
    own: Vec<String>,
    replacing: bool,
    interrupted: Option<Interrupted>,
    carried_back: usize,
    path_csv: Option<File>,
    meta: Option<RunMeta>,
    rows: usize,
    error: Option<Error>,
    progress_at: std::time::Instant,
    _lock: FolderLock,
}

impl RunFolder {
    /// Make the working folder of the output folder whose lock `lock` is held, or refuse:
    /// the folder holds files that `policy` does not allow to replace
    /// ([`Error::OutputExists`]; nothing of it is changed). The files `extra` are the
    /// command's own beside a run's (a command that writes more than the run, e.g.
    /// `design`): replaced by `--force`, not carried over.
    pub(crate) fn open_locked(
        lock: FolderLock,
        policy: Overwrite,
        extra: &[&str],
    ) -> Result<RunFolder> {
        let target = lock.target.clone();
        let name = lock.name.clone();
        let given = lock.given.clone();
        let own = own_names(extra);
        let old = beside(&target, &name, "old");
        if !target.exists() && old.is_dir() {
            // A run was killed between its two renames: the earlier results are back.
            rename(&old, &target).map_err(|e| Error::io(&old, e))?;
        }
        let work = beside(&target, &name, "partial");
        // A commit killed while it carried the user's files over left them in the working
        // folder: they go back first.
        let carried_back = if work.is_dir() {
            carry_back(&work, &target, &own)?
        } else {
            0
        };
        let replacing = lock.check(policy, extra)?;
        let mut interrupted = None;
        if work.exists() {
            let kept = beside(&target, &name, "interrupted");
            let levels_solved = std::fs::read_to_string(work.join("path.csv"))
                .map(|t| t.lines().count().saturating_sub(1))
                .unwrap_or(0);
            if std::fs::symlink_metadata(&kept).is_ok() {
                remove_own(&kept, &own)?;
            }
            rename(&work, &kept).map_err(|e| Error::io(&work, e))?;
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
            given,
            own,
            replacing,
            interrupted,
            carried_back,
            path_csv: None,
            meta: None,
            rows: 0,
            error: None,
            progress_at: std::time::Instant::now(),
            _lock: lock,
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
    /// How many of the user's files a commit killed half-way had left in the working
    /// folder, moved back into the output folder by [`RunFolder::open_locked`].
    pub(crate) fn carried_back(&self) -> usize {
        self.carried_back
    }
    /// Write one of the command's own files (`extra` of [`RunFolder::open_locked`]) into
    /// the working folder.
    pub(crate) fn write_extra(&self, name: &str, contents: &str) -> Result<()> {
        write_file(&self.work, name, contents)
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

    /// Give the run up after a failed write (`cause`): its `run.toml` records the cause
    /// (`status = "write_failed"`, as far as the disk allows) and the working folder
    /// becomes `.DIR.failed`, so that the next run does not take it for an interrupted
    /// one. The output folder is unchanged. Returns where the levels written are, in a
    /// sentence.
    pub(crate) fn abandon(mut self, cause: &Error) -> String {
        drop(self.path_csv.take());
        if let Some(m) = self.meta.as_mut() {
            m.status = "write_failed".into();
            m.levels_solved = self.rows;
            m.failure = Some(cause.to_string());
            if let Ok(text) = toml_text(m) {
                let _ = write_file(&self.work, "run.toml", &text);
            }
        }
        let failed = beside(&self.target, &self.name, "failed");
        let free =
            std::fs::symlink_metadata(&failed).is_err() || remove_own(&failed, &self.own).is_ok();
        let at = if free && rename(&self.work, &failed).is_ok() {
            failed
        } else {
            self.work.clone()
        };
        format!(
            "{} is unchanged; the {} levels written are in {}",
            self.given.display(),
            self.rows,
            at.display()
        )
    }

    /// Finish the run: write `profiles.csv`, `metrics.json` (when the run has metrics)
    /// and the final `run.toml` (`meta`, with `levels_solved` the rows written) into the
    /// working folder, then replace the target folder by it. The files of the target that
    /// the command does not write are carried over. Returns notes for the user (an
    /// earlier copy that could not be removed); on an error, what became of the folders
    /// ([`Unfinished`]).
    pub(crate) fn finish(
        mut self,
        result: &RunResult,
        mut meta: RunMeta,
    ) -> std::result::Result<Vec<String>, Unfinished> {
        drop(self.path_csv.take());
        if let Err(error) = self.write_final(result, &mut meta) {
            return Err(self.unfinished_write(error));
        }
        self.commit()
    }

    /// The failure of a write into the working folder: the run is given up
    /// ([`RunFolder::abandon`]).
    fn unfinished_write(self, error: Error) -> Unfinished {
        if matches!(error, Error::Io { .. }) {
            let state = self.abandon(&error);
            Unfinished { error, state }
        } else {
            let state = format!(
                "{} is unchanged; the {} levels solved are in {}",
                self.given.display(),
                self.rows,
                self.work.display()
            );
            Unfinished { error, state }
        }
    }

    fn write_final(&mut self, result: &RunResult, meta: &mut RunMeta) -> Result<()> {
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
        write_file(&self.work, "run.toml", &toml_text(&*meta)?)
    }

    /// Move the entries `moved` of the working folder back into the target; the names of
    /// those that could not be moved.
    fn put_back(&self, moved: &[String]) -> Vec<String> {
        moved
            .iter()
            .filter(|n| rename(&self.work.join(n), &self.target.join(n)).is_err())
            .cloned()
            .collect()
    }

    /// What became of the folders after a failed commit step, given the user's files
    /// that could not be moved back (`stuck`).
    fn state_after(&self, stuck: &[String]) -> String {
        let mut s = if stuck.is_empty() {
            format!("{} is unchanged", self.given.display())
        } else {
            format!(
                "{} holds the earlier results, but {} of its files could not be moved back from {} ({}): move them by hand",
                self.given.display(),
                stuck.len(),
                self.work.display(),
                stuck.join(", ")
            )
        };
        s.push_str(&format!(
            "; the {} levels solved are in {}",
            self.rows,
            self.work.display()
        ));
        s
    }

    /// Replace the target by the working folder, carrying the user's files over: see the
    /// [module](self) documentation.
    fn commit(self) -> std::result::Result<Vec<String>, Unfinished> {
        let mut notes = Vec::new();
        // 1. The user's files go into the new folder; if one cannot, the others go back.
        let mut moved: Vec<String> = Vec::new();
        for p in entries_of(&self.target).map_err(|error| Unfinished {
            state: self.state_after(&[]),
            error,
        })? {
            let n = file_name(&p);
            let dst = self.work.join(&n);
            if is_own(&n, &self.own) || std::fs::symlink_metadata(&dst).is_ok() {
                continue;
            }
            if let Err(e) = rename(&p, &dst) {
                let stuck = self.put_back(&moved);
                return Err(Unfinished {
                    error: Error::io(
                        &p,
                        std::io::Error::new(
                            e.kind(),
                            format!("{e}: cannot carry it into the new results folder"),
                        ),
                    ),
                    state: self.state_after(&stuck),
                });
            }
            moved.push(n);
        }
        // 2. The earlier copy's place: a leftover that cannot be removed is moved aside.
        let old = beside(&self.target, &self.name, "old");
        if std::fs::symlink_metadata(&old).is_ok() {
            if let Err(e) = remove_own(&old, &self.own) {
                let aside = (1..)
                    .map(|k| beside(&self.target, &self.name, &format!("old-{k}")))
                    .find(|p| std::fs::symlink_metadata(p).is_err())
                    .unwrap_or_else(|| old.clone());
                if let Err(e2) = rename(&old, &aside) {
                    let stuck = self.put_back(&moved);
                    return Err(Unfinished {
                        error: Error::io(&old, e2),
                        state: self.state_after(&stuck),
                    });
                }
                notes.push(format!(
                    "an earlier copy could not be removed ({e}); it is now {}",
                    aside.display()
                ));
            }
        }
        // 3. The two renames.
        let had_target = self.target.exists();
        if had_target {
            if let Err(e) = rename(&self.target, &old) {
                let stuck = self.put_back(&moved);
                return Err(Unfinished {
                    error: Error::io(&self.target, e),
                    state: self.state_after(&stuck),
                });
            }
        }
        if let Err(e) = rename(&self.work, &self.target) {
            let restored = !had_target || rename(&old, &self.target).is_ok();
            let stuck = if restored {
                self.put_back(&moved)
            } else {
                moved.clone()
            };
            let mut state = self.state_after(&stuck);
            if !restored {
                state = format!(
                    "the earlier results are in {} (the next run into {} puts them back); the {} levels solved are in {}",
                    old.display(),
                    self.given.display(),
                    self.rows,
                    self.work.display()
                );
            }
            return Err(Unfinished {
                error: Error::io(&self.target, e),
                state,
            });
        }
        // 4. The earlier copy: only the run's own files in it are removed.
        if had_target {
            if let Err(e) = remove_own(&old, &self.own) {
                notes.push(format!(
                    "the earlier results' copy could not be removed ({e}); the new results are in place"
                ));
            }
        }
        Ok(notes)
    }
}

//! A run's output files as one transaction: every file is written under a private staging
//! folder beside its destination and renamed into place only when all of them are complete, so
//! a failure or a signal leaves none of them (and no temporary file), and a reader never sees a
//! report of one run beside the log of another.
//!
//! * Staging folders are `.freefloat-stage-<pid>-<n>` in each destination folder, made fresh
//!   (never an existing path, so a planted symlink is never written through); a run that was
//!   killed leaves its staging folder behind, and the next run into the same folder removes it
//!   once no process of that pid is alive.
//! * The renames of one set happen under an exclusive lock of the destination folder, so
//!   concurrent runs into one folder commit whole sets one after
//!   another (the lock is taken on the folder itself, so nothing is left beside the outputs);
//!   `rename` replaces a symlink at the destination rather than following it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Why a set of output files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file-system operation failed.
    #[error("{path}: cannot {action}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// A destination cannot take a file.
    #[error("{path}: {rule}")]
    Destination {
        /// The destination.
        path: PathBuf,
        /// Why not.
        rule: String,
    },
}

fn io<'a>(path: &'a Path, action: &'static str) -> impl FnOnce(std::io::Error) -> OutputError + 'a {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        action,
        source,
    }
}

const STAGE_PREFIX: &str = ".freefloat-stage-";
static STAGE_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// The staging folder of one destination folder.
#[derive(Debug)]
struct Stage {
    dir: PathBuf,
    tmp: PathBuf,
}

/// A set of output files being written. See the [module documentation](self).
#[derive(Debug, Default)]
pub struct OutputSet {
    stages: Vec<Stage>,
    files: Vec<(PathBuf, PathBuf)>,
    committed: bool,
    /// Folders [`OutputSet::stage`] created, parents first: removed again, if empty, when the
    /// set is dropped uncommitted (a failed or interrupted run leaves no folder behind).
    created: Vec<PathBuf>,
}

/// Whether a process of this pid is alive (on other systems: assume it is).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        // SAFETY: kill with signal 0 only checks whether the process exists.
        let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// The pid in the name of a staging folder or an older version's temporary log
/// (`.<name>.tmp-<pid>-<n>`).
fn stale_pid(name: &str) -> Option<u32> {
    if let Some(rest) = name.strip_prefix(STAGE_PREFIX) {
        return rest.split('-').next()?.parse().ok();
    }
    let (_, rest) = name.strip_prefix('.')?.rsplit_once(".tmp-")?;
    rest.split('-').next()?.parse().ok()
}

/// Removes what dead runs left in `dir`: staging folders and temporary logs whose process is
/// gone. A live run's files are never touched.
pub fn sweep(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = stale_pid(&name) else {
            continue;
        };
        if pid == std::process::id() || alive(pid) {
            continue;
        }
        let path = e.path();
        match e.file_type() {
            Ok(t) if t.is_dir() => {
                let _ = std::fs::remove_dir_all(&path);
            }
            Ok(_) => {
                let _ = std::fs::remove_file(&path);
            }
            Err(_) => {}
        }
    }
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Where to write the file that is to appear at `final_path`: a path in the staging folder
    /// of its destination folder (created, with the folder, if needed). The same destination
    /// twice, or one that is a folder, is an error.
    pub fn stage(&mut self, final_path: &Path) -> Result<PathBuf, OutputError> {
        let name = final_path
            .file_name()
            .ok_or_else(|| OutputError::Destination {
                path: final_path.to_path_buf(),
                rule: "names no file".into(),
            })?
            .to_owned();
        if final_path.is_dir() {
            return Err(OutputError::Destination {
                path: final_path.to_path_buf(),
                rule: "is a folder: name a file".into(),
            });
        }
        let dir = match final_path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let missing: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(&dir).map_err(io(&dir, "create the output folder"))?;
        self.created.extend(missing.into_iter().rev());
        let same = |a: &Path, b: &Path| {
            a == b
                || match (a.parent(), b.parent()) {
                    (Some(x), Some(y)) => {
                        a.file_name() == b.file_name()
                            && std::fs::canonicalize(x).ok() == std::fs::canonicalize(y).ok()
                    }
                    _ => false,
                }
        };
        if let Some((_, other)) = self.files.iter().find(|(_, f)| same(f, final_path)) {
            return Err(OutputError::Destination {
                path: final_path.to_path_buf(),
                rule: format!(
                    "is also where {} goes: two outputs cannot share a file",
                    other.display()
                ),
            });
        }
        let tmp = match self.stages.iter().find(|s| s.dir == dir) {
            Some(s) => s.tmp.clone(),
            None => {
                sweep(&dir);
                let tmp = dir.join(format!(
                    "{STAGE_PREFIX}{}-{}",
                    std::process::id(),
                    STAGE_COUNTER.fetch_add(1, Ordering::Relaxed)
                ));
                // create_dir fails on any existing path, a planted symlink included.
                std::fs::create_dir(&tmp).map_err(io(&tmp, "create the staging folder"))?;
                self.stages.push(Stage {
                    dir: dir.clone(),
                    tmp: tmp.clone(),
                });
                tmp
            }
        };
        let staged = tmp.join(name);
        self.files.push((staged.clone(), final_path.to_path_buf()));
        Ok(staged)
    }

    /// Renames every staged file into place, under each destination folder's lock, and returns
    /// the final paths. Every file must have been written.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        for (staged, final_path) in &self.files {
            if !staged.is_file() {
                return Err(OutputError::Destination {
                    path: final_path.clone(),
                    rule: "was staged but never written".into(),
                });
            }
        }
        let locks = self
            .stages
            .iter()
            .map(|s| lock(&s.dir))
            .collect::<Result<Vec<_>, _>>()?;
        for (staged, final_path) in &self.files {
            std::fs::rename(staged, final_path)
                .map_err(io(final_path, "move the finished file into place"))?;
        }
        self.committed = true;
        for s in &self.stages {
            if let Ok(d) = std::fs::File::open(&s.dir) {
                let _ = d.sync_all();
            }
            let _ = std::fs::remove_dir_all(&s.tmp);
        }
        drop(locks);
        Ok(self.files.iter().map(|(_, f)| f.clone()).collect())
    }
}

impl Drop for OutputSet {
    /// A set dropped before [`OutputSet::commit`] removes every staged file.
    fn drop(&mut self) {
        if !self.committed {
            for s in &self.stages {
                let _ = std::fs::remove_dir_all(&s.tmp);
            }
            // Deepest first; remove_dir leaves a folder something else put a file in.
            for d in self.created.iter().rev() {
                let _ = std::fs::remove_dir(d);
            }
        }
    }
}

/// An exclusive lock of an output folder, released when dropped.
struct FolderLock {
    _file: std::fs::File,
}

fn lock(dir: &Path) -> Result<FolderLock, OutputError> {
    let file = std::fs::File::open(dir).map_err(io(dir, "open the output folder"))?;
    #[cfg(unix)]
    {
        use std::os::unix::io::AsRawFd;
        // SAFETY: flock on a file descriptor we own (the folder's); blocks until the lock is
        // ours, and is released when the descriptor is closed.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) } != 0 {
            return Err(OutputError::Io {
                path: dir.to_path_buf(),
                action: "lock the output folder",
                source: std::io::Error::last_os_error(),
            });
        }
    }
    Ok(FolderLock { _file: file })
}

/// Writes `bytes` to `path`, a path of a staging folder, creating it (never through an
/// existing file or symlink) and syncing it.
pub fn write_new(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    use std::io::Write as _;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(io(path, "create"))?;
    f.write_all(bytes).map_err(io(path, "write"))?;
    f.sync_all().map_err(io(path, "sync"))
}

//! A run's output files as one transaction: every file is written under a private staging
//! folder beside its destination and renamed into place only when all of them are complete, so
//! a failure or a signal leaves none of them (and no temporary file), and a reader never sees a
//! report of one run beside the log of another.
//!
//! * No output replaces an input of the run: the files [`OutputSet::guard`] names are told by
//!   identity (device and inode, after links and `..`), so another name of the same file is
//!   refused too. A destination that exists and is not a regular file (a folder, a device such
//!   as `/dev/null`, a FIFO, a socket) is refused; a symlink there is replaced, never written
//!   through.
//! * Every destination folder is created and checked when its file is staged, and every
//!   destination is checked again, under the locks, before the first rename: a set that cannot
//!   land whole does not land at all.
//! * Staging folders are `.freefloat-stage-<pid>-<n>` in each destination folder, made fresh
//!   (never an existing path, so a planted symlink is never written through). Each holds a
//!   marker file that the run keeps locked (`flock`) for as long as the set lives; the folder
//!   takes its staging name only once the marker is written (until then it is
//!   `.freefloat-making-<pid>-<n>`, which a kill at that instant may leave with at most an
//!   empty marker). A run that
//!   was killed leaves its staging folder behind, its lock gone with it; the next run into the
//!   same folder removes a staging folder only when it holds the marker's lock and the marker
//!   says what it is. Nothing is removed by its name or a pid alone, so a user's
//!   `.thesis.tmp-4000000` stays, and so does a live run's folder seen from another PID
//!   namespace.
//! * The renames of one set happen under an exclusive lock of every destination folder, taken
//!   in one global order (by device and inode), so runs whose sets share folders in any order
//!   commit one after another and never wait for each other in a cycle; a lock is retried, not
//!   waited for, so an interrupt is heard while waiting. The lock is taken on the folder
//!   itself, so nothing is left beside the outputs; `rename` replaces a symlink at the
//!   destination rather than following it.

use std::fs::File;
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
    #[error("{flag} {path}: {rule}")]
    Destination {
        /// The option that named it (`--log`, `--out`, ...).
        flag: String,
        /// The destination.
        path: PathBuf,
        /// Why not.
        rule: String,
    },
    /// A destination is a file the run reads.
    #[error(
        "{flag} {path}: is {what} of the run ({input}): an output cannot replace an input, \
         choose another path"
    )]
    Input {
        /// The option that named it.
        flag: String,
        /// The destination.
        path: PathBuf,
        /// The input, as the run named it.
        input: PathBuf,
        /// What the input is (`the scenario file`, ...).
        what: String,
    },
    /// An interrupt came while the set waited for a folder's lock.
    #[error("{path}: interrupted while waiting for the lock of the output folder")]
    Interrupted {
        /// The folder.
        path: PathBuf,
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
/// A staging folder's name while its marker is written.
const MAKING_PREFIX: &str = ".freefloat-making-";
/// The marker file of a staging folder, and what it says.
const MARKER: &str = ".freefloat-stage";
const MARKER_TEXT: &str = "a freefloat run's staging folder: its outputs until they are \
                           complete; removed by the next run once no run holds this file's lock\n";
static STAGE_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A file or folder's identity: device and inode (on other systems: none).
type Id = (u64, u64);

#[cfg(unix)]
fn id_of(m: &std::fs::Metadata) -> Option<Id> {
    use std::os::unix::fs::MetadataExt;
    Some((m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn id_of(_: &std::fs::Metadata) -> Option<Id> {
    None
}

/// What the output sets alive in this process would leave behind, by set: their staging
/// folders and the folders they made. A forced exit ([`abandon_live_sets`], when a sample
/// outlasts the grace after Ctrl-C) removes them, since no destructor runs then.
static LIVE: std::sync::Mutex<Vec<LiveSet>> = std::sync::Mutex::new(Vec::new());

/// One set's entry in [`LIVE`]: its key, its staging folders, the folders it made.
type LiveSet = (usize, Vec<PathBuf>, Vec<PathBuf>);

/// The key of the next [`OutputSet`] in [`LIVE`].
static SET_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// The entry of set `key` in [`LIVE`], made on first use.
fn live_entry(live: &mut Vec<LiveSet>, key: usize) -> &mut LiveSet {
    let at = match live.iter().position(|e| e.0 == key) {
        Some(i) => i,
        None => {
            live.push((key, Vec::new(), Vec::new()));
            live.len() - 1
        }
    };
    &mut live[at]
}

/// Records in [`LIVE`] a staging folder (`stage`) or a folder made (`made`) of set `key`.
fn register(key: usize, stage: Option<&Path>, made: &[PathBuf]) {
    let mut live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
    let e = live_entry(&mut live, key);
    e.1.extend(stage.map(Path::to_path_buf));
    e.2.extend(made.iter().cloned());
}

/// Removes what every output set still alive in this process staged, and the folders they
/// made when empty, and keeps any set from committing afterwards: for a process about to exit
/// with no destructors run (an interrupt that a sample's work outlasted). A commit already
/// renaming its files finishes first (it holds the same lock); returns whether one had, i.e.
/// whether a whole set landed, in which case nothing is removed and the caller should let the
/// process end on its own.
pub fn abandon_live_sets() -> bool {
    let mut live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
    if COMMITTED.load(Ordering::SeqCst) {
        return true;
    }
    for (_, stages, made) in live.drain(..) {
        for t in stages {
            let _ = std::fs::remove_dir_all(&t);
        }
        for d in made.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
    // Held until the process exits: no set may begin to commit after this.
    std::mem::forget(live);
    false
}

/// Set once any output set of this process has renamed its files into place.
static COMMITTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The staging folder of one destination folder, and the open marker whose lock says that a
/// run is using it.
#[derive(Debug)]
struct Stage {
    dir: PathBuf,
    id: Option<Id>,
    tmp: PathBuf,
    _marker: File,
}

/// One staged file.
#[derive(Debug)]
struct Staged {
    staged: PathBuf,
    /// The destination as named (for messages and the returned list).
    named: PathBuf,
    /// The destination as renamed to: its folder joined with its name.
    dest: PathBuf,
    flag: String,
    folder: Option<Id>,
}

/// A set of output files being written. See the [module documentation](self).
#[derive(Debug)]
pub struct OutputSet {
    inputs: Vec<(Id, PathBuf, String)>,
    /// The folders the set made, outermost first: removed (when empty) if it never commits.
    made: Vec<PathBuf>,
    stages: Vec<Stage>,
    files: Vec<Staged>,
    committed: bool,
    /// This set's key in [`LIVE`].
    key: usize,
}

/// An exclusive `flock` of `file`: `Ok(true)` when taken, `Ok(false)` when another holds it.
#[cfg(unix)]
fn try_lock(file: &File) -> std::io::Result<bool> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: flock on a file descriptor we own; the lock goes when the descriptor is closed.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EWOULDBLOCK) | Some(libc::EINTR) => Ok(false),
        _ => Err(e),
    }
}

#[cfg(not(unix))]
fn try_lock(_: &File) -> std::io::Result<bool> {
    Ok(true)
}

/// Takes `file`'s lock, retrying every few milliseconds; `Ok(false)` when `interrupted` said
/// stop first.
fn lock_retrying(file: &File, interrupted: &dyn Fn() -> bool) -> std::io::Result<bool> {
    loop {
        if try_lock(file)? {
            return Ok(true);
        }
        if interrupted() {
            return Ok(false);
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Opens a marker without following a symlink.
fn open_marker(path: &Path) -> std::io::Result<File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NOFOLLOW);
    }
    o.open(path)
}

/// Renames the folder `from` to `to`, failing (`AlreadyExists`) if `to` exists, whatever it is
/// (an empty folder included, which a plain `rename` would replace).
fn rename_new(from: &Path, to: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes());
        let (f, t) = (c(from)?, c(to)?);
        // SAFETY: renameat2 with two valid NUL-terminated paths relative to the working folder.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                f.as_ptr(),
                libc::AT_FDCWD,
                t.as_ptr(),
                libc::RENAME_NOREPLACE,
            )
        };
        if r == 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        // A file system without RENAME_NOREPLACE: check, then rename, as elsewhere.
        if e.raw_os_error() != Some(libc::EINVAL) {
            return Err(e);
        }
    }
    if std::fs::symlink_metadata(to).is_ok() {
        return Err(std::io::Error::from(std::io::ErrorKind::AlreadyExists));
    }
    std::fs::rename(from, to)
}

/// Whether `entry` is a staging folder a freefloat run made and no run uses: a real folder
/// whose marker is a regular file saying what it is, whose lock we hold. The lock is returned,
/// to be held while the folder is removed.
fn abandoned(entry: &Path) -> Option<File> {
    let m = std::fs::symlink_metadata(entry).ok()?;
    if !m.file_type().is_dir() {
        return None;
    }
    let marker = open_marker(&entry.join(MARKER)).ok()?;
    if !marker.metadata().ok()?.is_file() || !try_lock(&marker).ok()? {
        return None;
    }
    let mut text = String::new();
    use std::io::Read as _;
    (&marker)
        .take(MARKER_TEXT.len() as u64 + 1)
        .read_to_string(&mut text)
        .ok()?;
    (text == MARKER_TEXT).then_some(marker)
}

/// Removes what killed runs left in `dir`: staging folders whose marker is there and whose lock
/// no run holds. Nothing else is touched, whatever its name.
pub fn sweep(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with(STAGE_PREFIX) && !name.starts_with(MAKING_PREFIX) {
            continue;
        }
        let path = e.path();
        if let Some(lock) = abandoned(&path) {
            let _ = std::fs::remove_dir_all(&path);
            drop(lock);
        }
    }
}

/// Why `path` cannot be a destination, by what is there now (`None`: nothing, a regular file or
/// a symlink, which the rename replaces).
fn kind_refused(path: &Path) -> Option<String> {
    let m = std::fs::symlink_metadata(path).ok()?;
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() || (t.is_symlink() && path.is_dir()) {
        return Some("is a folder: name a file".into());
    }
    if t.is_symlink() {
        return None;
    }
    let what = {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if t.is_char_device() || t.is_block_device() {
                "a device"
            } else if t.is_fifo() {
                "a FIFO"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        }
        #[cfg(not(unix))]
        {
            "not a regular file"
        }
    };
    Some(format!(
        "exists and is {what}: an output replaces only a regular file (or nothing)"
    ))
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> Self {
        Self {
            inputs: Vec::new(),
            made: Vec::new(),
            stages: Vec::new(),
            files: Vec::new(),
            committed: false,
            key: SET_COUNTER.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// Names a file the run reads (`what` says which: `the scenario file`, `a URDF file`, ...):
    /// no output of the set may replace it, under this name or any other (a link, `..`). A
    /// path with nothing at it guards nothing.
    pub fn guard(&mut self, input: &Path, what: &str) {
        if let Some(id) = std::fs::metadata(input).ok().as_ref().and_then(id_of) {
            self.inputs
                .push((id, input.to_path_buf(), what.to_string()));
        }
    }

    /// The input `dest` is, if it is one.
    fn input_at(&self, dest: &Path) -> Option<&(Id, PathBuf, String)> {
        let id = std::fs::metadata(dest).ok().as_ref().and_then(id_of)?;
        self.inputs.iter().find(|(i, _, _)| *i == id)
    }

    /// Where to write the file that is to appear at `final_path`, named by the option `flag`
    /// (`--out`, `--log`): a path in the staging folder of its destination folder (created,
    /// with the folder, if needed). Refused: a path that names no file (ending in `/`), a
    /// folder, anything else that is not a regular file, an input of the run, and the same
    /// destination twice.
    pub fn stage(&mut self, final_path: &Path, flag: &str) -> Result<PathBuf, OutputError> {
        let refuse = |rule: String| OutputError::Destination {
            flag: flag.to_string(),
            path: final_path.to_path_buf(),
            rule,
        };
        let bytes = final_path.as_os_str().as_encoded_bytes();
        let name = match final_path.components().next_back() {
            Some(std::path::Component::Normal(n))
                if !bytes.ends_with(b"/") && !bytes.ends_with(b"/.") =>
            {
                n.to_owned()
            }
            _ => {
                return Err(refuse(
                    "names a folder, not a file: add the file's name".into(),
                ))
            }
        };
        let dir = match final_path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let dest = dir.join(&name);
        // Checked before the folder is made (so a refusal makes nothing) and again after (a
        // `..` through a folder that did not exist only resolves then).
        for created in [false, true] {
            if created {
                let missing: Vec<PathBuf> = dir
                    .ancestors()
                    .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
                    .filter(|a| a.file_name().is_some())
                    .map(Path::to_path_buf)
                    .collect();
                let missing: Vec<PathBuf> = missing.into_iter().rev().collect();
                register(self.key, None, &missing);
                self.made.extend(missing);
                std::fs::create_dir_all(&dir).map_err(|e| {
                    refuse(format!("cannot create its folder {}: {e}", dir.display()))
                })?;
            }
            if let Some(rule) = kind_refused(&dest) {
                return Err(refuse(rule));
            }
            if let Some((_, input, what)) = self.input_at(&dest) {
                return Err(OutputError::Input {
                    flag: flag.to_string(),
                    path: final_path.to_path_buf(),
                    input: input.clone(),
                    what: what.clone(),
                });
            }
        }
        let folder = std::fs::metadata(&dir).ok().as_ref().and_then(id_of);
        let same = |s: &Staged| match (folder, s.folder) {
            (Some(a), Some(b)) => a == b && s.dest.file_name() == Some(name.as_os_str()),
            _ => s.dest == dest,
        };
        if let Some(other) = self.files.iter().find(|s| same(s)) {
            return Err(refuse(format!(
                "is also where {} goes: two outputs cannot share a file",
                other.named.display()
            )));
        }
        let known = self
            .stages
            .iter()
            .find(|s| match (folder, s.id) {
                (Some(a), Some(b)) => a == b,
                _ => s.dir == dir,
            })
            .map(|s| s.tmp.clone());
        let tmp = match known {
            Some(t) => t,
            None => self.new_stage(&dir, folder)?,
        };
        let staged = tmp.join(&name);
        self.files.push(Staged {
            staged: staged.clone(),
            named: final_path.to_path_buf(),
            dest,
            flag: flag.to_string(),
            folder,
        });
        Ok(staged)
    }

    /// Makes the staging folder of `dir`, after removing what killed runs left there: made
    /// under a `.freefloat-making-` name, its marker written under the lock this set keeps,
    /// and only then renamed (never over an existing path) to its staging name, so a folder
    /// named as a staging folder always holds its marker.
    fn new_stage(&mut self, dir: &Path, id: Option<Id>) -> Result<PathBuf, OutputError> {
        sweep(dir);
        let tag = format!(
            "{}-{}",
            std::process::id(),
            STAGE_COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        let making = dir.join(format!("{MAKING_PREFIX}{tag}"));
        let tmp = dir.join(format!("{STAGE_PREFIX}{tag}"));
        register(self.key, Some(&making), &[]);
        register(self.key, Some(&tmp), &[]);
        // create_dir fails on any existing path, a planted symlink included.
        std::fs::create_dir(&making).map_err(io(&making, "create the staging folder"))?;
        let marker_path = making.join(MARKER);
        let made = (|| {
            use std::io::Write as _;
            let mut marker = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create_new(true)
                .open(&marker_path)?;
            // The text is written only once the lock is ours: a sweep that takes the lock of a
            // marker still empty leaves the folder alone.
            if !lock_retrying(&marker, &|| false)? {
                return Err(std::io::Error::other("not locked"));
            }
            marker.write_all(MARKER_TEXT.as_bytes())?;
            rename_new(&making, &tmp)?;
            Ok(marker)
        })();
        let marker = match made {
            Ok(m) => m,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&making);
                return Err(OutputError::Io {
                    path: tmp,
                    action: "create the staging folder",
                    source: e,
                });
            }
        };
        self.stages.push(Stage {
            dir: dir.to_path_buf(),
            id,
            tmp: tmp.clone(),
            _marker: marker,
        });
        Ok(tmp)
    }

    /// Renames every staged file into place and returns the final paths. Every file must have
    /// been written. The destination folders are locked first, in one global order, each lock
    /// retried until it is free or `interrupted` says stop (then nothing is renamed); under the
    /// locks every destination is checked again before the first rename.
    pub fn commit(mut self, interrupted: impl Fn() -> bool) -> Result<Vec<PathBuf>, OutputError> {
        for s in &self.files {
            if !s.staged.is_file() {
                return Err(OutputError::Destination {
                    flag: s.flag.clone(),
                    path: s.named.clone(),
                    rule: "was staged but never written".into(),
                });
            }
        }
        let mut order: Vec<&Stage> = self.stages.iter().collect();
        order.sort_by(|a, b| a.id.cmp(&b.id).then_with(|| a.dir.cmp(&b.dir)));
        let mut locks = Vec::with_capacity(order.len());
        for s in order {
            let file = File::open(&s.dir).map_err(io(&s.dir, "open the output folder"))?;
            if !lock_retrying(&file, &interrupted).map_err(io(&s.dir, "lock the output folder"))? {
                return Err(OutputError::Interrupted {
                    path: s.dir.clone(),
                });
            }
            locks.push(file);
        }
        for s in &self.files {
            let refuse = |rule: String| OutputError::Destination {
                flag: s.flag.clone(),
                path: s.named.clone(),
                rule,
            };
            if let Some(rule) = kind_refused(&s.dest) {
                return Err(refuse(format!("{rule} (it appeared while the run worked)")));
            }
            if let Some((_, input, what)) = self.input_at(&s.dest) {
                return Err(OutputError::Input {
                    flag: s.flag.clone(),
                    path: s.named.clone(),
                    input: input.clone(),
                    what: what.clone(),
                });
            }
        }
        // Under the lock of the live sets: a forced exit waits for the renames to end.
        let mut live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
        for s in &self.files {
            std::fs::rename(&s.staged, &s.dest)
                .map_err(io(&s.named, "move the finished file into place"))?;
        }
        self.committed = true;
        COMMITTED.store(true, Ordering::SeqCst);
        live.retain(|e| e.0 != self.key);
        drop(live);
        for s in &self.stages {
            if let Ok(d) = File::open(&s.dir) {
                let _ = d.sync_all();
            }
            let _ = std::fs::remove_dir_all(&s.tmp);
        }
        drop(locks);
        Ok(self.files.iter().map(|s| s.named.clone()).collect())
    }
}

impl Default for OutputSet {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for OutputSet {
    /// A set dropped before [`OutputSet::commit`] removes every staged file, and the folders
    /// it made when they are empty. It holds the registry's lock while it does, and leaves the
    /// registry only when done: a forced exit after an interrupt ([`abandon_live_sets`]) waits
    /// for it, rather than finding the set gone and ending the process half-way through the
    /// removal (which left staging folders behind under load).
    fn drop(&mut self) {
        if !self.committed {
            let mut live = LIVE.lock().unwrap_or_else(|p| p.into_inner());
            for s in &self.stages {
                let _ = std::fs::remove_dir_all(&s.tmp);
            }
            // remove_dir removes only an empty folder: whatever else landed there stays.
            for d in self.made.iter().rev() {
                let _ = std::fs::remove_dir(d);
            }
            live.retain(|e| e.0 != self.key);
        }
    }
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

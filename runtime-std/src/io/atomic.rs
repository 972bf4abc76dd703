//! Atomic file output: write a temporary beside the target, fsync it, rename
//! it over the target. A reader never sees half a file.
//!
//! Every temporary is named `.{target}.lanesprite-{pid}-{n}.tmp` and listed
//! in one process-wide registry until it is renamed or removed:
//! - dropped uncommitted (an error, an early return, a panic), it is removed;
//! - on a termination signal, [`remove_all`] (called by
//!   [`crate::interrupt`]) removes every listed temporary, and refuses any
//!   commit after it, so a rename never races the cleanup;
//! - a process killed outright (SIGKILL, power loss) leaves its temporaries;
//!   the first temporary a later run creates in the same folder removes
//!   those of our naming whose process is gone ([`sweep_stale`]).
//!
//! Several outputs of one command commit all or none as far as a file
//! system allows: each is written and [`TempFile::sync`]ed first (where a
//! full disk or an I/O error shows), and only then renamed one after another.

use std::collections::{HashMap, HashSet};
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, SystemTime};

use super::VideoError;

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// What sits between the target's name and the PID in a temporary's name.
const TAG: &str = ".lanesprite-";

/// How long a stale temporary must have been left untouched before another
/// run removes it: a process of another PID namespace (a container sharing
/// the folder) looks dead from here, but a live one keeps writing.
pub(crate) const STALE_AFTER: Duration = Duration::from_secs(60);

/// A registered temporary: a file or a folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    File,
    Dir,
}

#[derive(Default)]
struct Registry {
    /// Set by [`remove_all`]: no temporary is created or committed after.
    closed: bool,
    next: u64,
    live: HashMap<u64, (PathBuf, Kind)>,
    /// Folders already swept for stale temporaries by this process.
    swept: HashSet<PathBuf>,
}

static REGISTRY: Mutex<Option<Registry>> = Mutex::new(None);

fn registry() -> MutexGuard<'static, Option<Registry>> {
    // A panic while holding the lock leaves the data consistent (every
    // update is one insert or remove), so a poisoned lock is still used.
    REGISTRY.lock().unwrap_or_else(|p| p.into_inner())
}

fn with_registry<T>(f: impl FnOnce(&mut Registry) -> T) -> T {
    let mut g = registry();
    f(g.get_or_insert_with(Registry::default))
}

fn stopping(what: &Path) -> VideoError {
    VideoError::io(
        what,
        io::Error::new(io::ErrorKind::Interrupted, "stopped by a signal"),
    )
}

/// Removes every registered temporary and refuses commits from now on
/// (called once, by the termination-signal handler's thread). Returns how
/// many were removed.
pub fn remove_all() -> usize {
    with_registry(|r| {
        r.closed = true;
        let n = r.live.len();
        for (_, (path, kind)) in r.live.drain() {
            let _ = match kind {
                Kind::File => fs::remove_file(&path),
                Kind::Dir => fs::remove_dir_all(&path),
            };
        }
        n
    })
}

/// Registers `path`, failing once [`remove_all`] has run.
fn register(path: &Path, kind: Kind) -> Result<u64, VideoError> {
    with_registry(|r| {
        if r.closed {
            return Err(stopping(path));
        }
        r.next += 1;
        r.live.insert(r.next, (path.to_path_buf(), kind));
        Ok(r.next)
    })
}

fn unregister(id: u64) {
    with_registry(|r| {
        r.live.remove(&id);
    });
}

/// The folder a target lives in (`.` for a bare name).
pub(crate) fn parent_dir(target: &Path) -> PathBuf {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A fresh temporary name beside `target` (`dir/.{name}.lanesprite-{pid}-{n}.tmp`).
fn temp_name(dir: &Path, name: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}{TAG}{}-{n}.tmp", std::process::id()))
}

/// The PID in a temporary name of ours, if `name` is one.
fn temp_pid(name: &str) -> Option<u32> {
    let body = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (_, tail) = body.rsplit_once(TAG)?;
    let (pid, n) = tail.split_once('-')?;
    if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` exists (a process we may not signal exists too).
fn alive(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    match rustix::process::Pid::from_raw(pid) {
        Some(p) => !matches!(
            rustix::process::test_kill_process(p),
            Err(rustix::io::Errno::SRCH)
        ),
        None => false,
    }
}

/// Removes the temporaries of our naming in `dir` whose process is gone and
/// which nothing has touched for [`STALE_AFTER`]; returns what it removed.
/// Each folder is swept once per process.
pub fn sweep_stale(dir: &Path) -> Vec<PathBuf> {
    let key = fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    if !with_registry(|r| r.swept.insert(key)) {
        return Vec::new();
    }
    let mut removed = Vec::new();
    let Ok(entries) = fs::read_dir(dir) else {
        return removed;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        if pid == me || alive(pid) {
            continue;
        }
        let Ok(meta) = e.metadata() else { continue };
        let idle = meta
            .modified()
            .ok()
            .and_then(|m| SystemTime::now().duration_since(m).ok());
        if idle.is_none_or(|d| d < STALE_AFTER) {
            continue;
        }
        let path = e.path();
        let gone = if meta.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
        if gone.is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// Why a temporary beside `target` in `dir` could not be made: a missing
/// folder is named as the folder (`out/: output folder not found`).
fn create_error(target: &Path, dir: &Path, e: io::Error) -> VideoError {
    if e.kind() == io::ErrorKind::NotFound {
        VideoError::NoOutputFolder {
            dir: dir.to_path_buf(),
        }
    } else {
        VideoError::io(target, e)
    }
}

/// A temporary file in the target's directory that becomes the target on
/// [`TempFile::commit`] and is deleted if dropped uncommitted.
#[derive(Debug)]
pub(crate) struct TempFile {
    /// The temporary path (hidden name beside the target).
    temp: PathBuf,
    /// The final path.
    target: PathBuf,
    /// The open temporary file; `None` once committed.
    file: Option<File>,
    /// Its entry in the registry.
    id: u64,
    /// fsynced since the last write through [`TempFile::file`].
    synced: bool,
    /// The file renamed over on commit: the target with its symlinks
    /// followed, so a link keeps pointing where it did and what it points
    /// to is replaced.
    dest: PathBuf,
    /// Writing straight into an existing character device or FIFO (no
    /// temporary, nothing renamed: a device cannot be replaced by a file).
    direct: bool,
}

/// Where `target` leads once its symlinks are followed (a dangling link:
/// the file it would create); `target` itself when it is no link.
fn follow_links(target: &Path) -> PathBuf {
    let mut p = target.to_path_buf();
    // As many hops as the kernel follows (ELOOP past that).
    for _ in 0..40 {
        match fs::read_link(&p) {
            Ok(t) if t.is_absolute() => p = t,
            Ok(t) => p = parent_dir(&p).join(t),
            Err(_) => return p,
        }
    }
    p
}

impl TempFile {
    /// Creates a fresh temporary file beside `target` (never overwriting
    /// anything), after removing stale temporaries of ours in that folder.
    pub(crate) fn create(target: &Path) -> Result<TempFile, VideoError> {
        let name = target
            .file_name()
            .ok_or_else(|| VideoError::malformed(target, "output path has no file name"))?
            .to_string_lossy()
            .into_owned();
        if target.is_dir() {
            return Err(VideoError::BadOutput {
                path: target.to_path_buf(),
                what: "is a folder, not a file".into(),
            });
        }
        let dest = follow_links(target);
        if let Ok(m) = fs::metadata(&dest) {
            use std::os::unix::fs::FileTypeExt;
            let t = m.file_type();
            if t.is_block_device() || t.is_socket() {
                return Err(VideoError::BadOutput {
                    path: target.to_path_buf(),
                    what: "is a block device or socket, not a file".into(),
                });
            }
            // `/dev/null`, a terminal, a named pipe: written into, never
            // replaced (renaming a file over it would destroy the device).
            if t.is_char_device() || t.is_fifo() {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&dest)
                    .map_err(|e| VideoError::io(target, e))?;
                return Ok(TempFile {
                    temp: PathBuf::new(),
                    target: target.to_path_buf(),
                    file: Some(file),
                    id: 0,
                    synced: false,
                    dest,
                    direct: true,
                });
            }
        }
        // The temporary goes beside the file that is replaced.
        let dir = parent_dir(&dest);
        let name = dest
            .file_name()
            .map_or(name, |n| n.to_string_lossy().into_owned());
        sweep_stale(&dir);
        loop {
            let temp = temp_name(&dir, &name);
            // Registered before it exists, so a signal between the two
            // cannot miss it (removing a missing file is harmless).
            let id = register(&temp, Kind::File)?;
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => {
                    return Ok(TempFile {
                        temp,
                        target: target.to_path_buf(),
                        file: Some(file),
                        id,
                        synced: false,
                        dest,
                        direct: false,
                    })
                }
                Err(e) => {
                    unregister(id);
                    if e.kind() != io::ErrorKind::AlreadyExists {
                        return Err(create_error(target, &dir, e));
                    }
                }
            }
        }
    }

    /// The open temporary file.
    pub(crate) fn file(&mut self) -> io::Result<&mut File> {
        self.synced = false;
        self.file
            .as_mut()
            .ok_or_else(|| io::Error::other("temporary file already committed"))
    }

    /// A second handle on the temporary file (for a writer that must own
    /// one; flush it before [`TempFile::sync`]).
    pub(crate) fn try_clone(&self) -> io::Result<File> {
        match &self.file {
            Some(f) => f.try_clone(),
            None => Err(io::Error::other("temporary file already committed")),
        }
    }

    /// The final path.
    pub(crate) fn target(&self) -> &Path {
        &self.target
    }

    /// fsyncs the temporary file: after this only the rename is left, so a
    /// full disk or an I/O error shows here, before anything is replaced.
    pub(crate) fn sync(&mut self) -> Result<(), VideoError> {
        let target = self.target.clone();
        let file = self
            .file
            .as_ref()
            .ok_or_else(|| VideoError::io(&target, io::Error::other("already committed")))?;
        // A device or pipe has no storage to reach (and may refuse fsync).
        if !self.direct {
            file.sync_all().map_err(|e| VideoError::io(&target, e))?;
        }
        self.synced = true;
        Ok(())
    }

    /// fsyncs the temporary file (unless [`TempFile::sync`] just did) and
    /// renames it to the target.
    pub(crate) fn commit(mut self) -> Result<(), VideoError> {
        if !self.synced {
            self.sync()?;
        }
        let target = self.target.clone();
        drop(self.file.take());
        if self.direct {
            return Ok(());
        }
        // Under the registry's lock: the signal handler's cleanup either ran
        // before (the temporary is gone: refuse) or runs after the rename.
        let mut g = registry();
        let r = g.get_or_insert_with(Registry::default);
        if r.closed {
            return Err(stopping(&target));
        }
        fs::rename(&self.temp, &self.dest).map_err(|e| VideoError::io(&target, e))?;
        r.live.remove(&self.id);
        // Renamed: nothing left to remove.
        self.temp = PathBuf::new();
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.temp.as_os_str().is_empty() {
            self.file = None;
            let _ = fs::remove_file(&self.temp);
            unregister(self.id);
        }
    }
}

/// A temporary folder (the frames of a PNG folder output before they are
/// moved into place), removed with its contents if dropped.
#[derive(Debug)]
pub(crate) struct TempDir {
    path: PathBuf,
    id: u64,
}

impl TempDir {
    /// Creates a fresh temporary folder inside `dir` (named after `dir`),
    /// after removing stale temporaries of ours there.
    pub(crate) fn create_in(dir: &Path) -> Result<TempDir, VideoError> {
        let name = dir
            .file_name()
            .map_or("frames".into(), |n| n.to_string_lossy().into_owned());
        sweep_stale(dir);
        loop {
            let path = temp_name(dir, &name);
            let id = register(&path, Kind::Dir)?;
            match fs::create_dir(&path) {
                Ok(()) => return Ok(TempDir { path, id }),
                Err(e) => {
                    unregister(id);
                    if e.kind() != io::ErrorKind::AlreadyExists {
                        return Err(VideoError::io(dir, e));
                    }
                }
            }
        }
    }

    /// The folder.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Runs `f` under the registry's lock, unless the signal handler's
    /// cleanup has run (then the folder is gone and this fails): moving the
    /// contents out cannot race the cleanup.
    pub(crate) fn while_kept<T>(
        &self,
        f: impl FnOnce(&Path) -> Result<T, VideoError>,
    ) -> Result<T, VideoError> {
        let mut g = registry();
        let r = g.get_or_insert_with(Registry::default);
        if r.closed {
            return Err(stopping(&self.path));
        }
        f(&self.path)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.path);
        unregister(self.id);
    }
}

/// A private scratch folder of this process in the system's temporary
/// folder (`$TMPDIR/.{name}.lanesprite-{pid}-{n}.tmp/`, mode 0700), for
/// files only this process and its children read (`bench`'s pack for the
/// callgrind child). Made exclusively (`mkdir` fails on any existing name,
/// a planted symlink included), so nothing inside can be reached through
/// another user's link; registered like every temporary, so it is removed
/// on drop, by the termination-signal cleanup, and, if the process was
/// killed outright, by a later run's [`sweep_stale`] of the folder.
#[derive(Debug)]
pub struct Scratch {
    dir: PathBuf,
    id: u64,
}

impl Scratch {
    /// Makes a fresh scratch folder named after `name` in
    /// [`std::env::temp_dir`], after sweeping stale ones of ours there.
    pub fn create(name: &str) -> Result<Scratch, VideoError> {
        use std::os::unix::fs::DirBuilderExt;
        let tmp = std::env::temp_dir();
        sweep_stale(&tmp);
        loop {
            let dir = temp_name(&tmp, name);
            let id = register(&dir, Kind::Dir)?;
            match fs::DirBuilder::new().mode(0o700).create(&dir) {
                Ok(()) => return Ok(Scratch { dir, id }),
                Err(e) => {
                    unregister(id);
                    if e.kind() != io::ErrorKind::AlreadyExists {
                        return Err(VideoError::io(&tmp, e));
                    }
                }
            }
        }
    }

    /// The path of file `name` inside the scratch folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The scratch folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.dir);
        unregister(self.id);
    }
}

/// Writes `path` atomically: `write` fills a buffered temporary file in the
/// same directory, which is flushed, fsynced and renamed to `path`; on any
/// error the temporary file is removed and `path` is left as it was.
pub fn atomic_write<F>(path: &Path, write: F) -> Result<(), VideoError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut temp = TempFile::create(path)?;
    fill(&mut temp, write)?;
    temp.commit()
}

/// Fills `temp` through a buffer with `write` (not yet synced or committed).
pub(crate) fn fill<F>(temp: &mut TempFile, write: F) -> Result<(), VideoError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let target = temp.target().to_path_buf();
    let result = (|| {
        let mut w = BufWriter::new(temp.file()?);
        write(&mut w)?;
        w.flush()
    })();
    result.map_err(|e| VideoError::io(&target, e))
}

/// Files written together: each is filled and fsynced first, and only when
/// all of them are is any renamed into place. A failure while writing any
/// leaves every target as it was.
#[derive(Debug, Default)]
pub struct Outputs {
    temps: Vec<TempFile>,
}

impl Outputs {
    /// Starts a temporary for `target` now, so a missing folder or a
    /// read-only one is found before the work that fills it.
    pub fn reserve(&mut self, target: &Path) -> Result<usize, VideoError> {
        self.temps.push(TempFile::create(target)?);
        Ok(self.temps.len() - 1)
    }

    /// Fills the temporary `slot` (from [`Outputs::reserve`]) with `write`.
    pub fn fill<F>(&mut self, slot: usize, write: F) -> Result<(), VideoError>
    where
        F: FnOnce(&mut dyn Write) -> io::Result<()>,
    {
        match self.temps.get_mut(slot) {
            Some(t) => fill(t, write),
            None => Err(VideoError::malformed(Path::new("output"), "no such output")),
        }
    }

    /// fsyncs every temporary, then renames each to its target.
    pub fn commit(mut self) -> Result<(), VideoError> {
        for t in &mut self.temps {
            t.sync()?;
        }
        for t in self.temps.drain(..) {
            t.commit()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("ls")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_and_leaves_no_temp_on_error() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.bin");
        atomic_write(&p, |w| w.write_all(b"hello")).expect("write");
        assert_eq!(fs::read(&p).expect("read"), b"hello");
        let err = atomic_write(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .expect_err("must fail");
        assert!(err.to_string().contains("a.bin"), "{err}");
        assert_eq!(fs::read(&p).expect("read"), b"hello", "old content kept");
        assert_eq!(names(dir.path()), vec!["a.bin"]);
    }

    #[test]
    fn temporary_names_carry_our_pid() {
        let t = temp_name(Path::new("d"), "out.y4m");
        let name = t.file_name().unwrap().to_str().unwrap();
        assert!(name.starts_with(".out.y4m.lanesprite-"), "{name}");
        assert_eq!(temp_pid(name), Some(std::process::id()));
        assert_eq!(temp_pid(".a.b.lanesprite-77-3.tmp"), Some(77));
        for other in [
            "out.y4m",
            ".out.y4m.77.0.tmp",
            ".x.lanesprite-77-.tmp",
            ".x.lanesprite-77-a.tmp",
            ".x.lanesprite-pid-1.tmp",
        ] {
            assert_eq!(temp_pid(other), None, "{other}");
        }
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_swept() {
        let dir = tempfile::tempdir().expect("tempdir");
        // A PID that is not running: one past the largest the kernel hands out.
        let dead = fs::read_to_string("/proc/sys/kernel/pid_max")
            .ok()
            .and_then(|s| s.trim().parse::<u32>().ok())
            .map_or(4_194_305, |m| m + 1);
        assert!(!alive(dead));
        let old = SystemTime::now() - 2 * STALE_AFTER;
        let put = |name: &str, age: SystemTime| {
            let p = dir.path().join(name);
            let f = File::create(&p).expect("create");
            f.set_modified(age).expect("mtime");
        };
        put(&format!(".out.y4m.lanesprite-{dead}-0.tmp"), old);
        put(
            &format!(".out.y4m.lanesprite-{dead}-1.tmp"),
            SystemTime::now(),
        );
        put(&format!(".x.lanesprite-{}-0.tmp", std::process::id()), old);
        put(".someone-else.tmp", old);
        let folder = dir.path().join(format!(".f.lanesprite-{dead}-2.tmp"));
        fs::create_dir(&folder).expect("mkdir");
        fs::write(folder.join("000000.png"), b"x").expect("w");
        File::open(&folder)
            .and_then(|f| f.set_modified(old))
            .expect("mtime");
        let removed = sweep_stale(dir.path());
        assert_eq!(removed.len(), 2, "{removed:?}");
        let left = names(dir.path());
        assert_eq!(
            left,
            vec![
                ".out.y4m.lanesprite-".to_string() + &format!("{dead}-1.tmp"),
                ".someone-else.tmp".into(),
                format!(".x.lanesprite-{}-0.tmp", std::process::id()),
            ],
            "recent, foreign and live ones stay"
        );
        // Once per folder per process.
        assert!(sweep_stale(dir.path()).is_empty());
    }

    #[test]
    fn outputs_commit_all_or_none() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        fs::write(&a, b"old a").expect("w");
        let mut o = Outputs::default();
        let sa = o.reserve(&a).expect("a");
        let sb = o.reserve(&b).expect("b");
        o.fill(sa, |w| w.write_all(b"new a")).expect("fill a");
        let e = o.fill(sb, |_| Err(io::Error::other("disk full")));
        assert!(e.is_err());
        drop(o);
        assert_eq!(fs::read(&a).expect("a"), b"old a", "nothing replaced");
        assert_eq!(names(dir.path()), vec!["a"], "no temporaries left");
        let mut o = Outputs::default();
        let sa = o.reserve(&a).expect("a");
        let sb = o.reserve(&b).expect("b");
        o.fill(sa, |w| w.write_all(b"new a")).expect("fill a");
        o.fill(sb, |w| w.write_all(b"new b")).expect("fill b");
        o.commit().expect("commit");
        assert_eq!(fs::read(&a).expect("a"), b"new a");
        assert_eq!(fs::read(&b).expect("b"), b"new b");
        assert_eq!(names(dir.path()), vec!["a", "b"]);
        // A folder that does not exist is found when reserving.
        let mut o = Outputs::default();
        let e = o.reserve(&dir.path().join("missing/c")).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: output folder not found",
                dir.path().join("missing").display()
            )
        );
    }

    #[test]
    fn a_symlinked_target_is_replaced_through_the_link() {
        let dir = tempfile::tempdir().expect("tempdir");
        let real = dir.path().join("real.csv");
        fs::write(&real, b"old").expect("w");
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink("real.csv", &link).expect("link");
        atomic_write(&link, |w| w.write_all(b"new")).expect("write");
        assert!(fs::symlink_metadata(&link)
            .expect("meta")
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&real).expect("read"), b"new");
        // A dangling link: the file it names is created, the link kept.
        let dangling = dir.path().join("d.csv");
        std::os::unix::fs::symlink("made.csv", &dangling).expect("link");
        atomic_write(&dangling, |w| w.write_all(b"made")).expect("write");
        assert_eq!(fs::read(dir.path().join("made.csv")).expect("r"), b"made");
        assert_eq!(
            names(dir.path()),
            vec!["d.csv", "link.csv", "made.csv", "real.csv"]
        );
    }

    #[test]
    fn a_named_pipe_target_is_written_into_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().expect("tempdir");
        let fifo = dir.path().join("labels.csv");
        rustix::fs::mknodat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::FileType::Fifo,
            rustix::fs::Mode::from_raw_mode(0o600),
            0,
        )
        .expect("mkfifo");
        // The read end opened first (non-blocking, so it needs no writer
        // yet): the few bytes wait in the pipe's buffer.
        use std::io::Read;
        use std::os::unix::fs::OpenOptionsExt;
        let mut reader = OpenOptions::new()
            .read(true)
            .custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32)
            .open(&fifo)
            .expect("open the read end");
        atomic_write(&fifo, |w| w.write_all(b"frame,id\n1,2\n")).expect("write");
        let mut got = Vec::new();
        let _ = reader.read_to_end(&mut got);
        assert_eq!(got, b"frame,id\n1,2\n");
        assert!(fs::symlink_metadata(&fifo)
            .expect("meta")
            .file_type()
            .is_fifo());
        assert_eq!(names(dir.path()), vec!["labels.csv"], "no temporary");
    }
}

//! Atomic file output: write a temporary file beside the target, fsync it,
//! rename it over the target. A reader never sees half a file; on error or
//! drop the temporary file is removed.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::VideoError;

static COUNTER: AtomicU64 = AtomicU64::new(0);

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
}

impl TempFile {
    /// Creates a fresh temporary file beside `target` (never overwriting anything).
    pub(crate) fn create(target: &Path) -> Result<TempFile, VideoError> {
        let dir = match target.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target
            .file_name()
            .ok_or_else(|| VideoError::malformed(target, "output path has no file name"))?
            .to_string_lossy()
            .into_owned();
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let temp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => {
                    return Ok(TempFile {
                        temp,
                        target: target.to_path_buf(),
                        file: Some(file),
                    })
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(VideoError::io(target, e)),
            }
        }
    }

    /// The open temporary file.
    pub(crate) fn file(&mut self) -> io::Result<&mut File> {
        self.file
            .as_mut()
            .ok_or_else(|| io::Error::other("temporary file already committed"))
    }

    /// A second handle on the temporary file (for a writer that must own one).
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

    /// fsyncs the temporary file and renames it to the target.
    pub(crate) fn commit(mut self) -> Result<(), VideoError> {
        let target = self.target.clone();
        let file = self.file.take();
        let result = (|| {
            let file = file.ok_or_else(|| io::Error::other("temporary file already committed"))?;
            file.sync_all()?;
            drop(file);
            fs::rename(&self.temp, &self.target)
        })();
        result.map_err(|e| VideoError::io(&target, e))?;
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
        }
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
    let result = (|| {
        let mut w = BufWriter::new(temp.file()?);
        write(&mut w)?;
        w.flush()
    })();
    result.map_err(|e| VideoError::io(path, e))?;
    temp.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let names: Vec<_> = fs::read_dir(dir.path())
            .expect("ls")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}

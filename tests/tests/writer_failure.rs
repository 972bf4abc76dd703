//! A writer that fails — the disk fills up mid-file, or the target cannot be
//! created — leaves nothing under the final name (and no temporary file),
//! and a previous file of that name untouched. The disk-full case is an
//! injected writer error (`ErrorKind::StorageFull` after N bytes), since the
//! tests run as root where a read-only directory still accepts writes; the
//! unwritable target is a file under `/sys/kernel`, which sysfs refuses to
//! create even for root.

use lanesprite::io::{atomic_write, Frame, FrameSink, Layout, VideoInfo, Y4mFileSink};
use lanesprite::scene::writer::Precision;
use lanesprite_testkit::pack_of;
use lanesprite_testkit::toy::toy_scene;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Passes `left` bytes through, then fails as a full disk does.
struct FailAfter<W> {
    inner: W,
    left: usize,
}

impl<W: Write> Write for FailAfter<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.left == 0 {
            return Err(io::Error::new(
                io::ErrorKind::StorageFull,
                "no space left on device",
            ));
        }
        let n = buf.len().min(self.left);
        let n = self.inner.write(&buf[..n])?;
        self.left -= n;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// File names in `dir`.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_full_disk_while_writing_a_pack_leaves_no_partial_pack() {
    let bytes = pack_of(&toy_scene(Layout::Yuv420, 32, 24, 2, 2, 7), Precision::I16);
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("scene.lspk");
    for left in [0, 1, 63, 64, 1000, bytes.len() / 2, bytes.len() - 1] {
        let err = atomic_write(&target, |w| FailAfter { inner: w, left }.write_all(&bytes))
            .expect_err("the write fails");
        let msg = err.to_string();
        assert!(
            msg.contains("scene.lspk") && msg.contains("no space"),
            "{msg}"
        );
        assert!(
            names(d.path()).is_empty(),
            "after {left} bytes: {:?}",
            names(d.path())
        );
    }
    // With an old pack there, it survives a failed rewrite byte for byte.
    atomic_write(&target, |w| w.write_all(&bytes)).unwrap();
    let err = atomic_write(&target, |w| {
        FailAfter {
            inner: w,
            left: 500,
        }
        .write_all(&[0xAA; 4000])
    });
    assert!(err.is_err());
    assert_eq!(std::fs::read(&target).unwrap(), bytes);
    assert_eq!(names(d.path()), ["scene.lspk"]);
}

fn frame(i: u8) -> Frame {
    let mut f = Frame::filled(Layout::Yuv420, 32, 24, [i, 128, 128]);
    f.planes[0]
        .iter_mut()
        .enumerate()
        .for_each(|(j, v)| *v = (j as u8).wrapping_add(i));
    f
}

#[test]
fn a_full_disk_while_writing_a_y4m_leaves_no_partial_file() {
    let info = VideoInfo {
        layout: Layout::Yuv420,
        width: 32,
        height: 24,
        fps: (25, 1),
        frames: None,
    };
    let per_frame = 6 + Layout::Yuv420.frame_bytes(32, 24);
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("out.y4m");
    // Fails in the header, in frame 0, between frames, in the last frame,
    // and only at the final flush (everything fits the 64 KiB buffer).
    for left in [0, 10, 100, per_frame + 40, 3 * per_frame, 5 * per_frame - 1] {
        for buffered in [false, true] {
            let result = (|| {
                let mut sink: Box<dyn FrameSink> = if buffered {
                    Box::new(Y4mFileSink::create_with(&target, &info, |f| {
                        BufWriter::with_capacity(1 << 16, FailAfter { inner: f, left })
                    })?)
                } else {
                    Box::new(Y4mFileSink::create_with(&target, &info, |f| FailAfter {
                        inner: f,
                        left,
                    })?)
                };
                for i in 0..5 {
                    sink.write_frame(&frame(i))?;
                }
                sink.finish()
            })();
            let err = result.expect_err("the disk is full before the end");
            assert!(err.to_string().contains("out.y4m"), "{err}");
            assert!(
                names(d.path()).is_empty(),
                "left {left}, buffered {buffered}: {:?}",
                names(d.path())
            );
        }
    }
    // Enough room: the file appears, complete, and only then.
    let mut sink = Y4mFileSink::create_with(&target, &info, |f| FailAfter {
        inner: f,
        left: 1 << 20,
    })
    .unwrap();
    for i in 0..5 {
        sink.write_frame(&frame(i)).unwrap();
        assert!(
            !target.exists(),
            "nothing under the final name before finish"
        );
    }
    Box::new(sink).finish().unwrap();
    assert_eq!(names(d.path()), ["out.y4m"]);
    let mut src = lanesprite::io::open(&target).unwrap();
    for i in 0..5 {
        assert_eq!(
            src.next_frame().unwrap().unwrap().planes[0],
            frame(i).planes[0]
        );
    }
    assert!(src.next_frame().unwrap().is_none());
}

/// A directory of sysfs: root cannot create files in it. `None` (the test
/// is skipped) where that does not hold.
fn unwritable_dir() -> Option<&'static Path> {
    let dir = Path::new("/sys/kernel");
    let probe = dir.join(".lanesprite-probe");
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            None
        }
        Err(_) if dir.is_dir() => Some(dir),
        Err(_) => None,
    }
}

#[test]
fn an_uncreatable_target_is_an_error_naming_it_and_creates_nothing() {
    let Some(dir) = unwritable_dir() else {
        eprintln!("skipped: no directory here refuses file creation");
        return;
    };
    let target = dir.join("lanesprite-test.lspk");
    let err = atomic_write(&target, |w| w.write_all(b"LSPK")).expect_err("cannot create");
    assert!(err.to_string().contains("lanesprite-test.lspk"), "{err}");
    assert!(!target.exists());
    let info = VideoInfo {
        layout: Layout::Mono,
        width: 8,
        height: 8,
        fps: (25, 1),
        frames: None,
    };
    let target = dir.join("lanesprite-test.y4m");
    let err = Y4mFileSink::create(&target, &info)
        .err()
        .expect("cannot create");
    assert!(err.to_string().contains("lanesprite-test.y4m"), "{err}");
    assert!(!target.exists());
    let leftovers: Vec<String> = names(dir)
        .into_iter()
        .filter(|n| n.contains("lanesprite"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

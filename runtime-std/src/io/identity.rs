//! Which command-line paths name the same file: every output is checked
//! against every input and every other output before any work starts, so
//! `analyze -a X -o X` or `render --labels SCENE` is refused instead of
//! overwriting an input.
//!
//! Identity is the file's device and inode after following symlinks (so a
//! symlink, a hard link, `./x` and `../d/x` all match). An output that does
//! not exist yet is identified by its folder's canonical path and its name
//! (a dangling symlink by where it points). Character devices, FIFOs and
//! sockets (`/dev/null`, a terminal, a pipe) are not files a run could
//! destroy and are not compared; V4L2 devices (`v4l2:/dev/videoN`) are,
//! by their canonical path. A numbered frame file (`000012.png`) inside an
//! input folder of frames counts as that folder, and any picture (`.png`,
//! `.pgm`) inside an output folder counts as the output folder (`inspect
//! --scene out/paths.png -o out` wrote `paths.png` over the pack).

use std::fmt;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

/// One path of a command line and the option it was given with.
#[derive(Clone, Debug)]
pub struct Named<'a> {
    /// The option, e.g. `--output`.
    pub option: &'static str,
    /// The path (or spec: `-`, `v4l2:/dev/video0`) as given.
    pub spec: &'a str,
}

impl<'a> Named<'a> {
    /// `option` given `spec`.
    pub fn new(option: &'static str, spec: &'a str) -> Named<'a> {
        Named { option, spec }
    }

    /// `option` given `path` (non-UTF-8 paths are compared by their lossy
    /// text only in the message, by identity otherwise).
    pub fn path(option: &'static str, path: &'a Path) -> Named<'a> {
        Named {
            option,
            spec: path.to_str().unwrap_or(""),
        }
    }
}

/// Two paths of one command naming the same file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AliasError {
    /// The output's option and path.
    pub output: (&'static str, String),
    /// The input or other output's option and path.
    pub other: (&'static str, String),
    /// Whether `other` is an input (else another output).
    pub other_is_input: bool,
    /// How the two paths meet.
    pub relation: Relation,
}

/// How an output meets another path of the same command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relation {
    /// Both name one file (after symlinks, `..` and hard links).
    SameFile,
    /// The output is a numbered frame inside the other path's folder.
    OutputInsideOther,
    /// The other path is a picture or frame inside the output's folder.
    OtherInsideOutput,
}

impl fmt::Display for AliasError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (o, op) = &self.output;
        let (a, ap) = &self.other;
        let why = match (self.other_is_input, self.relation) {
            (true, _) => "writing it would overwrite an input",
            (false, Relation::SameFile) => "two outputs cannot share a file",
            (false, _) => "one output would overwrite the other",
        };
        match self.relation {
            Relation::SameFile => write!(f, "{o} {op} and {a} {ap} are the same file: {why}"),
            Relation::OutputInsideOther => {
                write!(f, "{o} {op} lies inside the folder {a} {ap}: {why}")
            }
            Relation::OtherInsideOutput => {
                write!(f, "{a} {ap} lies inside the output folder {o} {op}: {why}")
            }
        }
    }
}

impl std::error::Error for AliasError {}

/// What a path is, for comparison.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Identity {
    /// An existing file or folder.
    Inode(u64, u64),
    /// An existing V4L2 device (or any device named with `v4l2:`).
    Device(PathBuf),
    /// A file that does not exist yet: canonical folder and name.
    Planned(PathBuf, std::ffi::OsString),
    /// Not compared (stdin/stdout, a built-in name, /dev/null, a pipe, a
    /// path whose folder does not exist either).
    Skip,
}

fn identity(spec: &str) -> (Identity, Option<(u64, u64)>) {
    if spec.is_empty() || spec == "-" || spec == "replay" && !Path::new(spec).exists() {
        return (Identity::Skip, None);
    }
    if let Some(dev) = super::v4l2::device_of(spec) {
        let p = std::fs::canonicalize(dev).unwrap_or_else(|_| PathBuf::from(dev));
        return (Identity::Device(p), None);
    }
    let path = Path::new(spec);
    match std::fs::metadata(path) {
        Ok(m) => {
            let t = m.file_type();
            if t.is_char_device() || t.is_block_device() || t.is_fifo() || t.is_socket() {
                (Identity::Skip, None)
            } else {
                let parent = parent_inode(path);
                (Identity::Inode(m.dev(), m.ino()), parent)
            }
        }
        Err(_) => {
            // A dangling symlink: the file it would create.
            let target = match std::fs::read_link(path) {
                Ok(t) if t.is_absolute() => t,
                Ok(t) => super::atomic::parent_dir(path).join(t),
                Err(_) => path.to_path_buf(),
            };
            let (Some(name), Ok(dir)) = (
                target.file_name(),
                std::fs::canonicalize(super::atomic::parent_dir(&target)),
            ) else {
                return (Identity::Skip, None);
            };
            let parent = std::fs::metadata(&dir).ok().map(|m| (m.dev(), m.ino()));
            (Identity::Planned(dir, name.to_os_string()), parent)
        }
    }
}

/// Device and inode of the folder `path` is in.
fn parent_inode(path: &Path) -> Option<(u64, u64)> {
    let dir = std::fs::canonicalize(path).ok()?;
    let m = std::fs::metadata(dir.parent()?).ok()?;
    Some((m.dev(), m.ino()))
}

/// Whether `spec` names a numbered frame file (what a folder source reads
/// or a PNG folder output writes).
fn is_frame_file(spec: &str) -> bool {
    let p = Path::new(spec);
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    matches!(ext.as_deref(), Some("png") | Some("pgm"))
        && p.file_stem()
            .and_then(|s| s.to_str())
            .is_some_and(|s| s.bytes().any(|b| b.is_ascii_digit()))
}

/// Whether `spec` names a picture (`.png`, `.pgm`): what a folder output
/// may write, under names of its own (`inspect` writes `paths.png`,
/// `NAME-sprite.png`, ...; `render` numbered frames).
fn is_picture_file(spec: &str) -> bool {
    let ext = Path::new(spec)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    matches!(ext.as_deref(), Some("png") | Some("pgm"))
}

/// Refuses any output that is the same file as an input or as another
/// output (see the module doc for what "the same" means).
pub fn check_distinct(inputs: &[Named<'_>], outputs: &[Named<'_>]) -> Result<(), AliasError> {
    let ins: Vec<_> = inputs.iter().map(|n| (n, identity(n.spec))).collect();
    let outs: Vec<_> = outputs.iter().map(|n| (n, identity(n.spec))).collect();
    let folder = |spec: &str| std::fs::metadata(spec).is_ok_and(|m| m.is_dir());
    let inode = |id: &Identity| match id {
        Identity::Inode(d, n) => Some((*d, *n)),
        _ => None,
    };
    for (k, (o, (oid, oparent))) in outs.iter().enumerate() {
        if *oid == Identity::Skip {
            continue;
        }
        let clash = |other: &Named<'_>, input: bool, relation| AliasError {
            output: (o.option, o.spec.to_string()),
            other: (other.option, other.spec.to_string()),
            other_is_input: input,
            relation,
        };
        for (i, (iid, iparent)) in &ins {
            if oid == iid {
                return Err(clash(i, true, Relation::SameFile));
            }
            // A numbered frame written into an input folder of frames, or
            // an input frame inside an output folder of frames.
            let into_input_folder = oparent.is_some()
                && *oparent == inode(iid)
                && folder(i.spec)
                && is_frame_file(o.spec);
            let input_in_output = iparent.is_some()
                && *iparent == inode(oid)
                && folder(o.spec)
                && is_picture_file(i.spec);
            if into_input_folder {
                return Err(clash(i, true, Relation::OutputInsideOther));
            }
            if input_in_output {
                return Err(clash(i, true, Relation::OtherInsideOutput));
            }
        }
        for (other, (id, parent)) in &outs[k + 1..] {
            // The same file, or a numbered frame (`--labels out/000001.png`)
            // inside a folder of frames the other output writes.
            let in_folder = |file: &Named<'_>, fparent: &Option<(u64, u64)>, dir, did| {
                fparent.is_some()
                    && *fparent == inode(did)
                    && folder(dir)
                    && is_frame_file(file.spec)
            };
            if oid == id {
                return Err(clash(other, false, Relation::SameFile));
            }
            if in_folder(o, oparent, other.spec, id) {
                return Err(clash(other, false, Relation::OutputInsideOther));
            }
            if in_folder(other, parent, o.spec, oid) {
                return Err(clash(other, false, Relation::OtherInsideOutput));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(p: &Path) -> &str {
        p.to_str().unwrap()
    }

    #[test]
    fn the_same_file_by_any_name_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.toml");
        std::fs::write(&a, "x").unwrap();
        let link = d.path().join("link.toml");
        std::os::unix::fs::symlink(&a, &link).unwrap();
        let hard = d.path().join("hard.toml");
        std::fs::hard_link(&a, &hard).unwrap();
        let dotted = d.path().join("sub/../a.toml");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        for other in [&a, &link, &hard, &dotted] {
            let e = check_distinct(
                &[Named::new("--annotations", s(&a))],
                &[Named::new("--output", s(other))],
            )
            .unwrap_err();
            assert!(e.other_is_input);
            let msg = e.to_string();
            assert!(
                msg.contains("--output") && msg.contains("--annotations"),
                "{msg}"
            );
            assert!(msg.contains("overwrite an input"), "{msg}");
        }
        let b = d.path().join("b.lspk");
        assert!(check_distinct(
            &[Named::new("--annotations", s(&a))],
            &[Named::new("--output", s(&b))]
        )
        .is_ok());
    }

    #[test]
    fn outputs_that_do_not_exist_yet_are_compared_by_folder_and_name() {
        let d = tempfile::tempdir().unwrap();
        let x = d.path().join("x.csv");
        let y = d.path().join("sub/../x.csv");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        let e = check_distinct(
            &[],
            &[Named::new("--output", s(&x)), Named::new("--labels", s(&y))],
        )
        .unwrap_err();
        assert!(!e.other_is_input);
        assert!(e.to_string().contains("two outputs"), "{e}");
        // A dangling symlink is the file it would create.
        let link = d.path().join("l.csv");
        std::os::unix::fs::symlink(&x, &link).unwrap();
        assert!(check_distinct(
            &[],
            &[
                Named::new("--output", s(&x)),
                Named::new("--labels", s(&link))
            ]
        )
        .is_err());
    }

    #[test]
    fn streams_devices_and_builtins_are_not_compared() {
        let outs = [
            Named::new("--output", "/dev/null"),
            Named::new("--labels", "/dev/null"),
        ];
        assert!(check_distinct(
            &[
                Named::new("--base", "-"),
                Named::new("--scenario", "replay")
            ],
            &outs
        )
        .is_ok());
        assert!(
            check_distinct(&[Named::new("--base", "-")], &[Named::new("--output", "-")]).is_ok()
        );
        assert!(check_distinct(
            &[Named::new("--base", "v4l2:/dev/video7")],
            &[Named::new("--output", "v4l2:/dev/video7")]
        )
        .is_err());
    }

    #[test]
    fn an_input_picture_inside_an_output_folder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("inspect");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("paths.png"), b"a pack").unwrap();
        std::fs::write(out.join("scene.lspk"), b"a pack").unwrap();
        let e = check_distinct(
            &[Named::new("--scene", s(&out.join("paths.png")))],
            &[Named::new("--output", s(&out))],
        )
        .unwrap_err();
        assert_eq!(e.relation, Relation::OtherInsideOutput);
        let msg = e.to_string();
        assert!(
            msg.contains("paths.png lies inside the output folder --output"),
            "{msg}"
        );
        assert!(!msg.contains("same file"), "{msg}");
        assert!(check_distinct(
            &[Named::new("--scene", s(&out.join("scene.lspk")))],
            &[Named::new("--output", s(&out))]
        )
        .is_ok());
    }

    #[test]
    fn an_output_frame_inside_an_output_folder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let frames = d.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        for labels in ["000001.png", "000007.png"] {
            let e = check_distinct(
                &[],
                &[
                    Named::new("--output", s(&frames)),
                    Named::new("--labels", s(&frames.join(labels))),
                ],
            );
            let e = e.unwrap_err();
            assert_eq!(e.relation, Relation::OtherInsideOutput, "{labels}");
            assert!(e.to_string().contains("inside the output folder"), "{e}");
            let e = check_distinct(
                &[],
                &[
                    Named::new("--labels", s(&frames.join(labels))),
                    Named::new("--output", s(&frames)),
                ],
            );
            let e = e.unwrap_err();
            assert_eq!(e.relation, Relation::OutputInsideOther, "{labels}");
            assert!(e.to_string().contains("lies inside the folder"), "{e}");
        }
        assert!(check_distinct(
            &[],
            &[
                Named::new("--output", s(&frames)),
                Named::new("--labels", s(&frames.join("labels.csv"))),
            ],
        )
        .is_ok());
    }

    #[test]
    fn a_frame_written_into_an_input_folder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let frames = d.path().join("frames");
        std::fs::create_dir(&frames).unwrap();
        std::fs::write(frames.join("000003.png"), b"x").unwrap();
        let e = check_distinct(
            &[Named::new("--input", s(&frames))],
            &[Named::new(
                "--save-occlusion",
                s(&frames.join("000003.png")),
            )],
        );
        let e = e.unwrap_err();
        assert_eq!(e.relation, Relation::OutputInsideOther);
        assert!(
            e.to_string()
                .contains("000003.png lies inside the folder --input"),
            "{e}"
        );
        let e = check_distinct(
            &[Named::new("--input", s(&frames))],
            &[Named::new(
                "--save-occlusion",
                s(&frames.join("000099.png")),
            )],
        );
        assert!(e.is_err(), "a new numbered frame would join the input");
        assert!(check_distinct(
            &[Named::new("--input", s(&frames))],
            &[Named::new("--output", s(&frames.join("scene.lspk")))]
        )
        .is_ok());
        assert!(check_distinct(
            &[Named::new("--base", s(&frames.join("000003.png")))],
            &[Named::new("--output", s(&frames))]
        )
        .is_err());
    }
}

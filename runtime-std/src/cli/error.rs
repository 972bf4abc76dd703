//! The CLI's error: one line for the user and the exit status that goes with
//! it (DESIGN.md: 0 success, 2 bad input or usage, 1 anything else).

use crate::text::one_line;
use std::fmt;
use std::path::Path;

/// A failed command: its one-line message and exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CliError {
    /// Exit status: 2 bad input or usage, 1 anything else.
    pub code: u8,
    /// One line naming the file (when there is one) and the fault.
    pub message: String,
    /// The termination signal that stopped the command, when one did: the
    /// process then ends by that signal after printing `message`.
    pub signal: Option<i32>,
}

impl CliError {
    /// Bad input in `file`: exit status 2.
    pub fn bad_input(file: impl AsRef<Path>, fault: impl fmt::Display) -> CliError {
        CliError {
            code: 2,
            message: one_line(&format!("{}: {fault}", file.as_ref().display())),
            signal: None,
        }
    }
    /// Bad usage (no file to name): exit status 2.
    pub fn usage(fault: impl fmt::Display) -> CliError {
        CliError {
            code: 2,
            message: one_line(&fault.to_string()),
            signal: None,
        }
    }
    /// Anything else (I/O failure, internal fault): exit status 1.
    pub fn failure(fault: impl fmt::Display) -> CliError {
        CliError {
            code: 1,
            message: one_line(&fault.to_string()),
            signal: None,
        }
    }
    /// Stopped by termination signal `sig`; `what` says what was kept.
    pub fn interrupted(sig: i32, what: impl fmt::Display) -> CliError {
        CliError {
            code: (128 + sig).clamp(0, 255) as u8,
            message: one_line(&format!("stopped by {}{what}", crate::interrupt::name(sig))),
            signal: Some(sig),
        }
    }
    /// `e`'s message with exit status 2 if `bad_input`, else 1 — or, when a
    /// termination signal has been asked for, as stopped by it: an error
    /// that follows a signal (an interrupted read, a refused commit) is
    /// reported as the stop it is.
    fn from_error(e: &dyn fmt::Display, bad_input: bool) -> CliError {
        if let Some(sig) = crate::interrupt::requested() {
            return CliError::interrupted(sig, "; nothing written");
        }
        CliError {
            code: if bad_input { 2 } else { 1 },
            message: one_line(&e.to_string()),
            signal: None,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

impl From<crate::io::VideoError> for CliError {
    fn from(e: crate::io::VideoError) -> CliError {
        CliError::from_error(&e, e.is_bad_input())
    }
}

impl From<crate::analysis::AnalyzeError> for CliError {
    fn from(e: crate::analysis::AnalyzeError) -> CliError {
        CliError::from_error(&e, e.is_bad_input())
    }
}

impl From<crate::runtime::RuntimeError> for CliError {
    fn from(e: crate::runtime::RuntimeError) -> CliError {
        CliError::from_error(&e, e.is_bad_input())
    }
}

impl From<crate::io::PackFileError> for CliError {
    fn from(e: crate::io::PackFileError) -> CliError {
        // A pack that is missing, unreadable, too large or corrupt is the
        // input's fault.
        CliError::from_error(&e, true)
    }
}

impl From<crate::scenario::LoadError> for CliError {
    fn from(e: crate::scenario::LoadError) -> CliError {
        // A missing, unreadable or broken scenario is the input's fault;
        // memory to parse it is not.
        let bad = !matches!(e.fault, crate::scenario::LoadFault::OutOfMemory(_));
        CliError::from_error(&e, bad)
    }
}

impl From<crate::annotation::AnnotationError> for CliError {
    fn from(e: crate::annotation::AnnotationError) -> CliError {
        // Broken annotations are the input's fault; memory to parse them
        // is not.
        let bad = !matches!(e, crate::annotation::AnnotationError::OutOfMemory { .. });
        CliError::from_error(&e, bad)
    }
}

impl From<crate::io::AliasError> for CliError {
    fn from(e: crate::io::AliasError) -> CliError {
        CliError::usage(e)
    }
}

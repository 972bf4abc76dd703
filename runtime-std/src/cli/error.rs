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
}

impl CliError {
    /// Bad input in `file`: exit status 2.
    pub fn bad_input(file: impl AsRef<Path>, fault: impl fmt::Display) -> CliError {
        CliError {
            code: 2,
            message: one_line(&format!("{}: {fault}", file.as_ref().display())),
        }
    }
    /// Bad usage (no file to name): exit status 2.
    pub fn usage(fault: impl fmt::Display) -> CliError {
        CliError {
            code: 2,
            message: one_line(&fault.to_string()),
        }
    }
    /// Anything else (I/O failure, internal fault): exit status 1.
    pub fn failure(fault: impl fmt::Display) -> CliError {
        CliError {
            code: 1,
            message: one_line(&fault.to_string()),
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
        let code = if e.is_bad_input() { 2 } else { 1 };
        CliError {
            code,
            message: one_line(&e.to_string()),
        }
    }
}

impl From<crate::analysis::AnalyzeError> for CliError {
    fn from(e: crate::analysis::AnalyzeError) -> CliError {
        let code = if e.is_bad_input() { 2 } else { 1 };
        CliError {
            code,
            message: one_line(&e.to_string()),
        }
    }
}

impl From<crate::runtime::RuntimeError> for CliError {
    fn from(e: crate::runtime::RuntimeError) -> CliError {
        let code = if e.is_bad_input() { 2 } else { 1 };
        CliError {
            code,
            message: one_line(&e.to_string()),
        }
    }
}

impl From<crate::io::PackFileError> for CliError {
    fn from(e: crate::io::PackFileError) -> CliError {
        // A pack that is missing, unreadable, too large or corrupt is the
        // input's fault.
        CliError {
            code: 2,
            message: one_line(&e.to_string()),
        }
    }
}

impl From<crate::scenario::LoadError> for CliError {
    fn from(e: crate::scenario::LoadError) -> CliError {
        // A missing, unreadable or broken scenario is the input's fault.
        CliError {
            code: 2,
            message: one_line(&e.to_string()),
        }
    }
}

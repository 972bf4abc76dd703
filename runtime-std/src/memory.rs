//! Memory the analysis asks for, fallibly: a buffer that cannot be had
//! (a `ulimit -v`, a small board) is a clean error naming it (exit status
//! 1), not an abort.
//!
//! Rust aborts the process when an allocation fails, and stable Rust has no
//! hook to turn that into an error. So the large buffers (the median's
//! histograms or kept frames, the occlusion counts, every track's window
//! crops) are reserved with `try_reserve` before use, each at the size its
//! stated bound gives, and the analysis probes for the memory of each step
//! before starting it ([`probe`]). What is left to the infallible allocator
//! are buffers a small fraction of those.

use std::fmt;

/// A buffer that could not be allocated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutOfMemory {
    /// What the buffer is for.
    pub what: &'static str,
    /// Bytes asked for.
    pub bytes: usize,
}

impl fmt::Display for OutOfMemory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "out of memory: {} MB for {} could not be allocated",
            self.bytes.div_ceil(1 << 20),
            self.what
        )
    }
}

impl std::error::Error for OutOfMemory {}

/// `n` copies of `value`, or [`OutOfMemory`].
pub fn filled<T: Clone>(n: usize, value: T, what: &'static str) -> Result<Vec<T>, OutOfMemory> {
    let mut v = Vec::new();
    reserve(&mut v, n, what)?;
    v.resize(n, value);
    Ok(v)
}

/// Room for `additional` more elements in `v` (exactly), or [`OutOfMemory`].
pub fn reserve<T>(
    v: &mut Vec<T>,
    additional: usize,
    what: &'static str,
) -> Result<(), OutOfMemory> {
    v.try_reserve_exact(additional).map_err(|_| OutOfMemory {
        what,
        bytes: additional.saturating_mul(std::mem::size_of::<T>()),
    })
}

/// Whether `bytes` could be allocated now (allocated and freed at once):
/// checked before a step whose buffers come from code that allocates
/// infallibly (a linear-algebra library), so a step that cannot fit fails
/// before it starts.
pub fn probe(bytes: usize, what: &'static str) -> Result<(), OutOfMemory> {
    let mut v: Vec<u8> = Vec::new();
    reserve(&mut v, bytes, what)
}

/// Peak bytes the TOML parser takes per byte of its input, at most: its
/// token list and document tree. Measured peak resident size over file
/// size: 67x for an 8 MiB annotation file of 96 000 small keys, 76x for a
/// 4 MiB scenario of one 2 M-element array, 82x for a 4 MiB scenario of
/// 43 000 instances with events; 96 leaves a margin.
pub const TOML_PARSE_BYTES_PER_BYTE: usize = 96;

/// Whether parsing `bytes` of TOML can have the memory it takes
/// ([`TOML_PARSE_BYTES_PER_BYTE`]): checked before a file is parsed, since
/// the parser allocates infallibly (an 8 MiB annotation file under `ulimit
/// -v 300000` aborted inside it).
pub fn probe_toml(bytes: usize, what: &'static str) -> Result<(), OutOfMemory> {
    probe(bytes.saturating_mul(TOML_PARSE_BYTES_PER_BYTE), what)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_sizes_are_errors_not_aborts() {
        let e = filled(usize::MAX / 4, 0u32, "a test buffer").unwrap_err();
        assert_eq!(e.what, "a test buffer");
        assert!(e.to_string().starts_with("out of memory: "), "{e}");
        assert!(probe(usize::MAX / 2, "x").is_err());
        assert_eq!(filled(3, 7u8, "small").unwrap(), vec![7, 7, 7]);
        assert!(probe(1 << 20, "a megabyte").is_ok());
    }
}

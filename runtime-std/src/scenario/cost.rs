//! What compiling a scenario costs, counted: trajectory windows evaluated
//! (lane geometry) and headways drawn (vehicles walked). Per thread, so a
//! test can compile a scenario and read how much work it took, and check
//! that it grows linearly with path length and scenario length (a pack
//! whose paths started at frame −5000 once made the stock normal.toml
//! compile for 12 s: the geometry was recomputed per generated vehicle).
//! Counting is two thread-local increments; nothing reads them on the
//! runtime's path.

use std::cell::Cell;

thread_local! {
    static WINDOWS: Cell<u64> = const { Cell::new(0) };
    static HEADWAYS: Cell<u64> = const { Cell::new(0) };
}

/// Work done on this thread so far by the scenario compiler and the
/// generated lanes' cursors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// Trajectory windows evaluated ([`super::window_at`]).
    pub windows: u64,
    /// Headways drawn: one per generated vehicle walked, in the counting
    /// walk before the first frame and again as the frames reach it.
    pub headways: u64,
}

impl Work {
    /// Both counts together.
    pub fn total(&self) -> u64 {
        self.windows + self.headways
    }

    /// The work done between `earlier` and `self`.
    pub fn since(&self, earlier: Work) -> Work {
        Work {
            windows: self.windows - earlier.windows,
            headways: self.headways - earlier.headways,
        }
    }
}

/// The counts on this thread so far.
pub fn so_far() -> Work {
    Work {
        windows: WINDOWS.with(Cell::get),
        headways: HEADWAYS.with(Cell::get),
    }
}

/// Counts one window evaluated.
pub(super) fn window() {
    WINDOWS.with(|c| c.set(c.get() + 1));
}

/// Counts one headway drawn.
pub(super) fn headway() {
    HEADWAYS.with(|c| c.set(c.get() + 1));
}

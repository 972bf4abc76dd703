//! Termination signals: SIGINT (Ctrl-C), SIGTERM (systemd, `kill`), SIGHUP
//! (a closed terminal) end a run cleanly, and SIGXFSZ is reported as the
//! write error it causes.
//!
//! The mechanism, in two stages:
//! 1. The first signal only sets a flag ([`requested`]). Work loops check it
//!    once per frame and stop as the output's kind says: a Y4M file and a
//!    pack are complete or absent, so their temporaries are dropped
//!    (removed); a stream (stdout, V4L2) and a PNG folder keep what was
//!    written, with the labels of exactly those frames committed. The
//!    command reports the frames written and the process ends by the same
//!    signal ([`die`]), so a shell or systemd sees why.
//! 2. If the process is still running [`GRACE`] later (blocked writing to a
//!    stalled pipe, waiting for a trigger line, inside a long step), or on a
//!    second signal, the signal thread removes every registered temporary
//!    itself ([`crate::io::remove_all`]: no commit can happen after it),
//!    reports the frames written and ends the process.
//!
//! SIGXFSZ (a file over `ulimit -f`) would kill the process with a core dump
//! and no cleanup; with a handler installed the write fails with `EFBIG`
//! instead, an I/O error like a full disk: exit status 1, temporaries
//! removed.
//!
//! A process killed by SIGKILL leaves its temporaries; the next run that
//! writes into the same folder removes them ([`crate::io::sweep_stale`]).

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
use signal_hook::iterator::Signals;
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How long the work gets to stop by itself after the first signal.
pub const GRACE: Duration = Duration::from_secs(2);

/// The signal that asked us to stop (0: none).
static STOP: AtomicI32 = AtomicI32::new(0);
/// Frames written so far by the running job (`u64::MAX`: no job counts).
static FRAMES: AtomicU64 = AtomicU64::new(u64::MAX);
/// Held by whoever ends the process: the main thread's report and the
/// signal thread's cleanup never both run.
static ENDING: Mutex<()> = Mutex::new(());

/// Installs the handlers and the signal thread (once, from `main`).
pub fn install() -> std::io::Result<()> {
    signal_hook::flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false)))?;
    let mut signals = Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if STOP
                    .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
                    .is_ok()
                {
                    // The first: give the work its grace period.
                    let _ = std::thread::Builder::new()
                        .name("grace".into())
                        .spawn(move || {
                            std::thread::sleep(GRACE);
                            hard_stop(sig);
                        });
                } else {
                    hard_stop(sig);
                }
            }
        })?;
    Ok(())
}

/// The signal number if a termination signal asked us to stop.
pub fn requested() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The name of a signal (`SIGTERM`), for messages.
pub fn name(sig: i32) -> String {
    signal_hook::low_level::signal_name(sig).map_or_else(|| format!("signal {sig}"), str::to_string)
}

/// Notes that `n` frames have been written (what a report after a signal says).
pub fn frames_written(n: u64) {
    FRAMES.store(n, Ordering::Relaxed);
}

/// The signal thread's stop: temporaries removed, one line, end by `sig`.
fn hard_stop(sig: i32) {
    let _end = ENDING.lock().unwrap_or_else(|p| p.into_inner());
    let removed = crate::io::remove_all();
    let frames = match FRAMES.load(Ordering::Relaxed) {
        u64::MAX => String::new(),
        n => format!(" after {n} frames written"),
    };
    let temps = match removed {
        0 => String::new(),
        1 => "; 1 temporary file removed".into(),
        n => format!("; {n} temporary files removed"),
    };
    let _ = writeln!(
        std::io::stderr(),
        "lanesprite: stopped by {}{frames}{temps}",
        name(sig)
    );
    end(sig)
}

/// Ends the process by `sig` after the main thread has reported (so the
/// parent sees the signal, as without a handler).
pub fn die(sig: i32) -> ! {
    let _end = ENDING.lock().unwrap_or_else(|p| p.into_inner());
    end(sig)
}

fn end(sig: i32) -> ! {
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    let _ = signal_hook::low_level::emulate_default_handler(sig);
    // Only if the default action could not be restored.
    std::process::exit(128 + sig)
}

//! `lanesprite`: analyse a traffic video into a scene pack, render new
//! traffic from it. See `lanesprite --help`.

use clap::Parser;
use lanesprite::cli::{run, Cli};
use std::process::ExitCode;

fn main() -> ExitCode {
    // A panic is a bug; the user still gets one line and status 1.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .unwrap_or_else(|| {
                info.payload()
                    .downcast_ref::<String>()
                    .cloned()
                    .unwrap_or_else(|| "panic".into())
            });
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("lanesprite: internal error: {msg}{at}");
    }));
    let cli = Cli::parse();
    if let Err(e) = lanesprite::interrupt::install() {
        eprintln!("lanesprite: cannot install the signal handlers: {e}");
        return ExitCode::from(1);
    }
    let result = std::panic::catch_unwind(|| run(cli));
    // Stopped by a termination signal: report (when the command has not)
    // and end by that signal.
    if let Some(sig) = lanesprite::interrupt::requested() {
        match &result {
            Ok(Err(e)) => eprintln!("lanesprite: {e}"),
            Ok(Ok(())) => {}
            Err(_) => eprintln!(
                "lanesprite: stopped by {}",
                lanesprite::interrupt::name(sig)
            ),
        }
        lanesprite::interrupt::die(sig);
    }
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("lanesprite: {e}");
            ExitCode::from(e.code)
        }
        Err(_) => ExitCode::from(1),
    }
}

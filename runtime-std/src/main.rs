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
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("lanesprite: {e}");
            ExitCode::from(e.code)
        }
        Err(_) => ExitCode::from(1),
    }
}

//! Command-line interface: the subcommands of DESIGN.md.

use crate::cli::error::CliError;
use clap::{Parser, Subcommand};
use std::io::Write;

/// Write one line of a report to stdout. A reader that went away (`| head`)
/// is not an error of ours: the rest of the report is dropped quietly
/// instead of `println!` panicking on the broken pipe.
pub fn say(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_fmt(args).and_then(|_| out.write_all(b"\n"));
}

/// `println!` for reports, through [`say`].
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::cli::say(format_args!($($t)*)) };
}

pub mod analyze;
pub mod annotate;
pub mod bench;
pub mod check_sheet;
pub mod demo;
pub mod error;
pub mod eval;
pub mod inspect;
pub mod progress;
pub mod render;

/// Render new traffic footage for one fixed camera from a short real video of it.
#[derive(Parser, Debug)]
#[command(name = "lanesprite", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Analyse a video plus key-frame annotations into a scene pack.
    Analyze(analyze::AnalyzeArgs),
    /// Propose key windows and masks from the video alone (no hand annotation).
    Annotate(annotate::AnnotateArgs),
    /// Analyse a clip in memory and score replays against its real frames.
    Eval(eval::EvalArgs),
    /// Write the pictures a user checks an analysis by.
    Inspect(inspect::InspectArgs),
    /// Render a scenario from a scene pack into a file, stdout, PNGs or a V4L2 device.
    Render(render::RenderArgs),
    /// Render the example scenarios from the built-in scene pack.
    Demo(demo::DemoArgs),
    /// The speed/accuracy trade on a real clip: one CSV row per setting, an SVG plot.
    Bench(bench::BenchArgs),
}

/// Run one parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Analyze(a) => analyze::run(a),
        Command::Annotate(a) => annotate::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Render(a) => render::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Bench(a) => bench::run(a),
    }
}

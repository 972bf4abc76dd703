//! Command-line interface: the subcommands of DESIGN.md.

use crate::error::CliError;
use clap::{Parser, Subcommand};

pub mod analyze;
pub mod eval;
pub mod inspect;
pub mod progress;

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
    /// Analyse a clip in memory and score replays against its real frames.
    Eval(eval::EvalArgs),
    /// Write the pictures a user checks an analysis by.
    Inspect(inspect::InspectArgs),
}

/// Run one parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Analyze(a) => analyze::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Eval(a) => eval::run(a),
    }
}

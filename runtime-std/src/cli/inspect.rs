//! `lanesprite inspect`.

use crate::error::CliError;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `inspect`.
#[derive(Args, Debug)]
#[command(after_help = "Example:\n  lanesprite inspect --scene scene.lspk --output inspect/")]
pub struct InspectArgs {
    /// Scene pack to inspect.
    #[arg(long, short)]
    pub scene: PathBuf,
    /// Folder for the pictures.
    #[arg(long, short)]
    pub output: PathBuf,
}

/// Run `inspect`.
pub fn run(_args: InspectArgs) -> Result<(), CliError> {
    Err(CliError::failure("inspect: not built yet"))
}

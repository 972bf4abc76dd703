//! `lanesprite analyze`.

use crate::error::CliError;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `analyze`.
#[derive(Args, Debug)]
#[command(
    after_help = "Example:\n  lanesprite analyze --input clip.y4m --annotations cars.toml --output scene.lspk"
)]
pub struct AnalyzeArgs {
    /// Input video: .y4m, a folder of numbered PNG/PGM frames, or anything ffmpeg reads.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Key-frame annotations (TOML, a LabelMe JSON file or a folder of them).
    #[arg(long, short)]
    pub annotations: PathBuf,
    /// Scene pack to write.
    #[arg(long, short)]
    pub output: PathBuf,
    /// Most PCA levels kept per vehicle.
    #[arg(long, default_value_t = 20)]
    pub levels: usize,
}

/// Run `analyze`.
pub fn run(_args: AnalyzeArgs) -> Result<(), CliError> {
    Err(CliError::failure("analyze: not built yet"))
}

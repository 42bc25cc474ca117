//! `paquad frame` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct FrameArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: FrameArgs) -> CliResult {
    Err(CliError::failure("`paquad frame` is not implemented yet"))
}

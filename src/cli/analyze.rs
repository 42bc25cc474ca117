//! `paquad analyze` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct AnalyzeArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: AnalyzeArgs) -> CliResult {
    Err(CliError::failure("`paquad analyze` is not implemented yet"))
}

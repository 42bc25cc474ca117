//! `paquad export` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: ExportArgs) -> CliResult {
    Err(CliError::failure("`paquad export` is not implemented yet"))
}

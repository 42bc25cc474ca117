//! `paquad compare` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: CompareArgs) -> CliResult {
    Err(CliError::failure("`paquad compare` is not implemented yet"))
}

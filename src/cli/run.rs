//! `paquad run` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: RunArgs) -> CliResult {
    Err(CliError::failure("`paquad run` is not implemented yet"))
}

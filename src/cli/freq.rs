//! `paquad freq` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct FreqArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: FreqArgs) -> CliResult {
    Err(CliError::failure("`paquad freq` is not implemented yet"))
}

//! `paquad bench` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: BenchArgs) -> CliResult {
    Err(CliError::failure("`paquad bench` is not implemented yet"))
}

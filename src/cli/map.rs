//! `paquad map` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: MapArgs) -> CliResult {
    Err(CliError::failure("`paquad map` is not implemented yet"))
}

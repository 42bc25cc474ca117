//! `paquad table2` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct Table2Args {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: Table2Args) -> CliResult {
    Err(CliError::failure("`paquad table2` is not implemented yet"))
}

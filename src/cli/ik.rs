//! `paquad ik` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: IkArgs) -> CliResult {
    Err(CliError::failure("`paquad ik` is not implemented yet"))
}

//! `paquad calibrate` (not built yet).

use super::{CliError, CliResult};

#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(_args: CalibrateArgs) -> CliResult {
    Err(CliError::failure("`paquad calibrate` is not implemented yet"))
}

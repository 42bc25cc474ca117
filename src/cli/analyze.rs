//! `paquad analyze DIR [--study FILE] [--out OUT] [--quiet]`: fit, score and rank again from the
//! records of a results directory, without evaluating the model. `--study` overrides the
//! `[surrogate]`, `[reliability]` and `[export]` settings (not the design). Combines all shards'
//! records. `--out` writes the analysis to OUT and leaves DIR as it was.

use std::path::PathBuf;

use super::run::cli_error;
use super::{CliError, CliResult};
use paquad::study::config::StudyConfig;
use paquad::study::results::reanalyze;

/// Arguments of `paquad analyze`.
#[derive(Debug, clap::Args)]
pub struct AnalyzeArgs {
    /// The results directory.
    pub dir: PathBuf,
    /// A study file whose [surrogate], [reliability] and [export] settings replace the run's.
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Write the analysis (tables, report, plots, study.toml, manifest) to this directory
    /// instead of DIR, which is only read.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Arrays of the study (design points, responses) larger than this many bytes wait in
    /// scratch files in the temporary directory ($TMPDIR), as for `run`; 0 spills every array.
    /// The results are the same bits.
    #[arg(long, value_name = "BYTES", default_value_t = paquad::study::results::Spill::DEFAULT_BYTES)]
    pub spill_above: usize,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run the command.
pub fn run(args: AnalyzeArgs) -> CliResult {
    let over = match &args.study {
        Some(p) => Some(StudyConfig::load(p).map_err(|e| CliError::input(e.to_string()))?),
        None => None,
    };
    let spill = paquad::study::results::Spill::above(args.spill_above);
    let m = reanalyze(&args.dir, over.as_ref(), args.out.as_deref(), spill).map_err(cli_error)?;
    if !args.quiet {
        eprintln!(
            "paquad: analyzed {} samples of study {} ({} failed); results in {}",
            m.n_points,
            m.study,
            m.n_failed,
            args.out.as_ref().unwrap_or(&args.dir).display()
        );
        if let Ok(a) = paquad::study::results::read_analysis(&args.dir) {
            eprint!("{}", super::summary::warnings(&a));
        }
    }
    Ok(())
}

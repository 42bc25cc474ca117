//! `paquad bench [--evaluations N] [--threads T] [--seed S] [--spread 0.1] [--pose Z,A,B,G]
//! [--modes 6] [--shapes] [--mechanism FILE] [--json] [--quiet]`: times N full evaluations of
//! the PaQuad PM at random parameter sets (uniform +-spread around the mechanism's values,
//! seeded) and reports the throughput.

use super::ik::{load_mechanism, parse_pose};
use super::{CliError, CliResult};
use paquad::io::progress::progress_for;
use paquad::workbench::bench::{run_bench, BenchError, BenchSpec};
use std::path::PathBuf;

/// Arguments of `paquad bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Number of evaluations.
    #[arg(long, default_value_t = 200)]
    pub evaluations: usize,
    /// Threads (default 1: the cost of one evaluation on one core).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Seed of the random parameter sets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Relative half-width of the uniform parameter distribution.
    #[arg(long, default_value_t = 0.1)]
    pub spread: f64,
    /// Pose `Z,ALPHA,BETA,GAMMA` (m, rad); default pose I of Table 2.
    #[arg(long, default_value = "1,0,0,0", allow_hyphen_values = true)]
    pub pose: String,
    /// Modes per evaluation.
    #[arg(long, default_value_t = 6)]
    pub modes: usize,
    /// Also compute the mode shapes (eigenvectors).
    #[arg(long)]
    pub shapes: bool,
    /// Mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Print JSON instead of a text line.
    #[arg(long)]
    pub json: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run `paquad bench`.
pub fn run(args: BenchArgs) -> CliResult {
    if args.threads == 0 {
        return Err(CliError::input("--threads must be at least 1"));
    }
    let pose = parse_pose(&args.pose)?;
    let mech = load_mechanism(&args.mechanism)?;
    let spec = BenchSpec {
        evaluations: args.evaluations,
        threads: args.threads,
        seed: args.seed,
        spread: args.spread,
        pose,
        n_modes: args.modes,
        want_shapes: args.shapes,
    };
    let progress = progress_for(args.quiet || args.json);
    let r = run_bench(&mech, &spec, progress.as_ref()).map_err(|e| match e {
        BenchError::Field { .. } => CliError::input(format!("--{e}")),
        BenchError::Threads { .. } => CliError::failure(e.to_string()),
    })?;
    if r.failed == r.evaluations {
        return Err(CliError::failure(format!(
            "all {} evaluations failed (pose {} unreachable?)",
            r.evaluations, args.pose
        )));
    }
    if args.quiet {
        return Ok(());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r).map_err(|e| CliError::failure(e.to_string()))?);
    } else {
        println!(
            "{} evaluations ({} failed) on {} thread(s): {:.3} ms per evaluation (median {:.3} ms), {:.1} evaluations/s, wall {:.3} s, {} free DoFs",
            r.evaluations,
            r.failed,
            r.threads,
            r.seconds_per_evaluation * 1e3,
            r.median_seconds_per_evaluation * 1e3,
            r.evaluations_per_second,
            r.wall_seconds,
            r.n_free_dofs
        );
    }
    Ok(())
}

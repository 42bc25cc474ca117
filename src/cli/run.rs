//! `paquad run STUDY.toml [--out DIR] [--threads N] [--quiet] [--force] [--resume]
//! [--shard K/N] [--dry-run]`: the whole study pipeline into a results directory (`--dry-run`:
//! the plan only, see `plan.rs`).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::{CliError, CliResult};
use paquad::io::progress::progress_for;
use paquad::study::config::StudyConfig;
use paquad::study::results::{run as run_study, RunOptions, StudyError};

/// Arguments of `paquad run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The study file (TOML; see docs/study-file.md).
    pub study: PathBuf,
    /// Results directory (default: results/<study name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Evaluation threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Overwrite an existing results directory.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Continue an interrupted run from its records (evaluates only what is missing).
    #[arg(long)]
    pub resume: bool,
    /// Evaluate only shard K of N (K from 0), e.g. `--shard 1/4`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Validate everything and print the plan (design, model, estimated time); write nothing.
    #[arg(long, conflicts_with_all = ["force", "resume"])]
    pub dry_run: bool,
    /// Arrays of the study (design points, responses) larger than this many bytes wait in
    /// scratch files in the temporary directory ($TMPDIR) instead of memory, so that memory
    /// stays flat in the number of samples; 0 spills every array. The results are the same bits.
    #[arg(long, value_name = "BYTES", default_value_t = paquad::study::results::Spill::DEFAULT_BYTES)]
    pub spill_above: usize,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// A study error as the command line says it: the library's message, the advice that names
/// this front end's flags, and the exit code (2 bad input, 1 failure, 130 interrupted).
pub fn cli_error(e: StudyError) -> CliError {
    let advice = match &e {
        StudyError::BadShard { .. } => return CliError::input(format!("--{e}")),
        StudyError::Override { .. } => return CliError::input(format!("--study {e}")),
        StudyError::Interrupted { resume, .. } => {
            let shard = resume.shard.map(|(k, n)| format!(" --shard {k}/{n}")).unwrap_or_default();
            return CliError::interrupted(format!(
                "{e}; continue with `paquad run {} --out {}{shard} --resume`",
                resume.study.display(),
                resume.out.display()
            ));
        }
        StudyError::DirectoryNotEmpty(_) => " (use --force to overwrite, --resume to continue)",
        StudyError::ModelInputChanged { .. } => " (use --force to start over)",
        StudyError::ForeignDirectory(_) => "; refusing to clear it even with --force",
        StudyError::ShardExists { .. } => " (use --resume to continue it, --force to redo it)",
        StudyError::Incomplete { .. } => "; finish the run with --resume",
        StudyError::NoAnalysis { .. } => "; run `paquad analyze` first",
        StudyError::InUse { parts, .. } if !parts.is_empty() => "; wait for the shards to finish",
        StudyError::InUse { .. } => "; wait for it to finish (one writer per results directory)",
        _ => "",
    };
    let message = format!("{e}{advice}");
    if e.is_input() {
        CliError::input(message)
    } else {
        CliError::failure(message)
    }
}

/// A flag set by the first Ctrl-C (SIGINT) or SIGTERM: the evaluation stops after the samples in
/// flight, whose records are complete, and the command says how to resume (exit code 130). A
/// second Ctrl-C exits at once (the records stay valid: each line is complete or dropped).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registration fails only on invalid signals; without it Ctrl-C kills as usual.
        let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag));
        let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        // External commands run in their own process groups (the terminal's Ctrl-C does not
        // reach them): kill them, so that the run stops at once and leaves no process behind.
        // SAFETY: the action is one atomic store, async-signal-safe.
        let _ = unsafe { signal_hook::low_level::register(sig, paquad::models::command::interrupt) };
    }
    flag
}

/// Parse `K/N`.
pub fn parse_shard(s: &str) -> CliResult<(usize, usize)> {
    let bad = || CliError::input(format!("--shard {s:?}: expected K/N with 0 <= K < N, e.g. 0/4"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n) = (k.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Run the command.
pub fn run(args: RunArgs) -> CliResult {
    if args.dry_run {
        if let Some(s) = &args.shard {
            parse_shard(s)?;
        }
        return super::plan::show(&args.study, args.out.as_deref(), args.threads, 5);
    }
    let cfg = StudyConfig::load(&args.study).map_err(|e| CliError::input(e.to_string()))?;
    let threads = match args.threads {
        Some(0) => return Err(CliError::input("--threads: must be at least 1, got 0")),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let shard = match &args.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let spill = paquad::study::results::Spill::above(args.spill_above);
    let opts = RunOptions { out: out.clone(), threads, force: args.force, resume: args.resume, shard, spill };
    let progress = progress_for(args.quiet);
    let stop = interrupt_flag();
    let m = run_study(&cfg, &opts, progress.as_ref(), &stop).map_err(cli_error)?;
    if !args.quiet {
        if m.complete {
            eprintln!(
                "paquad: study {} done: {} samples ({} failed) in {:.2} s ({} threads); results in {}",
                m.study,
                m.n_points,
                m.n_failed,
                m.timings.total,
                m.threads,
                out.display()
            );
            match paquad::study::results::read_analysis(&out) {
                Ok(a) => eprint!("{}", super::summary::render(&a, &out)),
                Err(e) => eprintln!("paquad: no summary: {e}"),
            }
        } else if shard.1 > 1 {
            eprintln!(
                "paquad: shard {}/{} of study {} done ({} failed, {} missing); combine the shards with `paquad analyze {}`",
                shard.0,
                shard.1,
                m.study,
                m.n_failed,
                m.n_missing,
                out.display()
            );
        } else {
            eprintln!("paquad: study {}: {} samples missing; continue with --resume", m.study, m.n_missing);
        }
    }
    Ok(())
}

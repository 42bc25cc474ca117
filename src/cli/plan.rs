//! `paquad plan STUDY.toml [--out DIR] [--threads N] [--evaluations N]` (also `paquad run
//! STUDY.toml --dry-run`): validate everything, print the design, the model and the estimated
//! time from a few timed evaluations, and write nothing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::run::cli_error;
use super::{CliError, CliResult};
use paquad::doe::Distribution;
use paquad::study::config::StudyConfig;
use paquad::study::plan::{plan, Plan};

/// Arguments of `paquad plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The study file (TOML; see docs/study-file.md).
    pub study: PathBuf,
    /// Results directory the run would write (default: results/<study name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Evaluation threads the estimate assumes (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Design points evaluated to estimate the time (0: none).
    #[arg(long, default_value_t = 5)]
    pub evaluations: usize,
}

/// `v` to 6 significant digits, without trailing noise (2.4000000000000004 -> 2.4).
fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = 6 - v.abs().log10().ceil() as i32;
    if digits <= 0 {
        return format!("{v}");
    }
    let f = 10f64.powi(digits);
    format!("{}", (v * f).round() / f)
}

fn seconds(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.0} us", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The plan as text.
pub fn render(p: &Plan, out: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "study {} ({}), seed {}", p.study, p.study_file.display(), p.seed);
    let _ = writeln!(s, "model: kind {}", p.model_kind);
    for (k, v) in &p.model_settings {
        let _ = writeln!(s, "  {k}: {v}");
    }
    for i in &p.model_inputs {
        let _ = writeln!(s, "  input [model] {}: {} (sha256 {})", i.field, i.resolved, i.sha256);
    }
    let _ = writeln!(s, "responses: {}", p.responses.join(", "));
    let _ = writeln!(s, "parameters ({}):", p.parameters.len());
    let w = p.parameters.iter().map(|q| q.name.len()).max().unwrap_or(4);
    for q in &p.parameters {
        let unit = if q.unit.is_empty() { String::new() } else { format!(" {}", q.unit) };
        let dist = match q.distribution {
            Distribution::Uniform { lower, upper } => format!("uniform [{}, {}]{unit}", num(lower), num(upper)),
            Distribution::Normal { mean, std_dev } => {
                format!("normal mean {}, std_dev {}{unit}", num(mean), num(std_dev))
            }
        };
        let _ = writeln!(s, "  {:w$}  nominal {}{unit}, {dist}", q.name, num(q.nominal));
    }
    let _ = writeln!(s, "design: sampler {}, {} points", p.sampler, p.n_points);
    for o in &p.orders {
        let _ = writeln!(
            s,
            "  order {}: {} terms, {} training + {} validation points",
            o.order, o.terms, o.train, o.validation
        );
    }
    let sets: Vec<String> = p.sets.iter().map(|x| format!("{} ({})", x.name, x.size)).collect();
    let _ = writeln!(s, "  sets in design order: {}", sets.join(", "));
    let _ = writeln!(s, "order selection: {}", p.selection);
    match &p.reliability {
        Some((r, a, m)) => {
            let _ = writeln!(s, "reliability: g = {r} - {a}, moments {m}");
        }
        None => {
            let _ = writeln!(s, "reliability: none");
        }
    }
    match &p.timing {
        Some(t) => {
            let _ = writeln!(
                s,
                "estimated evaluation time: {} on {} threads ({} per evaluation, from {} timed evaluations{})",
                seconds(t.estimated_seconds),
                t.threads,
                seconds(t.seconds_per_evaluation),
                t.evaluations,
                match (&t.first_error, t.failed) {
                    (Some(e), n) => format!("; {n} failed, first: {e}"),
                    _ => String::new(),
                }
            );
        }
        None => {
            let _ = writeln!(s, "estimated evaluation time: not measured");
        }
    }
    let state = if !out.exists() {
        "does not exist yet".to_string()
    } else if out.is_dir() && std::fs::read_dir(out).map(|mut d| d.next().is_none()).unwrap_or(false) {
        "exists, empty".to_string()
    } else {
        "exists (a plain run refuses it: --force overwrites, --resume continues)".to_string()
    };
    let _ = writeln!(s, "results directory: {} ({state})", out.display());
    let _ = writeln!(s, "nothing written (plan only)");
    s
}

/// Print the plan of a study (for `plan` and `run --dry-run`).
pub fn show(study: &Path, out: Option<&Path>, threads: Option<usize>, evaluations: usize) -> CliResult {
    let cfg = StudyConfig::load(study).map_err(|e| CliError::input(e.to_string()))?;
    let threads = match threads {
        Some(0) => return Err(CliError::input("--threads: must be at least 1, got 0")),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let p = plan(&cfg, threads, evaluations).map_err(cli_error)?;
    print!("{}", render(&p, &out));
    Ok(())
}

/// Run the command.
pub fn run(args: PlanArgs) -> CliResult {
    show(&args.study, args.out.as_deref(), args.threads, args.evaluations)
}

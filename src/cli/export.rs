//! `paquad export DIR [--top N | --min-index X] [--format csv|json|toml] [--out FILE]`: the
//! ranked design variables of a results directory. Without `--top`/`--min-index` the study's
//! `[export]` selection is used. The TOML form is a `[parameters]` fragment (include list and
//! per-parameter distributions) that a later study can use as its parameter block.

use std::fmt::Write;
use std::path::PathBuf;

use super::run::cli_error;
use super::{CliError, CliResult};
use paquad::doe::{select, Selection};
use paquad::io::tables::{atomic_write_bytes, Table};
use paquad::study::config::{DistributionSpec, StudyConfig};
use paquad::study::lock::lock_dir;
use paquad::study::results::read_analysis;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// CSV table.
    Csv,
    /// JSON array.
    Json,
    /// A `[parameters]` fragment of a study file.
    Toml,
}

/// Arguments of `paquad export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The results directory.
    pub dir: PathBuf,
    /// The N highest-ranked variables.
    #[arg(long, conflicts_with = "min_index")]
    pub top: Option<usize>,
    /// The variables whose ranking index is at least X.
    #[arg(long)]
    pub min_index: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Write to this file instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print nothing but errors (with --out).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run the command.
pub fn run(args: ExportArgs) -> CliResult {
    // Writing a file from the directory: refused while a run or an analyze writes it.
    let _lock = match &args.out {
        Some(_) if args.dir.is_dir() => Some(lock_dir(&args.dir).map_err(cli_error)?),
        _ => None,
    };
    let a = read_analysis(&args.dir).map_err(cli_error)?;
    let s = a.sensitivity.as_ref().ok_or_else(|| {
        CliError::input(format!(
            "{}: the study has no [reliability] section, so no ranked design variables",
            args.dir.display()
        ))
    })?;
    // Sensitivities that are zero to double precision rank nothing: refuse rather than export
    // an order of zeros.
    if let Some(w) = a.warnings.iter().find(|w| matches!(w, paquad::study::warnings::Warning::AllowableFar { .. })) {
        return Err(CliError::input(format!(
            "{}: no design variables to export: {w} (then rerun `paquad analyze {} --study FILE`)",
            args.dir.display(),
            args.dir.display()
        )));
    }
    if args.top == Some(0) {
        return Err(CliError::input("--top: must be at least 1, got 0"));
    }
    if let Some(x) = args.min_index {
        if !x.is_finite() {
            return Err(CliError::input(format!("--min-index: must be finite, got {x}")));
        }
    }
    let chosen = match (args.top, args.min_index) {
        (Some(n), _) => select(&s.ranked, Selection::Top(n)),
        (None, Some(x)) => select(&s.ranked, Selection::MinIndex(x)),
        (None, None) => s.ranked.iter().filter(|r| s.exported.contains(&r.name)).cloned().collect(),
    };
    let text = match args.format {
        Format::Json => {
            let mut t = serde_json::to_string_pretty(&chosen).map_err(|e| CliError::failure(e.to_string()))?;
            t.push('\n');
            t
        }
        Format::Csv => {
            let tmp = std::env::temp_dir().join(format!("paquad-export-{}.csv", std::process::id()));
            Table::new("design_variables")
                .u64("rank", chosen.iter().map(|v| v.rank as u64).collect())
                .str("parameter", chosen.iter().map(|v| v.name.clone()).collect())
                .f64("nominal", chosen.iter().map(|v| v.nominal).collect())
                .f64("lower", chosen.iter().map(|v| v.lower).collect())
                .f64("upper", chosen.iter().map(|v| v.upper).collect())
                .f64("index", chosen.iter().map(|v| v.index).collect())
                .f64("kappa", chosen.iter().map(|v| v.kappa).collect())
                .f64("sigma", chosen.iter().map(|v| v.sigma).collect())
                .f64("epsilon", chosen.iter().map(|v| v.epsilon).collect())
                .write_csv(&tmp)
                .map_err(|e| CliError::failure(e.to_string()))?;
            let t = std::fs::read_to_string(&tmp).map_err(|e| CliError::failure(e.to_string()))?;
            let _ = std::fs::remove_file(&tmp);
            t
        }
        Format::Toml => {
            let cfg = StudyConfig::load(&args.dir.join("study.toml")).map_err(|e| CliError::input(e.to_string()))?;
            let mut t = String::new();
            let _ = writeln!(
                t,
                "# Design variables exported from study `{}` (response {}, order {}, {} moments, ranking: {}).",
                a.study, s.response, s.order, s.method, s.ranking
            );
            let _ = writeln!(t, "[parameters]");
            let names: Vec<String> = chosen.iter().map(|v| format!("{:?}", v.name)).collect();
            let _ = writeln!(t, "include = [{}]", names.join(", "));
            for v in &chosen {
                let p = cfg.parameters.iter().find(|p| p.name == v.name).ok_or_else(|| {
                    CliError::input(format!("{}: parameter {} is not in study.toml", args.dir.display(), v.name))
                })?;
                let _ = writeln!(t, "\n# rank {}, index {:.6}", v.rank, v.index);
                let _ = writeln!(t, "[parameters.overrides.{}]", v.name);
                let _ = writeln!(t, "nominal = {:?}", p.nominal);
                match p.distribution {
                    DistributionSpec::Uniform { lower, upper } => {
                        let _ = writeln!(t, "distribution = \"uniform\"\nlower = {lower:?}\nupper = {upper:?}");
                    }
                    DistributionSpec::Normal { mean, std_dev } => {
                        let _ = writeln!(t, "distribution = \"normal\"\nmean = {mean:?}\nstd_dev = {std_dev:?}");
                    }
                }
                if !p.unit.is_empty() {
                    let _ = writeln!(t, "unit = {:?}", p.unit);
                }
            }
            t
        }
    };
    match &args.out {
        Some(p) => {
            atomic_write_bytes(p, text.as_bytes()).map_err(|e| CliError::input(e.to_string()))?;
            if !args.quiet {
                eprintln!("paquad: {} design variables written to {}", chosen.len(), p.display());
            }
        }
        None => print!("{text}"),
    }
    Ok(())
}

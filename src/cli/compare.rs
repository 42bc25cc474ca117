//! `paquad compare DIR [DIR ...] [--csv FILE] [--quiet]`: the paper's Table 4 comparison of
//! surrogate orders (validation RS, RAAE, RMAE, RMSE) for every run and response, as a terminal
//! table and a CSV file (default `DIR/compare.csv` for one directory, `./compare.csv` for
//! several).

use std::path::PathBuf;

use super::run::cli_error;
use super::{CliError, CliResult};
use paquad::io::tables::Table;
use paquad::study::analysis::FitSummary;
use paquad::study::config::StudyConfig;
use paquad::study::results::read_analysis;

/// Arguments of `paquad compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Results directories.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where to write the CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print nothing but errors (the CSV is still written).
    #[arg(long, short)]
    pub quiet: bool,
}

fn fmt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.5}")).unwrap_or_else(|| "-".into())
}

/// Run the command.
pub fn run(args: CompareArgs) -> CliResult {
    let mut rows: Vec<(String, String, FitSummary)> = Vec::new();
    let mut text = String::new();
    for dir in &args.dirs {
        let a = read_analysis(dir).map_err(cli_error)?;
        // The model's published accuracy table, when the study's model has one.
        let reference = StudyConfig::load(&dir.join("study.toml"))
            .ok()
            .and_then(|c| c.model.reference(&c.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>()));
        for (resp, sel) in &a.selected {
            let fits: Vec<&FitSummary> = a.fits.iter().filter(|f| &f.response == resp).collect();
            text.push_str(&format!(
                "{} ({}), response {resp}, selected order {}\n",
                a.study,
                dir.display(),
                sel.map(|o| o.to_string()).unwrap_or_else(|| "none".into())
            ));
            let mut head = format!("  {:<14}", "metric");
            for f in &fits {
                head.push_str(&format!(" {:>12}", format!("order {}", f.order)));
            }
            let paper = reference.filter(|r| &r.response == resp);
            if paper.is_some() {
                head.push_str("   paper (f1, pose I):");
                for f in &fits {
                    head.push_str(&format!(" {:>8}", format!("o{}", f.order)));
                }
            }
            text.push_str(&head);
            text.push('\n');
            let metrics: [(&str, fn(&paquad::doe::Accuracy) -> f64); 4] = [
                ("RS (> 0.9)", |a| a.rs),
                ("RAAE (< 0.2)", |a| a.raae),
                ("RMAE (< 0.3)", |a| a.rmae),
                ("RMSE (< 0.2)", |a| a.rmse),
            ];
            for (k, (name, get)) in metrics.iter().enumerate() {
                let mut line = format!("  {name:<14}");
                for f in &fits {
                    line.push_str(&format!(" {:>12}", fmt(f.accuracy.as_ref().map(get))));
                }
                if let Some(p) = &paper {
                    line.push_str(&" ".repeat(22));
                    for f in &fits {
                        line.push_str(&format!(" {:>8}", p.accuracy[k][(f.order - 1) as usize]));
                    }
                }
                text.push_str(&line);
                text.push('\n');
            }
            let mut line = format!("  {:<14}", "points");
            for f in &fits {
                line.push_str(&format!(" {:>12}", format!("{}/{}", f.n_train, f.n_validation)));
            }
            text.push_str(&line);
            text.push_str("\n\n");
            for f in fits {
                rows.push((a.study.clone(), dir.display().to_string(), f.clone()));
            }
        }
    }
    let csv = args.csv.clone().unwrap_or_else(|| {
        if args.dirs.len() == 1 {
            args.dirs[0].join("compare.csv")
        } else {
            PathBuf::from("compare.csv")
        }
    });
    let acc =
        |g: fn(&paquad::doe::Accuracy) -> f64| rows.iter().map(|r| r.2.accuracy.as_ref().map(g)).collect::<Vec<_>>();
    let th = paquad::doe::Thresholds::default();
    Table::new("compare")
        .str("study", rows.iter().map(|r| r.0.clone()).collect())
        .str("dir", rows.iter().map(|r| r.1.clone()).collect())
        .str("response", rows.iter().map(|r| r.2.response.clone()).collect())
        .u64("order", rows.iter().map(|r| r.2.order as u64).collect())
        .u64("n_terms", rows.iter().map(|r| r.2.n_terms as u64).collect())
        .u64("n_train", rows.iter().map(|r| r.2.n_train as u64).collect())
        .u64("n_validation", rows.iter().map(|r| r.2.n_validation as u64).collect())
        .opt_f64("RS", acc(|a| a.rs))
        .opt_f64("RAAE", acc(|a| a.raae))
        .opt_f64("RMAE", acc(|a| a.rmae))
        .opt_f64("RMSE", acc(|a| a.rmse))
        .opt_f64("Q2", rows.iter().map(|r| r.2.q2).collect())
        .bool(
            "thresholds_met",
            rows.iter().map(|r| r.2.accuracy.map(|a| a.flags(&th).all()).unwrap_or(false)).collect(),
        )
        .bool("selected", rows.iter().map(|r| r.2.selected).collect())
        .write_csv(&csv)
        .map_err(|e| CliError::failure(e.to_string()))?;
    if !args.quiet {
        print!("{text}");
        println!("written: {}", csv.display());
    }
    Ok(())
}

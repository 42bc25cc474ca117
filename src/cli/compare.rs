//! `paquad compare DIR [DIR ...] [--csv FILE] [--quiet]`: the paper's Table 4 comparison of
//! surrogate orders (validation RS, RAAE, RMAE, RMSE) for every run and response, as a terminal
//! table and a CSV file (default `DIR/compare.csv` for one directory, `./compare.csv` for
//! several).

use std::path::PathBuf;

use super::run::cli_error;
use super::{CliError, CliResult};
use paquad::study::analysis::FitSummary;
use paquad::study::compare::{compare_rows, write_compare_csv};
use paquad::study::config::StudyConfig;
use paquad::study::report::reference_for;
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

/// Run the command: one table per response with the directories side by side (a column per
/// directory and order), the paper's values at the right when a directory's study is the
/// paper's.
pub fn run(args: CompareArgs) -> CliResult {
    let mut rows: Vec<(String, String, FitSummary)> = Vec::new();
    let mut text = String::new();
    let mut runs = Vec::new();
    for (d, dir) in args.dirs.iter().enumerate() {
        let a = read_analysis(dir).map_err(cli_error)?;
        let reference = StudyConfig::load(&dir.join("study.toml")).ok().and_then(|c| reference_for(&c));
        let selected: Vec<String> = a
            .selected
            .iter()
            .map(|(r, o)| format!("{r}: {}", o.map(|o| format!("order {o}")).unwrap_or_else(|| "none".into())))
            .collect();
        text.push_str(&format!(
            "[{}] {} (study {}), selected {}\n",
            d + 1,
            dir.display(),
            a.study,
            selected.join(", ")
        ));
        // The CSV inside the one directory compared names it `.`, as `paquad run` writes it.
        let own = args.csv.is_none() && args.dirs.len() == 1;
        rows.extend(compare_rows(if own { ".".to_string() } else { dir.display().to_string() }.as_str(), &a));
        runs.push((a, reference));
    }
    text.push('\n');
    let mut responses: Vec<String> = Vec::new();
    for (a, _) in &runs {
        for (r, _) in &a.selected {
            if !responses.contains(r) {
                responses.push(r.clone());
            }
        }
    }
    // (name, metric, row of the paper's Table 4): the RMSE threshold applies to NRMSE.
    type Metric = (&'static str, fn(&paquad::doe::Accuracy) -> f64, Option<usize>);
    let metrics: [Metric; 5] = [
        ("RS (> 0.9)", |a| a.rs, Some(0)),
        ("RAAE (< 0.2)", |a| a.raae, Some(1)),
        ("RMAE (< 0.3)", |a| a.rmae, Some(2)),
        ("NRMSE (< 0.2)", |a| a.nrmse, None),
        ("RMSE", |a| a.rmse, Some(3)),
    ];
    for resp in &responses {
        // The columns: (run, fit) for every run that has the response.
        let cols: Vec<(usize, &FitSummary)> = runs
            .iter()
            .enumerate()
            .flat_map(|(d, (a, _))| a.fits.iter().filter(move |f| &f.response == resp).map(move |f| (d, f)))
            .collect();
        let paper = runs.iter().find_map(|(_, r)| r.filter(|r| &r.response == resp));
        text.push_str(&format!("response {resp}\n"));
        let mut head = format!("  {:<14}", "metric");
        for (d, f) in &cols {
            head.push_str(&format!(
                " {:>12}",
                format!("[{}] o{}{}", d + 1, f.order, if f.selected { "*" } else { "" })
            ));
        }
        if paper.is_some() {
            head.push_str("   paper (f1, pose I):");
            for o in 1..=4 {
                head.push_str(&format!(" {:>8}", format!("o{o}")));
            }
        }
        text.push_str(&head);
        text.push('\n');
        for (name, get, k) in metrics.iter() {
            let mut line = format!("  {name:<14}");
            for (_, f) in &cols {
                line.push_str(&format!(" {:>12}", fmt(f.accuracy.as_ref().map(get))));
            }
            if let (Some(p), Some(k)) = (&paper, k) {
                line.push_str(&" ".repeat(22));
                for o in 0..4 {
                    line.push_str(&format!(" {:>8}", p.accuracy[*k][o]));
                }
            }
            text.push_str(&line);
            text.push('\n');
        }
        let mut line = format!("  {:<14}", "points");
        for (_, f) in &cols {
            line.push_str(&format!(" {:>12}", format!("{}/{}", f.n_train, f.n_validation)));
        }
        if let Some(p) = &paper {
            line.push_str(&" ".repeat(22));
            for (t, v) in p.points {
                line.push_str(&format!(" {:>8}", format!("{t}/{v}")));
            }
        }
        text.push_str(&line);
        text.push_str("\n\n");
    }
    text.push_str("[K] oN: directory K, order N; * the selected order.\n");
    let csv = args.csv.clone().unwrap_or_else(|| {
        if args.dirs.len() == 1 {
            args.dirs[0].join("compare.csv")
        } else {
            PathBuf::from("compare.csv")
        }
    });
    write_compare_csv(&rows, &csv).map_err(|e| CliError::failure(e.to_string()))?;
    if !args.quiet {
        print!("{text}");
        println!("written: {}", csv.display());
    }
    Ok(())
}

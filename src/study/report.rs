//! `report.md`: the study's accuracy table (the paper's Table 4) and sensitivity table (Table 5)
//! set beside the paper's numbers (paper Section 5, first natural frequency at pose I).

use std::fmt::Write;

use std::path::Path;

use crate::io::plots::{accuracy_by_order, file_name, predicted_vs_actual, sensitivity_bars};

use crate::models::Reference;

use super::analysis::{Analysis, AnalysisDetail};
use super::config::StudyConfig;
use super::design::StudyDesign;
use super::records::{Record, Status};

fn g(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.5}"),
        Some(x) => format!("{x}"),
        None => "-".into(),
    }
}

/// The model's published reference results, when the study is the one they came from: the
/// model says the setup and parameters match ([`crate::models::ModelSetup::reference`]), and
/// the design does too (each order's set sizes as published, every parameter uniform over its
/// nominal value x (1 -+ the published relative range)).
pub fn reference_for(cfg: &StudyConfig) -> Option<Reference> {
    let params: Vec<String> = cfg.parameters.iter().map(|p| p.name.clone()).collect();
    let r = cfg.model.reference(&params)?;
    let sizes_match = cfg.design.sets.iter().all(|s| {
        let (t, v) = r.points[(s.order - 1) as usize];
        s.size == if s.training { t } else { v }
    });
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
    let ranges_match = cfg.parameters.iter().all(|p| match p.distribution {
        crate::doe::Distribution::Uniform { lower, upper } => {
            close(lower, p.nominal * (1.0 - r.relative_range)) && close(upper, p.nominal * (1.0 + r.relative_range))
        }
        _ => false,
    });
    (sizes_match && ranges_match).then_some(r)
}

/// The report text (deterministic: no timings, no dates).
pub fn report(cfg: &StudyConfig, design: &StudyDesign, recs: &[Record], a: &Analysis) -> String {
    let mut s = String::new();
    let n_failed = recs.iter().filter(|r| r.status == Status::Failed).count();
    let _ = writeln!(s, "# Study `{}`\n", cfg.name);
    if !cfg.description.is_empty() {
        let _ = writeln!(s, "{}\n", cfg.description.trim());
    }
    let _ = writeln!(
        s,
        "Seed {}; {} parameters; {} design points ({} failed, excluded from the fits); responses: {}.\n",
        cfg.seed,
        cfg.dim(),
        design.len(),
        n_failed,
        cfg.responses.join(", ")
    );
    if let Some(f) = &a.settings_from {
        let _ = writeln!(
            s,
            "Analysis settings ([surrogate], [reliability], [export]) from `{f}`, copied here as \
             `analysis-settings.toml`; the samples were run with `study.toml`.\n"
        );
    }
    let _ = writeln!(s, "| set | points | ok | failed |\n|---|---|---|---|");
    for set in &design.sets {
        let r = &recs[set.first_index..set.first_index + set.spec.size];
        let ok = r.iter().filter(|r| r.status == Status::Ok).count();
        let _ = writeln!(s, "| {} | {} | {} | {} |", set.spec.name, set.spec.size, ok, set.spec.size - ok);
    }
    let _ = writeln!(s);
    if n_failed > 0 {
        let _ = writeln!(s, "Failed samples (first 10):\n");
        for r in recs.iter().filter(|r| r.status == Status::Failed).take(10) {
            let _ = writeln!(s, "- {} ({}): {}", r.index, r.set, r.error.clone().unwrap_or_default());
        }
        let _ = writeln!(s);
    }

    let reference = reference_for(cfg);
    let _ = writeln!(
        s,
        "## Accuracy of the response surfaces (Table 4)\n\nOn the validation sets. RMSE is the conventional sqrt(mean squared error); \
         eq. (42) as printed is the spread of the responses, not an error.{}\n",
        reference.map(|r| format!(" {}", r.source)).unwrap_or_default()
    );
    for (resp, sel) in &a.selected {
        let fits: Vec<_> = a.fits.iter().filter(|f| &f.response == resp).collect();
        let _ = writeln!(
            s,
            "### {resp} (selected order: {})\n",
            sel.map(|o| o.to_string()).unwrap_or_else(|| "none".into())
        );
        // The model's published accuracy table is of one response.
        let paper = reference.filter(|r| r.response == resp);
        let mut head = "| metric (accepted level) |".to_string();
        let mut sep = "|---|".to_string();
        for f in &fits {
            let _ = write!(head, " order {} |", f.order);
            sep.push_str("---|");
            if paper.is_some() {
                head.push_str(" paper |");
                sep.push_str("---|");
            }
        }
        let _ = writeln!(s, "{head}\n{sep}");
        let rows: [(&str, fn(&crate::doe::Accuracy) -> f64); 4] = [
            ("RS (> 0.9)", |a| a.rs),
            ("RAAE (< 0.2)", |a| a.raae),
            ("RMAE (< 0.3)", |a| a.rmae),
            ("RMSE (< 0.2)", |a| a.rmse),
        ];
        for (k, (label, get)) in rows.iter().enumerate() {
            let mut line = format!("| {label} |");
            for f in &fits {
                let _ = write!(line, " {} |", g(f.accuracy.as_ref().map(get)));
                if let Some(p) = &paper {
                    let _ = write!(line, " {} |", p.accuracy[k][(f.order - 1) as usize]);
                }
            }
            let _ = writeln!(s, "{line}");
        }
        let mut line = "| points used (train / validation) |".to_string();
        for f in &fits {
            let _ = write!(line, " {} / {} |", f.n_train, f.n_validation);
            if let Some(p) = &paper {
                let (t, v) = p.points[(f.order - 1) as usize];
                let _ = write!(line, " {t} / {v} |");
            }
        }
        let _ = writeln!(s, "{line}");
        let mut line = "| condition number, Q2 |".to_string();
        for f in &fits {
            let _ = write!(line, " {}, {} |", g(f.condition_number), g(f.q2));
            if paper.is_some() {
                line.push_str(" |");
            }
        }
        let _ = writeln!(s, "{line}\n");
    }
    if !a.notes.is_empty() {
        let _ = writeln!(s, "Notes:\n");
        for n in &a.notes {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }

    if let Some(sen) = &a.sensitivity {
        let _ = writeln!(
            s,
            "## Reliability and sensitivity (Table 5)\n\nResponse {}, order {} surrogate, g(x) = f(x) - {}; input moments: {}.\n\n\
             | method | mu_g | sigma_g | beta | R_p |\n|---|---|---|---|---|\n| exact | {} | {} | {} | {} |\n| FOSM | {} | {} | {} | {} |\n",
            sen.response, sen.order, sen.allowable, sen.moments,
            g(Some(sen.exact.mu_g)), g(Some(sen.exact.sigma_g)), g(Some(sen.exact.beta)), g(Some(sen.exact.rp)),
            g(Some(sen.fosm.mu_g)), g(Some(sen.fosm.sigma_g)), g(Some(sen.fosm.beta)), g(Some(sen.fosm.rp)),
        );
        if let Some(mc) = sen.monte_carlo {
            let _ = writeln!(
                s,
                "Monte Carlo on the surrogate ({} samples): R_p = {} (95 % interval {} to {}).\n",
                mc.n,
                g(Some(mc.rp)),
                g(Some(mc.ci_low)),
                g(Some(mc.ci_high))
            );
        }
        let _ = writeln!(
            s,
            "kappa = dR_p/dmu_j, sigma = dR_p/d(sigma_j^2) by the {} moments; epsilon (46) is eq. (46) as printed; \
             epsilon mean = |kappa|/max|kappa| (what the paper's Table 5 epsilon column holds). Ranked and exported by: {}.\n",
            sen.method, sen.ranking
        );
        let _ = writeln!(s, "| parameter | kappa | sigma (x 1e-3) | epsilon (46) | epsilon mean | rank | paper kappa | paper sigma (x 1e-3) | paper epsilon |\n|---|---|---|---|---|---|---|---|---|");
        for r in &sen.rows {
            let paper = reference
                .filter(|p| p.response == sen.response)
                .and_then(|p| p.sensitivity.iter().find(|p| p.0 == r.parameter));
            let (pk, ps, pe) = match paper {
                Some(p) => (format!("{}", p.1), format!("{}", p.2), format!("{}", p.3)),
                None => ("-".into(), "-".into(), "-".into()),
            };
            let _ = writeln!(
                s,
                "| {} | {:.4e} | {:.4e} | {:.4} | {:.4} | {} | {pk} | {ps} | {pe} |",
                r.parameter,
                r.kappa,
                r.sigma * 1e3,
                r.epsilon,
                r.epsilon_mean,
                r.rank
            );
        }
        let _ = writeln!(s, "\nExported design variables ({}): {}\n", sen.ranking, sen.exported.join(", "));
    }
    s.push_str(&super::tracking::report_section(a));
    s
}

/// All plots of an analysis into `dir` (created): `accuracy_<response>.svg`,
/// `predicted_<response>.svg` (selected order), `sensitivity_<response>.svg`.
pub fn write_plots(dir: &Path, a: &Analysis, d: &AnalysisDetail) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (resp, sel) in &a.selected {
        let rows: Vec<(u8, [f64; 4])> = a
            .fits
            .iter()
            .filter(|f| &f.response == resp)
            .filter_map(|f| f.accuracy.map(|x| (f.order, [x.rs, x.raae, x.rmae, x.rmse])))
            .collect();
        accuracy_by_order(&dir.join(format!("accuracy_{}.svg", file_name(resp))), resp, &rows)?;
        if let Some(o) = sel {
            if let Some(k) = a.fits.iter().position(|f| &f.response == resp && f.order == *o) {
                predicted_vs_actual(
                    &dir.join(format!("predicted_{}.svg", file_name(resp))),
                    &format!("{resp}, order {o}: validation set"),
                    &d.validation[k],
                )?;
            }
        }
    }
    if let Some(s) = &a.sensitivity {
        let names: Vec<String> = s.rows.iter().map(|r| r.parameter.clone()).collect();
        sensitivity_bars(
            &dir.join(format!("sensitivity_{}.svg", file_name(&s.response))),
            &format!("Sensitivity of {} ({} moments)", s.response, s.method),
            &names,
            &[
                ("epsilon, eq. (46)", s.rows.iter().map(|r| r.epsilon).collect()),
                ("|kappa| / max", s.rows.iter().map(|r| r.epsilon_mean).collect()),
                ("|sigma| / max", s.rows.iter().map(|r| r.epsilon_variance).collect()),
            ],
        )?;
    }
    Ok(())
}

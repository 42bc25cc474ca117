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

    s.push_str(&super::warnings::markdown(&a.warnings));

    let reference = reference_for(cfg);
    let _ = writeln!(
        s,
        "## Accuracy of the response surfaces (Table 4)\n\nOn the validation sets. RMSE is the conventional sqrt(mean squared error), \
         in the response's unit; eq. (42) as printed is the standard deviation sd of the responses, not an error. Table 4's RMSE < 0.2 \
         is applied to the unit-free NRMSE = RMSE / sd (NRMSE^2 = 1 - RS); the paper's RMSE column is set beside our RMSE.{}\n",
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
        // (label, metric, row of the paper's Table 4): the Table 4 RMSE threshold applies to the
        // normalized RMSE; the paper's RMSE column sits beside the conventional RMSE.
        type Row = (&'static str, fn(&crate::doe::Accuracy) -> f64, Option<usize>);
        let rows: [Row; 5] = [
            ("RS (> 0.9)", |a| a.rs, Some(0)),
            ("RAAE (< 0.2)", |a| a.raae, Some(1)),
            ("RMAE (< 0.3)", |a| a.rmae, Some(2)),
            ("NRMSE = RMSE / sd (< 0.2)", |a| a.nrmse, None),
            ("RMSE (response unit)", |a| a.rmse, Some(3)),
        ];
        for (label, get, k) in rows.iter() {
            let mut line = format!("| {label} |");
            for f in &fits {
                let _ = write!(line, " {} |", g(f.accuracy.as_ref().map(get)));
                if let Some(p) = &paper {
                    match k {
                        Some(k) => {
                            let _ = write!(line, " {} |", p.accuracy[*k][(f.order - 1) as usize]);
                        }
                        None => line.push_str(" - |"),
                    }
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
        s.push_str(&rankings_side_by_side(sen, reference.filter(|p| p.response == sen.response).as_ref()));
    }
    s.push_str(&sobol_section(a));
    s
}

/// The paper's ranking (its Table 5 epsilon column, when the study is the paper's), ours by the
/// same index (`mean`) and the unit-free rankings (`mean_scaled_sd`, `global_scaled_sd`,
/// `mean_scaled_mean`), side by side.
fn rankings_side_by_side(sen: &super::analysis::SensitivitySummary, paper: Option<&Reference>) -> String {
    let mut s = String::new();
    type Col = (&'static str, fn(&super::analysis::SensitivityRow) -> f64);
    let cols: [Col; 4] = [
        ("mean (paper's index)", |r| r.epsilon_mean),
        ("mean_scaled_sd", |r| r.epsilon_mean_scaled_sd),
        ("global_scaled_sd", |r| r.epsilon_global_scaled_sd),
        ("mean_scaled_mean", |r| r.epsilon_mean_scaled_mean),
    ];
    let order = |key: &dyn Fn(&super::analysis::SensitivityRow) -> f64| {
        let mut v: Vec<(String, f64)> = sen.rows.iter().map(|r| (r.parameter.clone(), key(r))).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v
    };
    let mut lists: Vec<(String, Vec<(String, f64)>)> = Vec::new();
    if let Some(p) = paper {
        let mut v: Vec<(String, f64)> = p.sensitivity.iter().map(|q| (q.0.to_string(), q.3)).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        lists.push(("paper (Table 5 epsilon)".into(), v));
    }
    for (name, get) in cols {
        lists.push((name.to_string(), order(&get)));
    }
    let _ = writeln!(
        s,
        "### Rankings side by side\n\nThe paper's indices are per unit of each parameter (kappa in 1/m, sigma in 1/m^2 here); the scaled \
         ones multiply kappa_j by the parameter's input standard deviation sd_j (sigma_j by sd_j^2), or by its mean, which makes \
         them unit-free: `mean_scaled_sd` ranks by the change of R_p when a parameter's mean moves by one standard deviation, \
         which is what decides which dimensions an optimization should vary (docs/study-file.md, `[export] ranking`).\n"
    );
    let mut head = "| rank |".to_string();
    let mut sep = "|---|".to_string();
    for (name, _) in &lists {
        let _ = write!(head, " {name} |");
        sep.push_str("---|");
    }
    let _ = writeln!(s, "{head}\n{sep}");
    for k in 0..sen.rows.len() {
        let mut line = format!("| {} |", k + 1);
        for (_, v) in &lists {
            match v.get(k) {
                Some((n, x)) => {
                    let _ = write!(line, " {n} ({x:.4}) |");
                }
                None => line.push_str(" |"),
            }
        }
        let _ = writeln!(s, "{line}");
    }
    s.push('\n');
    s
}

/// The Sobol' indices of the reliability response's selected surface (else of the first
/// response's).
fn sobol_section(a: &Analysis) -> String {
    let mut s = String::new();
    let response = a.sensitivity.as_ref().map(|x| x.response.clone()).or_else(|| a.responses.first().cloned());
    let Some(response) = response else { return s };
    let Some(order) = a.selected.iter().find(|x| x.0 == response).and_then(|x| x.1) else { return s };
    let Some(sob) = a.sobol.iter().find(|x| x.response == response && x.order == order) else { return s };
    let _ = writeln!(
        s,
        "## Sobol' indices\n\n{response}, order {order} surface, under the design's input distribution (each parameter's \
         `[parameters]` distribution), in closed form from the surface's orthonormal-polynomial expansion; variance of the \
         surface {} (mean {}). Every response and order: `sobol.csv`.\n",
        g(Some(sob.indices.variance)),
        g(Some(sob.indices.mean))
    );
    let _ = writeln!(s, "| parameter | first order S_i | total ST_i |\n|---|---|---|");
    let mut rows: Vec<(usize, f64)> =
        (0..a.parameters.len()).map(|j| (j, sob.indices.total.get(j).copied().flatten().unwrap_or(0.0))).collect();
    rows.sort_by(|x, y| y.1.total_cmp(&x.1));
    for (j, _) in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            a.parameters[j],
            g(sob.indices.first_order.get(j).copied().flatten()),
            g(sob.indices.total.get(j).copied().flatten())
        );
    }
    let sum: f64 = sob.indices.first_order.iter().flatten().sum();
    let _ = writeln!(
        s,
        "\nSum of the first-order indices: {} (1 minus it is the share of the interactions).\n",
        g(Some(sum))
    );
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

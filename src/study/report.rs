//! `report.md`: the study's accuracy table (the paper's Table 4) and sensitivity table (Table 5)
//! set beside the paper's numbers (paper Section 5, first natural frequency at pose I).

use std::fmt::Write;

use std::path::Path;

use rayon::prelude::*;

use crate::doe::{sampled_responses, stream_seed, Accuracy, Thresholds};
use crate::io::plots::{
    accuracy_by_order, file_name, marked_heat_map, predicted_vs_actual_thinned, reliability_histogram,
    sensitivity_panels, Accept, MetricPanel, SensitivityPanel, ThinnedSeries, Thinning,
};

use crate::models::Reference;

use super::analysis::{input_moments, Analysis, AnalysisDetail, FitSummary, MONTE_CARLO_STREAM};
use super::config::StudyConfig;
use super::design::StudyDesign;
use super::records::RecordTable;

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
pub fn report(cfg: &StudyConfig, design: &StudyDesign, recs: &RecordTable, a: &Analysis) -> String {
    let mut s = String::new();
    let n_failed = recs.n_failed();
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
        let ok = (set.first_index..set.first_index + set.spec.size).filter(|&i| recs.is_ok(i)).count();
        let _ = writeln!(s, "| {} | {} | {} | {} |", set.spec.name, set.spec.size, ok, set.spec.size - ok);
    }
    let _ = writeln!(s);
    if n_failed > 0 {
        let _ = writeln!(s, "Failed samples (first 10):\n");
        for (i, e) in recs.failed().take(10) {
            let set = design.set_of(i).map(|set| set.spec.name.as_str()).unwrap_or_default();
            let _ = writeln!(s, "- {i} ({set}): {}", e.unwrap_or_default());
        }
        let _ = writeln!(s);
    }

    s.push_str(&super::warnings::markdown(&a.warnings));

    let reference = reference_for(cfg);
    s.push_str(&accuracy_section(a, reference.as_ref()));
    if !a.notes.is_empty() {
        let _ = writeln!(s, "Notes:\n");
        for n in &a.notes {
            let _ = writeln!(s, "- {n}");
        }
        let _ = writeln!(s);
    }

    if let Some(sen) = &a.sensitivity {
        s.push_str(&sensitivity_section(sen, reference.filter(|p| p.response == sen.response).as_ref()));
    }
    s.push_str(&sobol_section(a));
    s.push_str(&super::tracking::report_section(a));
    s
}

/// The Table 4 section: per response, the accuracy of every order on its validation set, with
/// the paper's values beside ours when `reference` is the study's.
fn accuracy_section(a: &Analysis, reference: Option<&Reference>) -> String {
    let mut s = String::new();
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
    s
}

/// The Table 5 section: reliability by both moment methods, the Monte Carlo check, the
/// sensitivity table (the paper's columns beside ours when `reference` is of this response) and
/// the rankings side by side.
fn sensitivity_section(sen: &super::analysis::SensitivitySummary, reference: Option<&Reference>) -> String {
    let mut s = String::new();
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
    s.push_str(&rankings_side_by_side(sen, reference));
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

/// The grid values per axis of the report's workspace map (13 x 13 model evaluations).
pub const WORKSPACE_GRID: usize = 13;

/// `name (unit)` when the model knows the response's unit, else `name`.
fn with_unit(cfg: &StudyConfig, name: &str) -> String {
    match cfg.model.response_unit(name) {
        Some(u) if !u.is_empty() => format!("{name} ({u})"),
        _ => name.to_string(),
    }
}

/// The metrics drawn by order, with Table 4's accepted levels, and the paper's values where
/// `paper` is the study's reference (its row of `Reference::accuracy`): one panel each.
pub fn accuracy_panels(fits: &[&FitSummary], paper: Option<&Reference>) -> Vec<MetricPanel> {
    let th = Thresholds::default();
    type Metric = (&'static str, Option<(f64, Accept)>, fn(&Accuracy) -> f64, Option<usize>);
    // Table 4's RMSE level applies to the unit-free NRMSE (`doe::metrics::nrmse`); the plain
    // RMSE (response units) has no level, and the paper's RMSE column (in Hz) sits beside it.
    let metrics: [Metric; 5] = [
        ("RS", Some((th.rs_min, Accept::Above)), |a| a.rs, Some(0)),
        ("RAAE", Some((th.raae_max, Accept::Below)), |a| a.raae, Some(1)),
        ("RMAE", Some((th.rmae_max, Accept::Below)), |a| a.rmae, Some(2)),
        ("NRMSE = RMSE / sd", Some((th.rmse_max, Accept::Below)), |a| a.nrmse, None),
        ("RMSE (response unit)", None, |a| a.rmse, Some(3)),
    ];
    metrics
        .iter()
        .map(|(name, threshold, get, row)| MetricPanel {
            name: name.to_string(),
            threshold: *threshold,
            values: fits.iter().map(|f| f.accuracy.as_ref().map(get)).collect(),
            reference: match (paper, row) {
                (Some(p), Some(r)) => {
                    fits.iter().map(|f| p.accuracy[*r].get((f.order as usize).wrapping_sub(1)).copied()).collect()
                }
                _ => Vec::new(),
            },
        })
        .collect()
}

/// (actual, predicted) of the ok points of set `set` (`train_o` or `val_o`) of `fit` on `surface`,
/// in design order (the validation pairs are the ones the accuracy was computed on: the same
/// sums as the analysis), thinned as [`crate::io::plots::predicted_vs_actual`] draws them, in two passes: the
/// pairs of a block of the set at a time into an array of the study's storage
/// ([`super::store::Rows`], a scratch file for a large study), then read back and thinned, so
/// that the pairs of a large study are never held in memory together.
fn set_pairs(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    fit: &FitSummary,
    surface: &crate::doe::ResponseSurface,
    set: &str,
) -> ThinnedSeries {
    let ri = cfg.responses.iter().position(|r| r == &fit.response).unwrap_or(0);
    let Some(set) = design.set(&format!("{set}_{}", fit.order)) else { return Thinning::default().selector().finish() };
    let (dim, m) = (design.space.dim(), recs.responses());
    const BLOCK: usize = 4096;
    // The pairs of the ok points of one block, in design order.
    let block = |start: usize| -> Vec<(f64, f64)> {
        let k = BLOCK.min(set.first_index + set.spec.size - start);
        let (mut x, mut y) = (vec![0.0; k * dim], vec![0.0; k * m]);
        set.read_points(start - set.first_index, &mut x);
        recs.read_block(start, &mut y);
        x.par_chunks_mut(dim.max(1))
            .zip(y.par_chunks(m.max(1)))
            .enumerate()
            .with_min_len(1024)
            .filter(|(q, _)| recs.is_ok(start + q))
            .map(|(_, (xq, yq))| {
                design.space.code_in_place(xq);
                (yq[ri], surface.predict(xq))
            })
            .collect()
    };
    // First pass: the pairs (predicted once) into an array of the study's storage, counted.
    let n_ok = set.indices().filter(|&i| recs.is_ok(i)).count();
    let mut pairs = super::store::Rows::new(n_ok, 2, f64::NAN, design.spill);
    let mut thinning = Thinning::default();
    let mut at = 0;
    for start in set.indices().step_by(BLOCK) {
        let b = block(start);
        b.iter().for_each(|p| thinning.count(*p));
        pairs.write(at, &b.iter().flat_map(|p| [p.0, p.1]).collect::<Vec<f64>>());
        at += b.len();
    }
    // Second pass: the points to draw.
    let mut selector = thinning.selector();
    let mut buf = vec![0.0; 2 * BLOCK];
    for start in (0..n_ok).step_by(BLOCK) {
        let k = BLOCK.min(n_ok - start);
        pairs.read(start, &mut buf[..2 * k]);
        buf[..2 * k].chunks_exact(2).for_each(|p| selector.offer((p[0], p[1])));
    }
    selector.finish()
}

/// All plots of an analysis into `dir` (created): `accuracy_<response>.svg`,
/// `predicted_<response>.svg` (selected order), and for the reliability response
/// `sensitivity_<response>.svg` and `reliability_<response>.svg`; `workspace.svg` when the model
/// has a workspace map ([`crate::models::ModelSetup::workspace_map`]).
pub fn write_plots(
    dir: &Path,
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    a: &Analysis,
    d: &AnalysisDetail,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    // The figures are independent: drawn side by side (rayon, in the caller's pool).
    let (responses, (sensitivity, workspace)) = rayon::join(
        || a.selected.par_iter().map(|(resp, sel)| response_plots(dir, cfg, design, recs, a, d, resp, *sel)).collect(),
        || {
            rayon::join(
                || match &a.sensitivity {
                    Some(s) => write_sensitivity_plots(dir, cfg, design, a, d, s),
                    None => Ok(()),
                },
                || match cfg.model.workspace_map(&cfg.nominal_parameters(), WORKSPACE_GRID) {
                    Some(map) => marked_heat_map(
                        &dir.join("workspace.svg"),
                        &map.title,
                        &map.x_label,
                        &map.y_label,
                        &map.unit,
                        &map.x,
                        &map.y,
                        &map.values,
                        &map.marks,
                    ),
                    None => Ok(()),
                },
            )
        },
    );
    let responses: Result<Vec<()>, String> = responses;
    responses?;
    sensitivity?;
    workspace
}

/// `accuracy_<response>.svg` and, for a selected order, `predicted_<response>.svg`.
#[allow(clippy::too_many_arguments)]
fn response_plots(
    dir: &Path,
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    a: &Analysis,
    d: &AnalysisDetail,
    resp: &str,
    sel: Option<u8>,
) -> Result<(), String> {
    let fits: Vec<&FitSummary> = a.fits.iter().filter(|f| f.response == resp).collect();
    let orders: Vec<u8> = fits.iter().map(|f| f.order).collect();
    let name = file_name(resp);
    let paper = reference_for(cfg).filter(|r| r.response == resp);
    accuracy_by_order(
        &dir.join(format!("accuracy_{name}.svg")),
        resp,
        &orders,
        &accuracy_panels(&fits, paper.as_ref()),
        "paper (Table 4)",
    )?;
    let Some(o) = sel else { return Ok(()) };
    let Some(k) = a.fits.iter().position(|f| f.response == resp && f.order == o) else { return Ok(()) };
    let f = &a.fits[k];
    let pairs = |set: &str| {
        d.surfaces[k]
            .as_ref()
            .map(|s| set_pairs(cfg, design, recs, f, s, set))
            .unwrap_or_else(|| Thinning::default().selector().finish())
    };
    let (training, validation) = (pairs("train"), pairs("val"));
    let note = match &f.accuracy {
        Some(x) => format!("order {o}: RS = {}, RAAE = {} (validation set)", g(Some(x.rs)), g(Some(x.raae))),
        None => format!("order {o} (no validation points)"),
    };
    predicted_vs_actual_thinned(
        &dir.join(format!("predicted_{name}.svg")),
        &format!("{resp}: order-{o} surface against the model"),
        &with_unit(cfg, resp),
        &note,
        &training,
        &validation,
    )
}

/// The sensitivity bars (Fig. 9; the paper's beside ours for the paper's study) and the
/// reliability picture of the reliability response.
fn write_sensitivity_plots(
    dir: &Path,
    cfg: &StudyConfig,
    design: &StudyDesign,
    a: &Analysis,
    d: &AnalysisDetail,
    s: &super::analysis::SensitivitySummary,
) -> Result<(), String> {
    let name = file_name(&s.response);
    let paper = reference_for(cfg).filter(|r| r.response == s.response);
    let paper_of = |p: &str| paper.and_then(|r| r.sensitivity.iter().find(|x| x.0 == p).copied());
    let paper_sigma_max = paper.map(|r| r.sensitivity.iter().fold(0.0f64, |m, x| m.max(x.2.abs()))).unwrap_or(0.0);
    let bars = |ours: fn(&super::analysis::SensitivityRow) -> f64, theirs: &dyn Fn(&str) -> Option<f64>| {
        s.rows.iter().map(|r| (r.parameter.clone(), ours(r), theirs(&r.parameter))).collect::<Vec<_>>()
    };
    let panels = vec![
        SensitivityPanel {
            title: "to the means (ranks Table 5)".into(),
            axis: "|kappa_j| / max |kappa|, kappa = dR_p/dmu_j".into(),
            bars: bars(|r| r.epsilon_mean, &|p| paper_of(p).map(|x| x.3)),
        },
        SensitivityPanel {
            title: "to the variances".into(),
            axis: "|sigma_j| / max |sigma|, sigma = dR_p/d(sigma_j^2)".into(),
            bars: bars(|r| r.epsilon_variance, &|p| {
                paper_of(p).filter(|_| paper_sigma_max > 0.0).map(|x| x.2.abs() / paper_sigma_max)
            }),
        },
        SensitivityPanel {
            title: "to the means, unit-free (ranks mean_scaled_sd)".into(),
            axis: "|kappa_j sd_j| / max |kappa sd|".into(),
            bars: bars(|r| r.epsilon_mean_scaled_sd, &|_| None),
        },
        SensitivityPanel {
            title: "eq. (46) as printed".into(),
            axis: "sqrt(mean^2 + variance^2), at most sqrt 2".into(),
            bars: bars(|r| r.epsilon, &|_| None),
        },
    ];
    sensitivity_panels(
        &dir.join(format!("sensitivity_{name}.svg")),
        &format!(
            "Sensitivity of R_p = P({} > {}{}) (Fig. 9), log axes",
            s.response,
            s.allowable,
            cfg.model.response_unit(&s.response).map(|u| format!(" {u}")).unwrap_or_default()
        ),
        &format!("this study ({} moments, order-{} surface)", s.method, s.order),
        "paper (Table 5; variance bars from its sigma column)",
        &panels,
    )?;
    // The reliability picture on the same seeded sample as the Monte Carlo check.
    let Some(rel) = &cfg.reliability else { return Ok(()) };
    let Some(k) = a.fits.iter().position(|f| f.response == s.response && f.order == s.order) else { return Ok(()) };
    let Some(surface) = d.surfaces[k].as_ref() else { return Ok(()) };
    let n = if rel.monte_carlo > 0 { rel.monte_carlo } else { 20_000 };
    let moments = input_moments(cfg, &design.space);
    let own;
    let samples = if d.reliability_samples.len() == n {
        &d.reliability_samples
    } else {
        own = sampled_responses(surface, &design.space, &moments, n, stream_seed(cfg.seed, MONTE_CARLO_STREAM));
        &own
    };
    let chosen = if s.method == "fosm" { &s.fosm } else { &s.exact };
    let unit = cfg.model.response_unit(&s.response).map(|u| format!(" {u}")).unwrap_or_default();
    let mc = match s.monte_carlo {
        Some(m) => format!(", {} Monte Carlo (95 % {} to {})", g(Some(m.rp)), g(Some(m.ci_low)), g(Some(m.ci_high))),
        None => String::new(),
    };
    let legend = vec![
        format!(
            "{} on the order-{} surface, {n} seeded draws of the inputs (input moments: {})",
            s.response, s.order, s.moments
        ),
        format!(
            "normal with the {} moments (mean {}{unit}, sd {}{unit})",
            s.method,
            g(Some(chosen.mu_g + s.allowable)),
            g(Some(chosen.sigma_g))
        ),
        format!("f_allow = {}{unit}", s.allowable),
        format!("R_p = P({} > f_allow): {} exact, {} FOSM{mc}", s.response, g(Some(s.exact.rp)), g(Some(s.fosm.rp))),
    ];
    reliability_histogram(
        &dir.join(format!("reliability_{name}.svg")),
        &format!("Reliability of {}: R_p = {} ({} moments)", s.response, g(Some(chosen.rp)), s.method),
        &with_unit(cfg, &s.response),
        samples,
        s.allowable,
        Some((chosen.mu_g + s.allowable, chosen.sigma_g)),
        &legend,
    )
}

/// What a figure of `plots/` shows, from its file name.
fn caption(file: &str) -> String {
    let stem = file.trim_end_matches(".svg");
    let of = |p: &str| stem.strip_prefix(p);
    if let Some(r) = of("accuracy_") {
        format!("accuracy of the response surfaces of {r} by order, on the validation set (Table 4's levels dashed)")
    } else if let Some(r) = of("predicted_") {
        format!("{r}: the selected surface against the model, training and validation points")
    } else if let Some(r) = of("sensitivity_") {
        format!("sensitivity of the reliability of {r} to each parameter's mean and variance (Fig. 9)")
    } else if let Some(r) = of("reliability_") {
        format!("distribution of {r} on its surface under the input distribution, f_allow and R_p")
    } else if stem == "workspace" {
        "the lowest frequency over the workspace for the nominal design, the study's pose marked".into()
    } else {
        stem.to_string()
    }
}

/// The figures of `dir/plots/`, in the order of the report (accuracy, predicted, sensitivity,
/// reliability, workspace, then any other by name).
fn figures(dir: &Path) -> Result<Vec<crate::io::html::Figure>, String> {
    let mut names: Vec<String> = match std::fs::read_dir(dir.join("plots")) {
        Ok(rd) => rd
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.ends_with(".svg") && !n.starts_with('.'))
            .collect(),
        Err(_) => Vec::new(),
    };
    let rank = |n: &str| {
        ["accuracy_", "predicted_", "sensitivity_", "reliability_", "workspace"]
            .iter()
            .position(|p| n.starts_with(p))
            .unwrap_or(5)
    };
    names.sort_by(|a, b| (rank(a), a).cmp(&(rank(b), b)));
    names
        .into_iter()
        .map(|n| {
            let p = dir.join("plots").join(&n);
            let svg = std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
            Ok(crate::io::html::Figure { name: format!("plots/{n}"), caption: caption(&n), svg })
        })
        .collect()
}

/// The manifest's provenance as markdown tables: versions, hashes, seed, counts, sets, timings.
pub fn provenance(m: &super::results::Manifest) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| what | value |\n|---|---|");
    for (k, v) in [
        ("paquad version", m.paquad_version.clone()),
        ("study", m.study.clone()),
        ("study file (as given)", m.study_file.clone()),
        ("study file SHA-256", format!("`{}`", m.study_sha256)),
        ("seed", m.seed.to_string()),
        ("threads of the last run, shards", format!("{}, {}", m.threads, m.shards)),
        ("points", format!("{} ({} ok, {} failed, {} missing)", m.n_points, m.n_ok, m.n_failed, m.n_missing)),
        ("record lines dropped (torn or corrupt)", m.dropped_records.to_string()),
        ("analysis complete", m.complete.to_string()),
    ] {
        let _ = writeln!(s, "| {k} | {} |", v.replace('|', "\\|"));
    }
    if !m.model_inputs.is_empty() {
        let _ = writeln!(s, "\nModel input files:\n\n| field | path | SHA-256 |\n|---|---|---|");
        for i in &m.model_inputs {
            let _ = writeln!(s, "| {} | {} | `{}` |", i.field, i.path.replace('|', "\\|"), i.sha256);
        }
    }
    let _ = writeln!(s, "\nDesign sets:\n\n| set | order | points | seed | ok | failed | sampler criterion (initial, final) |\n|---|---|---|---|---|---|---|");
    for set in &m.sets {
        let c = set.criterion.as_ref().map(|c| format!("{}: {}, {}", c.name, g(Some(c.initial)), g(Some(c.value))));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            set.name,
            set.order,
            set.size,
            set.seed,
            set.ok,
            set.failed,
            c.unwrap_or_else(|| "-".into())
        );
    }
    let t = &m.timings;
    let _ = writeln!(s, "\nTimings of the last invocation (s):\n\n| design | evaluation | fitting | sensitivity | writing | total |\n|---|---|---|---|---|---|");
    let _ = writeln!(
        s,
        "| {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
        t.design, t.evaluation, t.fitting, t.sensitivity, t.writing, t.total
    );
    s
}

/// `dir/report.html`: report.md rendered, every figure of `plots/` inlined, the study file (and
/// the analysis settings file, if any), and the manifest's provenance; one file that opens
/// offline.
pub fn write_html(dir: &Path, m: &super::results::Manifest) -> Result<(), String> {
    let read =
        |name: &str| std::fs::read_to_string(dir.join(name)).map_err(|e| format!("{}: {e}", dir.join(name).display()));
    let report_md = read("report.md")?;
    let mut files = vec![("Study file (study.toml)".to_string(), read("study.toml")?)];
    if dir.join(super::results::SETTINGS_FILE).exists() {
        files.push((
            format!("Analysis settings ({})", super::results::SETTINGS_FILE),
            read(super::results::SETTINGS_FILE)?,
        ));
    }
    let figures = figures(dir)?;
    let manifest = read("manifest.json")?;
    let prov = provenance(m);
    let title = format!("paquad study {}: report", m.study);
    let page = crate::io::html::Page {
        title: &title,
        report_md: &report_md,
        figures: &figures,
        files: &files,
        provenance_md: &prov,
        provenance_json: &manifest,
    };
    let p = dir.join("report.html");
    crate::io::tables::atomic_write_bytes(&p, crate::io::html::render(&page).as_bytes()).map_err(|e| e.to_string())
}

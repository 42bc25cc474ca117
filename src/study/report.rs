//! `report.md`: the study's accuracy table (the paper's Table 4) and sensitivity table (Table 5)
//! set beside the paper's numbers (paper Section 5, first natural frequency at pose I).

use std::fmt::Write;

use super::analysis::Analysis;
use super::config::StudyConfig;
use super::design::StudyDesign;
use super::records::{Record, Status};

/// The paper's Table 4 (first natural frequency): RS, RAAE, RMAE, RMSE for orders 1..4.
pub const PAPER_TABLE4: [[f64; 4]; 4] = [
    [0.98898, 0.99985, 0.99985, 0.99984],
    [0.01807, 0.00157, 0.00175, 0.0022],
    [0.05898, 0.00789, 0.00676, 0.0107],
    [0.02401, 0.00201, 0.00232, 0.00284],
];

/// The paper's Table 5 (first natural frequency): name, kappa, sigma (x 1e-3), epsilon.
pub const PAPER_TABLE5: [(&str, f64, f64, f64); 20] = [
    ("d_sc", 0.0024, 0.1057, 0.0017),
    ("l_sd1", -0.0005, -0.003, 0.0004),
    ("h_sd1", 0.0006, 0.1566, 0.0004),
    ("b_sd1", -0.0006, 0.0005, 0.0005),
    ("l_sd2", 0.0082, -0.0909, 0.0058),
    ("h_sd2", 0.0041, -0.0892, 0.0029),
    ("b_sd2", 0.0148, -0.0737, 0.0105),
    ("l_b", 0.0019, 0.1608, 0.0013),
    ("h_b", 0.0073, -0.0519, 0.0052),
    ("b_b", 0.0449, -0.3417, 0.0318),
    ("d_sj", 0.0684, -1.0789, 0.0483),
    ("l_sj", 0.0011, -1.1146, 0.0008),
    ("l_ip1", 0.0018, -0.0772, 0.0013),
    ("h_ip1", 0.0107, 4.8707, 0.0076),
    ("b_ip1", 0.0123, -0.2166, 0.0087),
    ("l_ip2", 0.0884, -0.006, 0.0625),
    ("h_ip2", 1.4142, -1.0022, 1.0),
    ("b_ip2", 0.1063, -0.0094, 0.0752),
    ("d_hj", 0.3499, -0.5964, 0.2474),
    ("l_hj", 0.0007, 0.2139, 0.0005),
];

fn g(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.5}"),
        Some(x) => format!("{x}"),
        None => "-".into(),
    }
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

    let _ = writeln!(
        s,
        "## Accuracy of the response surfaces (Table 4)\n\nOn the validation sets. RMSE is the conventional sqrt(mean squared error); \
         eq. (42) as printed is the spread of the responses, not an error. Paper: first natural frequency at pose I.\n"
    );
    for (resp, sel) in &a.selected {
        let fits: Vec<_> = a.fits.iter().filter(|f| &f.response == resp).collect();
        let _ = writeln!(
            s,
            "### {resp} (selected order: {})\n",
            sel.map(|o| o.to_string()).unwrap_or_else(|| "none".into())
        );
        // The paper's Table 4 is for the first natural frequency (of the PaQuad model).
        let paper = resp == "f1" && matches!(cfg.model, super::config::ModelSpec::Paquad { .. });
        let mut head = "| metric (accepted level) |".to_string();
        let mut sep = "|---|".to_string();
        for f in &fits {
            let _ = write!(head, " order {} |", f.order);
            sep.push_str("---|");
            if paper {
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
                if paper {
                    let _ = write!(line, " {} |", PAPER_TABLE4[k][(f.order - 1) as usize]);
                }
            }
            let _ = writeln!(s, "{line}");
        }
        let mut line = "| points used (train / validation) |".to_string();
        for f in &fits {
            let _ = write!(line, " {} / {} |", f.n_train, f.n_validation);
            if paper {
                let _ = write!(line, " {} / {} |", 2 * f.n_terms, f.n_terms);
            }
        }
        let _ = writeln!(s, "{line}");
        let mut line = "| condition number, Q2 |".to_string();
        for f in &fits {
            let _ = write!(line, " {}, {} |", g(f.condition_number), g(f.q2));
            if paper {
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
            let paper = PAPER_TABLE5.iter().find(|p| p.0 == r.parameter && sen.response == "f1");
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
    s
}

//! The terminal summary after a complete run: per response the selected order and its
//! accuracy, the reliability (beta, R_p), the top design variables, and where the report is.

use std::fmt::Write as _;
use std::path::Path;

use paquad::study::analysis::Analysis;

/// How many ranked variables the summary names when the study's export names none.
const TOP: usize = 5;

/// The summary of an analysis of the results directory `dir`.
pub fn render(a: &Analysis, dir: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "summary of study {}:", a.study);
    for (response, order) in &a.selected {
        let fit = order.and_then(|o| a.fits.iter().find(|f| &f.response == response && f.order == o));
        match (order, fit.and_then(|f| f.accuracy.as_ref().map(|acc| (f, acc)))) {
            (Some(o), Some((f, acc))) => {
                let _ = writeln!(
                    s,
                    "  {response}: order {o} selected ({} terms, {} training, {} validation points): RS {:.5}, RAAE {:.5}, RMAE {:.5}, NRMSE {:.5}, RMSE {:.4e}",
                    f.n_terms, f.n_train, f.n_validation, acc.rs, acc.raae, acc.rmae, acc.nrmse, acc.rmse
                );
            }
            (Some(o), None) => {
                let _ = writeln!(s, "  {response}: order {o} selected (no validation accuracy)");
            }
            (None, _) => {
                let _ = writeln!(s, "  {response}: no order could be fitted");
            }
        }
    }
    if let Some(sens) = &a.sensitivity {
        let r = &sens.exact;
        let _ = writeln!(
            s,
            "  reliability of g = {} - {} (order {}, {} moments): beta {:.4}, R_p {:.6}{}",
            sens.response,
            sens.allowable,
            sens.order,
            sens.method,
            r.beta,
            r.rp,
            sens.monte_carlo.as_ref().map(|m| format!(" (Monte Carlo {:.6}, n = {})", m.rp, m.n)).unwrap_or_default()
        );
        let far = a.warnings.iter().any(|w| matches!(w, paquad::study::warnings::Warning::AllowableFar { .. }));
        let top: Vec<String> = if far {
            vec!["none (the sensitivities are zero: see the warning)".to_string()]
        } else if sens.exported.is_empty() {
            sens.ranked.iter().take(TOP).map(|v| format!("{} ({:.4})", v.name, v.index)).collect()
        } else {
            sens.exported
                .iter()
                .map(|n| match sens.ranked.iter().find(|v| &v.name == n) {
                    Some(v) => format!("{} ({:.4})", v.name, v.index),
                    None => n.clone(),
                })
                .collect()
        };
        let _ = writeln!(s, "  top design variables (by {} index): {}", sens.ranking, top.join(", "));
    }
    if let Some(se) = a.tracking.as_ref().and_then(|t| t.series.as_ref()) {
        let (lo, hi) = se.bounds_moment;
        let _ = writeln!(
            s,
            "  series system, every tracked mode above {} Hz ({} modes): {}first-order bounds on R {:.6} to {:.6}",
            se.allowable,
            se.components.len(),
            se.monte_carlo
                .as_ref()
                .map(|m| format!("R {:.6} (Monte Carlo on the tracked surfaces, n = {}), ", 1.0 - m.pf, m.n))
                .unwrap_or_default(),
            1.0 - hi,
            1.0 - lo
        );
    }
    for n in &a.notes {
        let _ = writeln!(s, "  note: {n}");
    }
    s.push_str(&warnings(a));
    let _ = writeln!(s, "  report: {} (open in a browser; text: report.md)", dir.join("report.html").display());
    s
}

/// The analysis' warnings, one `paquad: warning: ...` line each (empty when none).
pub fn warnings(a: &Analysis) -> String {
    a.warnings.iter().map(|w| format!("paquad: warning: {w}\n")).collect()
}

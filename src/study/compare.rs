//! `compare.csv`: the accuracy of every surrogate order of one or more results directories,
//! one row per (directory, response, order), the paper's Table 4 layout made long.

use std::path::Path;

use crate::io::tables::{Table, TableError};

use super::analysis::{Analysis, FitSummary};

/// The rows of one results directory: (study, `label`, fit). A `compare.csv` inside the
/// results directory it compares labels it `.` (so that it does not depend on where the
/// directory is); one comparing several directories labels each by its path.
pub fn compare_rows(label: &str, a: &Analysis) -> Vec<(String, String, FitSummary)> {
    a.fits.iter().map(|f| (a.study.clone(), label.to_string(), f.clone())).collect()
}

/// Write `compare.csv` of these rows (study, dir, response, order, sizes, RS, RAAE, RMAE,
/// RMSE, NRMSE, Q2, whether Table 4's thresholds are met, selected).
pub fn write_compare_csv(rows: &[(String, String, FitSummary)], csv: &Path) -> Result<(), TableError> {
    let acc =
        |g: fn(&crate::doe::Accuracy) -> f64| rows.iter().map(|r| r.2.accuracy.as_ref().map(g)).collect::<Vec<_>>();
    let th = crate::doe::Thresholds::default();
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
        .opt_f64("NRMSE", acc(|a| a.nrmse))
        .opt_f64("Q2", rows.iter().map(|r| r.2.q2).collect())
        .bool(
            "thresholds_met",
            rows.iter().map(|r| r.2.accuracy.map(|a| a.flags(&th).all()).unwrap_or(false)).collect(),
        )
        .bool("selected", rows.iter().map(|r| r.2.selected).collect())
        .write_csv(&csv)
}

//! The unit-free rankings on the paper's study (issue #12, 2): scaled by each parameter's
//! standard deviation, the 630 mm plate lengths and the 278 mm b_sd1, which move f1 most over
//! their ranges, rise above the 25 mm screw diameter d_sc, which the per-metre index ranks 8th.

use std::collections::BTreeMap;

use crate::common::{csv, fresh, num, ok, paquad};

/// Rank (1 = first) of every parameter by a column of sensitivity.csv.
fn ranks(rows: &[BTreeMap<String, String>], col: &str) -> BTreeMap<String, usize> {
    let mut v: Vec<(String, f64)> = rows.iter().map(|r| (r["parameter"].clone(), num(r, col))).collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v.into_iter().enumerate().map(|(i, (n, _))| (n, i + 1)).collect()
}

#[test]
fn scaled_rankings_of_the_paper_study() {
    let out = fresh("rankings-paper");
    ok(&paquad(&["run", "studies/paper.toml", "--out", out.to_str().unwrap(), "--quiet"]));
    let (_, rows) = csv(&out.join("sensitivity.csv"));
    let (paper, scaled) = (ranks(&rows, "epsilon_mean"), ranks(&rows, "mean_scaled_sd"));
    for p in ["l_ip2", "l_ip1", "b_sd1"] {
        assert!(scaled[p] < paper[p], "{p}: rank {} by mean_scaled_sd, {} by mean", scaled[p], paper[p]);
        assert!(scaled[p] <= 8, "{p}: rank {} by mean_scaled_sd", scaled[p]);
    }
    assert!(scaled["d_sc"] > paper["d_sc"] && scaled["d_sc"] > 8, "d_sc: {} vs {}", scaled["d_sc"], paper["d_sc"]);
    // kappa_scaled_sd = kappa x sd, sd from the input variance (the paper's Table 3 column).
    for r in &rows {
        let expect = num(r, "kappa") * num(r, "input_variance").sqrt();
        assert!((num(r, "kappa_scaled_sd") - expect).abs() <= 1e-12 * expect.abs(), "{r:?}");
    }
    // The report sets the paper's ranking beside ours.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| 1 | h_ip2 (1.0000) |"), "the paper's Table 5 ranking is not in the report");
    assert!(report.contains("mean_scaled_sd") && report.contains("## Sobol' indices"));
    let _ = std::fs::remove_dir_all(&out);
}

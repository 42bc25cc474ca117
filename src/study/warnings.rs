//! Typed warnings of an analysis: results that are computed as documented but would mislead
//! if shown without a word. They are stored in the analysis (`analysis.json`, field
//! `warnings`), written to `report.md` under "## Warnings", and printed by the command line
//! after `run` and `analyze`.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::analysis::SensitivitySummary;

/// |beta| beyond which f_allow is "far" from the response: Phi(-8) = 6.2e-16, so R_p is 0 or 1 to
/// double precision and kappa, sigma (which carry phi(8) = 5.1e-15) are zero for any use.
pub const FAR_BETA: f64 = 8.0;

/// Standard errors of the Monte Carlo R_p beyond which the moment method's R_p disagrees with it.
pub const MC_STANDARD_ERRORS: f64 = 3.0;

/// A questionable result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warning {
    /// f_allow is so far below (R_p = 1) or above (R_p = 0) the response that the reliability
    /// and its sensitivities carry no information; no ranking is exported.
    AllowableFar {
        /// Response of g = f - f_allow.
        response: String,
        /// f_allow.
        allowable: f64,
        /// Mean of the response on the surface (mu_g + f_allow).
        mean: f64,
        /// Standard deviation of the response on the surface (sigma_g).
        std_dev: f64,
        /// beta of the ranking method.
        beta: f64,
        /// R_p of the ranking method.
        rp: f64,
        /// The ranking method (`exact` / `fosm`).
        method: String,
    },
    /// The moment method's R_p = Phi(beta) and the Monte Carlo R_p on the same surface differ by
    /// more than [`MC_STANDARD_ERRORS`] Monte Carlo standard errors (g is not normal enough for
    /// eq. (43)).
    MonteCarloDisagrees {
        /// Response.
        response: String,
        /// The ranking method (`exact` / `fosm`).
        method: String,
        /// Its R_p.
        rp: f64,
        /// The Monte Carlo R_p.
        rp_mc: f64,
        /// Its standard error sqrt(p (1 - p) / n).
        standard_error: f64,
        /// Monte Carlo samples.
        n: usize,
    },
    /// A sorted response (f_k) swapped order with a neighbouring mode inside the design: it is
    /// kinked there and no polynomial follows it; the tracked responses do.
    Kinked {
        /// The sorted response.
        response: String,
        /// Samples in which it swapped with the mode below or above.
        swaps: usize,
        /// Samples compared.
        samples: usize,
        /// Smallest gap to a neighbouring mode over the design (Hz; infinite if none).
        min_gap: f64,
    },
    /// Samples whose mode assignment has a MAC below the study's threshold: their tracked
    /// responses may follow another mode.
    LowMac {
        /// `[model.tracking] min_mac`.
        threshold: f64,
        /// (sample index, its lowest assignment MAC).
        samples: Vec<(usize, f64)>,
    },
}

/// True when R_p is 0 or 1 to double precision or |beta| > [`FAR_BETA`].
pub fn allowable_far(beta: f64, rp: f64) -> bool {
    !(beta.abs() <= FAR_BETA) || rp <= 0.0 || rp >= 1.0
}

/// The warnings of a reliability and sensitivity analysis.
pub fn of_sensitivity(s: &SensitivitySummary) -> Vec<Warning> {
    let mut out = Vec::new();
    let r = if s.method == "fosm" { &s.fosm } else { &s.exact };
    if allowable_far(r.beta, r.rp) {
        out.push(Warning::AllowableFar {
            response: s.response.clone(),
            allowable: s.allowable,
            mean: r.mu_g + s.allowable,
            std_dev: r.sigma_g,
            beta: r.beta,
            rp: r.rp,
            method: s.method.clone(),
        });
    }
    if let Some(mc) = &s.monte_carlo {
        let n = mc.n as f64;
        let se = (mc.rp * (1.0 - mc.rp) / n).sqrt();
        // 1/n: one sample's worth, so that a Monte Carlo R_p of exactly 0 or 1 (se = 0) does not
        // flag a moment-method R_p of 1 - 1e-9.
        if (r.rp - mc.rp).abs() > MC_STANDARD_ERRORS * se + 1.0 / n {
            out.push(Warning::MonteCarloDisagrees {
                response: s.response.clone(),
                method: s.method.clone(),
                rp: r.rp,
                rp_mc: mc.rp,
                standard_error: se,
                n: mc.n,
            });
        }
    }
    out
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::AllowableFar { response, allowable, mean, std_dev, beta, rp, method } => {
                let (way, rp_is) = if *beta > 0.0 { ("below", "1") } else { ("above", "0") };
                write!(
                    f,
                    "f_allow = {allowable} is far {way} {response} (mean {mean:.6}, standard deviation {std_dev:.4e} \
                     on its surface): beta = {beta:.4}, so R_p ({method} moments, {rp:e}) is {rp_is} to double precision \
                     and the sensitivities kappa, sigma are zero for any use; no design variable is exported. Choose \
                     f_allow within a few standard deviations of the mean"
                )
            }
            Warning::MonteCarloDisagrees { response, method, rp, rp_mc, standard_error, n } => write!(
                f,
                "R_p of {response} by the {method} moments, {rp:.6}, differs from the Monte Carlo R_p on the same \
                 surface, {rp_mc:.6} (n = {n}, standard error {standard_error:.2e}), by {:.1} standard errors: g is not \
                 close enough to normal for R_p = Phi(beta) (eq. (43)); trust the Monte Carlo value",
                (rp - rp_mc).abs() / standard_error.max(1.0 / *n as f64)
            ),
            Warning::Kinked { response, swaps, samples, min_gap } => write!(
                f,
                "{response} is kinked: it swapped order with a neighbouring mode in {swaps} of {samples} samples \
                 (smallest gap {} Hz); a polynomial cannot follow it there, use the tracked responses",
                if min_gap.is_finite() { format!("{min_gap:.4}") } else { "-".into() }
            ),
            Warning::LowMac { threshold, samples } => {
                let list: Vec<String> = samples.iter().take(20).map(|(i, m)| format!("{i} ({m:.3})")).collect();
                write!(
                    f,
                    "{} sample(s) have an assignment MAC below {threshold} (their tracked responses may follow another \
                     mode): {}{}",
                    samples.len(),
                    list.join(", "),
                    if samples.len() > 20 { ", ..." } else { "" }
                )
            }
        }
    }
}

/// The "## Warnings" section of report.md (empty when there are none).
pub fn markdown(warnings: &[Warning]) -> String {
    if warnings.is_empty() {
        return String::new();
    }
    let mut s = String::from("## Warnings\n\n");
    for w in warnings {
        s.push_str(&format!("- {w}\n"));
    }
    s.push('\n');
    s
}

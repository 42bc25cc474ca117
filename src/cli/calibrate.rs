//! `paquad calibrate [--mechanism FILE] [--h-joint MODE] [--evaluations N] [--restarts R]
//! [--write FILE] [--quiet]`: fit the constants the paper does not give to Table 2's
//! analytical column on poses I, III, V, VII (see [`paquad::mechanism::calibrate`]), report the
//! held-out error on poses II, IV, VI, VIII, and optionally write the calibrated mechanism file.

use super::ik::load_mechanism;
use super::table2::mode_name;
use super::{CliError, CliResult};
use paquad::mechanism::calibrate::{
    calibrate_rounds_targets, default_params, key_name, rewrite_toml, CalParam, TargetTerms,
};
use paquad::mechanism::file::DEFAULT_TOML;
use paquad::mechanism::paper::{compare_with, Matching};
use paquad::mechanism::HJointMode;
use std::path::PathBuf;

/// Arguments of `paquad calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Starting mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Treatment of the out-part rotation to calibrate: faithful, locked, stiffened, grounded
    /// (default: the file's).
    #[arg(long = "h-joint")]
    pub h_joint: Option<String>,
    /// Rail-column top end to calibrate: free, fixed or rigid (default: the file's).
    #[arg(long = "column-top")]
    pub column_top: Option<String>,
    /// Objective evaluations (each solves the 4 calibration poses).
    #[arg(long, default_value_t = 1500)]
    pub evaluations: usize,
    /// Nelder-Mead restarts from the best point.
    #[arg(long, default_value_t = 2)]
    pub restarts: usize,
    /// Rounds: the whole search (evaluations and restarts, the simplex step reset to its
    /// initial size) is repeated this many times, each round from the previous one's result.
    #[arg(long, default_value_t = 1)]
    pub rounds: usize,
    /// Write the calibrated mechanism file here (the starting file's text with the fitted
    /// values replaced and marked `# calibrated`).
    #[arg(long)]
    pub write: Option<PathBuf>,
    /// How our modes are paired with the paper's columns: `family` (lateral, torsion,
    /// vertical, as Section 4.2 describes them) or `order` (ascending frequency).
    #[arg(long = "match", default_value = "family")]
    pub matching: String,
    /// Also calibrate these `section.key` constants, `KEY=LO:HI` (SI units); repeatable.
    /// Keys: those of `paquad calibrate`'s JSON plus geometry.column_height,
    /// geometry.out_part_height, geometry.e0, geometry.p_hc, stiffness.h_joint_rotation.
    #[arg(long = "extra", value_name = "KEY=LO:HI")]
    pub extra: Vec<String>,
    /// Weight of issue 11's target terms (lateral split f2/f1 at pose I in 1.03-1.08, rise
    /// f(V)/f(I) of columns 2-5 in 1.2-1.5; calibration poses only) in the objective; 0: off.
    #[arg(long = "target-weight", default_value_t = 0.0)]
    pub target_weight: f64,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run `paquad calibrate`.
pub fn run(args: CalibrateArgs) -> CliResult {
    let mut base = load_mechanism(&args.mechanism)?;
    if let Some(h) = &args.h_joint {
        base.options.h_joint = match h.as_str() {
            "faithful" => HJointMode::Faithful,
            "locked" => HJointMode::Locked,
            "stiffened" => HJointMode::Stiffened,
            "grounded" => HJointMode::Grounded,
            _ => {
                return Err(CliError::input(format!(
                    "--h-joint `{h}`: expected faithful, locked, stiffened or grounded"
                )))
            }
        };
    }
    if let Some(c) = &args.column_top {
        base.options.column_top = paquad::mechanism::ColumnTop::from_name(c)
            .ok_or_else(|| CliError::input(format!("--column-top `{c}`: expected free, fixed or rigid")))?;
    }
    if args.evaluations < 10 {
        return Err(CliError::input("--evaluations must be at least 10"));
    }
    let matching = Matching::from_name(&args.matching)
        .ok_or_else(|| CliError::input(format!("--match `{}`: expected family or order", args.matching)))?;
    let mut params = default_params(base.options.h_joint);
    for x in &args.extra {
        let bad = || CliError::input(format!("--extra `{x}`: expected KEY=LO:HI with 0 < LO < HI"));
        let (k, r) = x.split_once('=').ok_or_else(bad)?;
        let (lo, hi) = r.split_once(':').ok_or_else(bad)?;
        let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return Err(bad());
        }
        let key = key_name(k.trim())
            .ok_or_else(|| CliError::input(format!("--extra: `{}` is not a calibratable key", k.trim())))?;
        params.retain(|p| p.key != key);
        params.push(CalParam { key, lo, hi, why: "given with --extra" });
    }
    if args.rounds == 0 {
        return Err(CliError::input("--rounds must be at least 1"));
    }
    if !(args.target_weight >= 0.0 && args.target_weight.is_finite()) {
        return Err(CliError::input("--target-weight must be a finite value >= 0"));
    }
    let targets = TargetTerms { weight: args.target_weight };
    let cal = calibrate_rounds_targets(&base, &params, args.evaluations, args.restarts, args.rounds, matching, targets);
    let cmp = compare_with(&cal.mechanism, matching);
    if let Some(path) = &args.write {
        let text = match &args.mechanism {
            Some(p) => std::fs::read_to_string(p).map_err(|e| CliError::input(format!("{}: {e}", p.display())))?,
            None => DEFAULT_TOML.to_string(),
        };
        let vals: Vec<(&str, f64)> = cal.values.iter().map(|v| (v.0, v.2)).collect();
        let mut out = rewrite_toml(&text, &vals);
        let h = mode_name(base.options.h_joint);
        let top = base.options.column_top.name();
        let keep_comment = |l: &str| l.split_once('#').map(|(_, c)| format!("     #{c}")).unwrap_or_default();
        out = out
            .lines()
            .map(|l| {
                if l.starts_with("h_joint = ") {
                    format!("h_joint = \"{h}\"{}", keep_comment(l))
                } else if l.starts_with("column_top = ") {
                    format!("column_top = \"{top}\"{}", keep_comment(l))
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n";
        if out.starts_with("# PaQuad PM mechanism file, UNCALIBRATED") {
            let first = out.find('\n').unwrap_or(out.len());
            let matching = matching.name();
            let mut extra: String = args.extra.iter().map(|x| format!(" --extra {x}")).collect();
            if args.target_weight > 0.0 {
                extra += &format!(" --target-weight {}", args.target_weight);
            }
            out.replace_range(..first, &format!("# PaQuad PM mechanism file, calibrated by `paquad calibrate --h-joint {h} --column-top {top} --match {matching}{extra} --evaluations {} --restarts {} --rounds {}` from mechanisms/paquad-start.toml.", args.evaluations, args.restarts, args.rounds));
        }
        std::fs::write(path, out).map_err(|e| CliError::input(format!("--write {}: {e}", path.display())))?;
    }
    if !args.quiet {
        let out = serde_json::json!({
            "h_joint": mode_name(base.options.h_joint),
            "matching": matching.name(),
            "column_top": base.options.column_top,
            "objective_start": cal.objective_start,
            "objective_end": cal.objective_end,
            "evaluations": cal.evaluations,
            "parameters": cal.values.iter().zip(&params).map(|(v, p)| serde_json::json!({"key": v.0, "start": v.1, "calibrated": v.2, "lo": v.3, "hi": v.4, "at_bound": (v.2 / v.3 - 1.0).abs() < 1e-3 || (v.2 / v.4 - 1.0).abs() < 1e-3, "why": p.why})).collect::<Vec<_>>(),
            "mean_err_calibration": cmp.mean_err_calibration,
            "mean_err_held_out": cmp.mean_err_held_out,
            "max_err_held_out": cmp.max_err_held_out,
            "max_err_all": cmp.max_err_all,
            "ratio_v_over_i": cmp.ratio_v_over_i,
            "mode1_spread": cmp.mode1_spread,
        });
        println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
    }
    Ok(())
}

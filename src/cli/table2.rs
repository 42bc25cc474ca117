//! `paquad table2 [--out DIR] [--mechanism FILE] [--quiet]`: the paper's Table 2 side by side
//! with our frequencies, for every treatment of the out-part rotation (the mechanism file's
//! own and the others), written as CSV plus a Markdown report.

use super::ik::load_mechanism;
use super::{CliError, CliResult};
use paquad::mechanism::paper::{compare_with, rel_err, Matching, Table2Comparison, TABLE2};
use paquad::mechanism::{HJointMode, Mechanism};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `paquad table2`.
#[derive(Debug, clap::Args)]
pub struct Table2Args {
    /// Output directory.
    #[arg(long, default_value = "results/table2")]
    pub out: PathBuf,
    /// Mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Name of a treatment as in the mechanism file.
pub fn mode_name(m: HJointMode) -> &'static str {
    match m {
        HJointMode::Faithful => "faithful",
        HJointMode::Locked => "locked",
        HJointMode::Stiffened => "stiffened",
        HJointMode::Grounded => "grounded",
    }
}

/// CSV text of one comparison.
pub fn csv(c: &Table2Comparison) -> String {
    let mut s = String::from("pose,z_m,alpha_rad,beta_rad,gamma_rad,mode,ours_hz,analytical_hz,err_analytical,simulation_hz,err_simulation,experiment_hz,err_experiment\n");
    for (i, row) in TABLE2.iter().enumerate() {
        for m in 0..6 {
            let ours = c.ours[i].as_ref().map(|f| f[m]).unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "{},{},{:.6},{:.6},{:.6},{},{:.4},{},{:.4},{},{:.4},{},{:.4}",
                row.name,
                row.pose.z,
                row.pose.alpha,
                row.pose.beta,
                row.pose.gamma,
                m + 1,
                ours,
                row.analytical[m],
                rel_err(ours, row.analytical[m]),
                row.simulation[m],
                rel_err(ours, row.simulation[m]),
                row.experiment[m],
                rel_err(ours, row.experiment[m]),
            );
        }
    }
    s
}

/// Markdown section of one comparison.
pub fn markdown(name: &str, matching: Matching, c: &Table2Comparison) -> String {
    let (how, cols) = match matching {
        Matching::Order => ("modes paired by order", "| pose | f1 | f2 | f3 | f4 | f5 | f6 |"),
        Matching::Family => (
            "modes paired by family",
            "| pose | lateral 1 | lateral 2 | torsion 1 | torsion 2 | vertical 1 | vertical 2 |",
        ),
    };
    let mut s = format!("## h_joint = \"{name}\", {how}\n\n{cols}\n|---|---|---|---|---|---|---|\n");
    for (i, row) in TABLE2.iter().enumerate() {
        let cells: Vec<String> = (0..6)
            .map(|m| match &c.ours[i] {
                Ok(f) => format!(
                    "{:.1} / {:.1} ({:+.0} %)",
                    f[m],
                    row.analytical[m],
                    100.0 * rel_err(f[m], row.analytical[m])
                ),
                Err(_) => "failed".to_string(),
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", row.name, cells.join(" | "));
        if let Err(e) = &c.ours[i] {
            let _ = writeln!(s, "\n(pose {}: {e})\n", row.name);
        }
    }
    let unmatched: Vec<String> = TABLE2
        .iter()
        .zip(&c.unmatched)
        .filter(|(_, u)| !u.is_empty())
        .map(|(row, u)| {
            format!(
                "{}: {}",
                row.name,
                u.iter().map(|(f, fam)| format!("{f:.1} Hz ({fam})")).collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    if !unmatched.is_empty() {
        let _ = writeln!(
            s,
            "\nOur modes below the highest paired one that no column is paired with: {}.",
            unmatched.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "\nCells: ours / paper analytical (relative error). Mean |error| on the calibration poses I, III, V, VII: {:.1} %; on the held-out poses II, IV, VI, VIII: {:.1} % (worst mode {:.1} %); worst over all poses {:.1} %.\nRatio f(V)/f(I), modes 1-6: {} (paper: 1.00, 1.32, 1.32, 1.36, 1.36, 1.06). Spread of mode 1 over the 8 poses (max-min)/mean: {:.1} % (paper: 4 %).\n",
        100.0 * c.mean_err_calibration, 100.0 * c.mean_err_held_out, 100.0 * c.max_err_held_out, 100.0 * c.max_err_all,
        c.ratio_v_over_i.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>().join(", "),
        100.0 * c.mode1_spread
    );
    s
}

/// Run `paquad table2`.
pub fn run(args: Table2Args) -> CliResult {
    let base: Mechanism = load_mechanism(&args.mechanism)?;
    std::fs::create_dir_all(&args.out).map_err(|e| CliError::input(format!("--out {}: {e}", args.out.display())))?;
    let mut modes = vec![base.options.h_joint];
    for m in [HJointMode::Locked, HJointMode::Faithful, HJointMode::Stiffened, HJointMode::Grounded] {
        if !modes.contains(&m) {
            modes.push(m);
        }
    }
    let mut md = String::from("# Table 2: PaQuad PM natural frequencies, ours beside the paper's\n\n");
    let _ = writeln!(md, "Generated by `paquad table2`{}. The first section is the mechanism file's own treatment of the out-part rotation (the default); the others change only `options.h_joint`, with every other constant as calibrated for the default. CSV files also give the errors against the simulation and experiment columns.\n",
        args.mechanism.as_ref().map(|p| format!(" with `--mechanism {}`", p.display())).unwrap_or_default());
    let _ = writeln!(md, "Two pairings of our modes with the paper's six columns: by order (our lowest six, ascending) and by family (columns 1-2 against our two lowest lateral modes, 3-4 against the two lowest torsion modes, 5-6 against the two lowest vertical modes, classified from the motion of the in-part ends D_i: `paquad freq --describe`; the paper's columns are ordered by mode, not by frequency, since column 4 exceeds column 5 at poses I, II and V). CSV files: `table2_<h_joint>.csv` (by order) and `table2_<h_joint>_family.csv`.\n");
    let mut summary = Vec::new();
    for (mode, matching) in modes.iter().flat_map(|m| [(*m, Matching::Order), (*m, Matching::Family)]) {
        let mut m = base.clone();
        m.options.h_joint = mode;
        let c = compare_with(&m, matching);
        let name = mode_name(mode);
        let suffix = if matching == Matching::Family { "_family" } else { "" };
        let path = args.out.join(format!("table2_{name}{suffix}.csv"));
        std::fs::write(&path, csv(&c)).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        md.push_str(&markdown(name, matching, &c));
        summary.push(serde_json::json!({
            "h_joint": name,
            "matching": matching,
            "mean_err_calibration": c.mean_err_calibration,
            "mean_err_held_out": c.mean_err_held_out,
            "max_err_held_out": c.max_err_held_out,
            "ratio_v_over_i": c.ratio_v_over_i,
            "mode1_spread": c.mode1_spread,
            "unmatched_hz": c.unmatched,
            "frequencies_hz": c.ours.iter().map(|r| r.as_ref().map(|f| serde_json::json!(f)).unwrap_or(serde_json::Value::Null)).collect::<Vec<_>>(),
        }));
    }
    // Sensitivity preview (issue 3): elasticities at pose I with the default treatment.
    let el = paquad::mechanism::paper::elasticities(&base, TABLE2[0].pose);
    md.push_str("## Sensitivity preview: elasticities d ln f / d ln x at pose I\n\n| parameter | f1 | f2 | f3 | f4 | f5 | f6 |\n|---|---|---|---|---|---|---|\n");
    let mut csv_el = String::from("parameter,f1,f2,f3,f4,f5,f6\n");
    for (j, p) in paquad::mechanism::params::TABLE3.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {} |",
            p.name,
            el[j].iter().map(|v| format!("{v:+.3}")).collect::<Vec<_>>().join(" | ")
        );
        let _ =
            writeln!(csv_el, "{},{}", p.name, el[j].iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(","));
    }
    let path = args.out.join("elasticities_pose_I.csv");
    std::fs::write(&path, csv_el).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    let path = args.out.join("table2.md");
    std::fs::write(&path, md).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    if !args.quiet {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "out": args.out, "treatments": summary }))
                .map_err(|e| CliError::failure(e.to_string()))?
        );
    }
    Ok(())
}

//! `paquad freq --pose Z,ALPHA,BETA,GAMMA [--modes N] [--set NAME=VALUE ...] [--json]
//! [--mechanism FILE] [--export DIR] [--quiet]`: actuator travels and the lowest natural
//! frequencies of the PaQuad PM at a pose (paper eq. (35)).

use super::ik::{load_mechanism, parse_number, parse_pose};
use super::{CliError, CliResult};
use paquad::mechanism::{evaluate_with, reduced_system, EvalOptions, Mechanism, MechanismError};
use paquad::modal::Method;
use std::path::PathBuf;

/// Arguments of `paquad freq`.
#[derive(Debug, clap::Args)]
pub struct FreqArgs {
    /// Pose `Z,ALPHA,BETA,GAMMA`: z of O' in m, Euler angles in rad (`pi/12` style allowed).
    #[arg(long, allow_hyphen_values = true)]
    pub pose: String,
    /// Number of modes.
    #[arg(long, default_value_t = 6)]
    pub modes: usize,
    /// Override a Table 3 design parameter, `NAME=VALUE` (m); repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Print JSON (the default output is also JSON; kept for scripts that pass it).
    #[arg(long)]
    pub json: bool,
    /// Mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Write the reduced M and K as Matrix Market files into this directory.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Describe each mode (kinetic energy by limb and part, slider and ATP motion), as in the
    /// paper's Section 4.2; adds the JSON key `modes`.
    #[arg(long)]
    pub describe: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parse `--set NAME=VALUE` items (names checked against Table 3).
pub fn parse_sets(sets: &[String]) -> CliResult<Vec<(String, f64)>> {
    sets.iter()
        .map(|s| {
            let (n, v) =
                s.split_once('=').ok_or_else(|| CliError::input(format!("--set `{s}`: expected NAME=VALUE")))?;
            let n = n.trim();
            if paquad::mechanism::params::design_parameter(n).is_none() {
                return Err(CliError::input(format!(
                    "--set: unknown design parameter `{n}` (use a Table 3 name such as h_ip2)"
                )));
            }
            let v = parse_number(v)
                .filter(|x| x.is_finite())
                .ok_or_else(|| CliError::input(format!("--set {n}: `{v}` is not a finite number")))?;
            Ok((n.to_string(), v))
        })
        .collect()
}

/// Map a mechanism error to a CLI error (bad input -> exit 2, numerical failure -> exit 1).
pub fn mech_error(e: MechanismError) -> CliError {
    match e {
        MechanismError::Modal(_) => CliError::failure(e.to_string()),
        _ => CliError::input(e.to_string()),
    }
}

/// Run `paquad freq`.
pub fn run(args: FreqArgs) -> CliResult {
    let pose = parse_pose(&args.pose)?;
    if args.modes == 0 {
        return Err(CliError::input("--modes must be at least 1"));
    }
    let sets = parse_sets(&args.set)?;
    let base = load_mechanism(&args.mechanism)?;
    let refs: Vec<(&str, f64)> = sets.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let mech: Mechanism = base.with_design(&refs).map_err(|e| CliError::input(format!("--set: {e}")))?;
    let ev = evaluate_with(
        &mech,
        &[],
        pose,
        EvalOptions { n_modes: args.modes, want_shapes: false, method: Method::ShiftInvert },
    )
    .map_err(|e| match e {
        MechanismError::Ik(_) => CliError::input(format!("--pose {}: {e}", args.pose)),
        other => mech_error(other),
    })?;
    if let Some(dir) = &args.export {
        let sys = reduced_system(&mech, pose).map_err(mech_error)?;
        std::fs::create_dir_all(dir).map_err(|e| CliError::input(format!("--export {}: {e}", dir.display())))?;
        paquad::io::matrix_market::write_symmetric_file(&dir.join("M.mtx"), &sys.m, "PaQuad PM reduced mass matrix")
            .map_err(|e| CliError::input(format!("--export: {e}")))?;
        paquad::io::matrix_market::write_symmetric_file(
            &dir.join("K.mtx"),
            &sys.k,
            "PaQuad PM reduced stiffness matrix",
        )
        .map_err(|e| CliError::input(format!("--export: {e}")))?;
    }
    if args.quiet {
        return Ok(());
    }
    let modes = if args.describe { Some(describe_modes(&mech, pose, args.modes)?) } else { None };
    let mut out = serde_json::json!({
        "pose": {"z": pose.z, "alpha": pose.alpha, "beta": pose.beta, "gamma": pose.gamma},
        "actuators_m": ev.actuators_m,
        "frequencies_hz": ev.frequencies_hz,
        "n_free_dofs": ev.n_free_dofs,
        "h_joint": mech.options.h_joint,
        "design": sets.iter().map(|(n, v)| (n.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
    });
    if let Some(m) = modes {
        out["modes"] = m;
    }
    println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
    Ok(())
}

/// Mode descriptions of `paquad freq --describe` (frequency, summary and the numbers behind it).
fn describe_modes(mech: &Mechanism, pose: paquad::kinematics::Pose, n: usize) -> CliResult<serde_json::Value> {
    let built = paquad::mechanism::build(mech, pose).map_err(mech_error)?;
    let res = paquad::modal::solve(
        &built.model,
        &paquad::modal::ModalOptions { n_modes: n, want_shapes: true, method: Method::ShiftInvert, max_rigid_modes: n },
    )
    .map_err(|e| CliError::failure(e.to_string()))?;
    let shapes = res.shapes.unwrap_or_default();
    let fail = |e: paquad::fe::FeError| CliError::failure(e.to_string());
    let families = paquad::mechanism::diagnostics::classify_modes(
        &built,
        &res.frequencies_hz,
        &shapes,
        paquad::mechanism::paper::CLUSTER_TOL,
    )
    .map_err(fail)?;
    let mut out = Vec::new();
    for ((f, phi), (family, shares)) in res.frequencies_hz.iter().zip(&shapes).zip(families) {
        let mut d = paquad::mechanism::diagnostics::describe_mode(&built, phi).map_err(fail)?;
        // near-degenerate modes are classified as a cluster (see `classify_modes`)
        d.family = family;
        d.family_shares = shares;
        let mut v = serde_json::to_value(&d).map_err(|e| CliError::failure(e.to_string()))?;
        v["frequency_hz"] = serde_json::json!(f);
        out.push(v);
    }
    Ok(serde_json::Value::Array(out))
}

//! `paquad ik --pose Z,ALPHA,BETA,GAMMA [--mechanism FILE] [--quiet]`: inverse kinematics of
//! the PaQuad PM (paper eqs. (1)-(6)); prints JSON with `actuators_m` and the joint points.

use super::{CliError, CliResult};
use paquad::kinematics::Pose;
use paquad::mechanism::Mechanism;
use std::path::PathBuf;

/// Arguments of `paquad ik`.
#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Pose `Z,ALPHA,BETA,GAMMA`: z of O' in m, Euler angles in rad (`pi/12` style allowed).
    #[arg(long, allow_hyphen_values = true)]
    pub pose: String,
    /// Mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Parse one number: a decimal, or `[-][k*]pi[/n]`.
pub fn parse_number(s: &str) -> Option<f64> {
    let s = s.trim();
    if let Ok(v) = s.parse::<f64>() {
        return Some(v);
    }
    let (sign, body) = match s.strip_prefix('-') {
        Some(b) => (-1.0, b),
        None => (1.0, s),
    };
    let (num, den) = match body.split_once('/') {
        Some((a, b)) => (a, b.trim().parse::<f64>().ok()?),
        None => (body, 1.0),
    };
    let num = num.trim();
    let k = if num == "pi" {
        1.0
    } else {
        num.strip_suffix("pi")?.trim().trim_end_matches('*').trim().parse::<f64>().ok()?
    };
    Some(sign * k * std::f64::consts::PI / den)
}

/// Parse `Z,ALPHA,BETA,GAMMA`.
pub fn parse_pose(s: &str) -> CliResult<Pose> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 4 {
        return Err(CliError::input(format!("--pose `{s}`: expected 4 comma-separated values Z,ALPHA,BETA,GAMMA")));
    }
    let mut v = [0.0; 4];
    for (i, p) in parts.iter().enumerate() {
        v[i] = parse_number(p)
            .filter(|x| x.is_finite())
            .ok_or_else(|| CliError::input(format!("--pose: `{p}` is not a finite number")))?;
    }
    Ok(Pose::new(v[0], v[1], v[2], v[3]))
}

/// Load the mechanism file given by `--mechanism`, or the embedded default.
pub fn load_mechanism(path: &Option<PathBuf>) -> CliResult<Mechanism> {
    match path {
        None => Ok(Mechanism::default()),
        Some(p) => Mechanism::from_file(p).map_err(|e| CliError::input(e.to_string())),
    }
}

fn vec3(v: &nalgebra::Vector3<f64>) -> serde_json::Value {
    serde_json::json!([v.x, v.y, v.z])
}

/// Run `paquad ik`.
pub fn run(args: IkArgs) -> CliResult {
    let pose = parse_pose(&args.pose)?;
    let mech = load_mechanism(&args.mechanism)?;
    let sol = mech.kinematics().solve(pose).map_err(|e| CliError::input(format!("pose {}: {e}", args.pose)))?;
    if args.quiet {
        return Ok(());
    }
    let out = serde_json::json!({
        "pose": {"z": pose.z, "alpha": pose.alpha, "beta": pose.beta, "gamma": pose.gamma},
        "actuators_m": sol.q,
        "x_o": sol.r_o.x,
        "y_o": sol.r_o.y,
        "z_o": sol.r_o.z,
        "gamma1": sol.gamma1,
        "e": sol.e,
        "rotation": [[sol.r[(0,0)], sol.r[(0,1)], sol.r[(0,2)]], [sol.r[(1,0)], sol.r[(1,1)], sol.r[(1,2)]], [sol.r[(2,0)], sol.r[(2,1)], sol.r[(2,2)]]],
        "a_points": sol.a_pts.iter().map(vec3).collect::<Vec<_>>(),
        "c_points": sol.c_pts.iter().map(vec3).collect::<Vec<_>>(),
        "d_points": sol.d.iter().map(vec3).collect::<Vec<_>>(),
        "bar_directions": sol.s3.iter().map(vec3).collect::<Vec<_>>(),
    });
    println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
    Ok(())
}

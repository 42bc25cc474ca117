//! `paquad map [--z 1.0] [--gamma 0] [--alpha-range -40,40] [--beta-range -40,40] [--step 5]
//! [--modes 6] [--match order|family] [--mechanism FILE] [--set NAME=VALUE ...] [--threads N] [--out DIR] [--quiet]`:
//! workspace maps of the natural frequencies (the paper's Fig. 6). Angles are degrees on the
//! command line and radians inside; writes `map.csv`, `map.parquet` and `f<k>.svg` per mode into
//! `--out` (default `results/maps`), and prints a JSON summary.

use super::freq::parse_sets;
use super::ik::{load_mechanism, parse_number};
use super::{CliError, CliResult};
use paquad::io::plots::heat_map;
use paquad::io::progress::progress_for;
use paquad::workbench::map::{axis_deg, compute_map, map_table, MapError, MapSpec, PointStatus};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `paquad map`.
#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Height z of O', m.
    #[arg(long, default_value_t = 1.0)]
    pub z: f64,
    /// Spin angle gamma, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub gamma: f64,
    /// alpha range `LO,HI`, degrees.
    #[arg(long, default_value = "-40,40", allow_hyphen_values = true)]
    pub alpha_range: String,
    /// beta range `LO,HI`, degrees.
    #[arg(long, default_value = "-40,40", allow_hyphen_values = true)]
    pub beta_range: String,
    /// Grid step of alpha and beta, degrees.
    #[arg(long, default_value_t = 5.0)]
    pub step: f64,
    /// Number of modes (with `--match family`: 6, the paired columns).
    #[arg(long, default_value_t = 6)]
    pub modes: usize,
    /// Columns: `order` (the lowest frequencies, ascending: f1..fN) or `family` (paired by mode
    /// family as Table 2: lateral_1, lateral_2, torsion_1, torsion_2, vertical_1, vertical_2;
    /// each follows a kind of mode across the grid).
    #[arg(long = "match", default_value = "order")]
    pub matching: String,
    /// Mechanism file (default: the embedded mechanisms/paquad.toml).
    #[arg(long)]
    pub mechanism: Option<PathBuf>,
    /// Override a Table 3 design parameter, `NAME=VALUE` (m); repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "results/maps")]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_range(flag: &str, s: &str) -> CliResult<(f64, f64)> {
    let (a, b) =
        s.split_once(',').ok_or_else(|| CliError::input(format!("{flag} `{s}`: expected LO,HI in degrees")))?;
    let p = |v: &str| {
        parse_number(v)
            .filter(|x| x.is_finite())
            .ok_or_else(|| CliError::input(format!("{flag}: `{v}` is not a finite number")))
    };
    Ok((p(a)?, p(b)?))
}

/// Run `paquad map`.
pub fn run(args: MapArgs) -> CliResult {
    let (alo, ahi) = parse_range("--alpha-range", &args.alpha_range)?;
    let (blo, bhi) = parse_range("--beta-range", &args.beta_range)?;
    let alpha_deg = axis_deg("--alpha-range", alo, ahi, args.step).map_err(|e| CliError::input(e.to_string()))?;
    let beta_deg = axis_deg("--beta-range", blo, bhi, args.step).map_err(|e| CliError::input(e.to_string()))?;
    if !args.z.is_finite() || !args.gamma.is_finite() {
        return Err(CliError::input("--z and --gamma must be finite"));
    }
    if args.modes == 0 {
        return Err(CliError::input("--modes must be at least 1"));
    }
    if args.threads == Some(0) {
        return Err(CliError::input("--threads must be at least 1"));
    }
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let sets = parse_sets(&args.set)?;
    let refs: Vec<(&str, f64)> = sets.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    let mech =
        load_mechanism(&args.mechanism)?.with_design(&refs).map_err(|e| CliError::input(format!("--set: {e}")))?;
    let matching = paquad::mechanism::paper::Matching::from_name(&args.matching)
        .ok_or_else(|| CliError::input(format!("--match `{}`: expected order or family", args.matching)))?;
    let spec =
        MapSpec { z: args.z, gamma: args.gamma.to_radians(), alpha_deg, beta_deg, n_modes: args.modes, matching };
    spec.validate().map_err(|e| match e {
        MapError::Field { .. } => CliError::input(format!("--{e}")),
        MapError::FamilyColumns { columns, .. } => CliError::input(format!(
            "--match family maps the {columns} paired columns: --modes must be {columns} (or left out)"
        )),
        _ => CliError::input(e.to_string()),
    })?;

    std::fs::create_dir_all(&args.out).map_err(|e| CliError::input(format!("--out {}: {e}", args.out.display())))?;
    let progress = progress_for(args.quiet);
    let t0 = Instant::now();
    let map = compute_map(&mech, &spec, threads, progress.as_ref()).map_err(|e| match e {
        MapError::Threads { .. } => CliError::failure(e.to_string()),
        _ => CliError::input(e.to_string()),
    })?;
    let seconds = t0.elapsed().as_secs_f64();

    let table = map_table(&map);
    table.write_csv(&args.out.join("map.csv")).map_err(|e| CliError::failure(e.to_string()))?;
    table.write_parquet(&args.out.join("map.parquet")).map_err(|e| CliError::failure(e.to_string()))?;
    let mut modes = Vec::new();
    for (k, name) in spec.columns().iter().enumerate() {
        let title = format!("{name} (Hz), z = {} m, gamma = {} deg", args.z, args.gamma);
        heat_map(
            &args.out.join(format!("{name}.svg")),
            &title,
            "alpha (deg)",
            "beta (deg)",
            "Hz",
            &spec.alpha_deg,
            &spec.beta_deg,
            &map.mode_grid(k),
        )
        .map_err(CliError::failure)?;
        if let Some((max, min)) = map.extremes(k) {
            modes.push(serde_json::json!({
                "mode": k + 1,
                "column": name,
                "max_hz": max.2, "max_at_deg": [max.0, max.1],
                "min_hz": min.2, "min_at_deg": [min.0, min.1],
            }));
        }
    }
    if args.quiet {
        return Ok(());
    }
    let count = |s: PointStatus| map.points.iter().filter(|p| p.status == s).count();
    let out = serde_json::json!({
        "out": args.out.display().to_string(),
        "points": map.points.len(),
        "ok": count(PointStatus::Ok),
        "unreachable": count(PointStatus::Unreachable),
        "failed": count(PointStatus::Failed),
        "threads": threads,
        "wall_seconds": seconds,
        "modes": modes,
    });
    println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
    Ok(())
}

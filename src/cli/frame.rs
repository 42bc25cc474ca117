//! `paquad frame FILE.json`: natural frequencies of a generic frame (JSON format of
//! `docs/frame-format.md`), printed as a JSON object.

use std::path::PathBuf;

use super::{CliError, CliResult};
use paquad::io::frame_json::read_frame;
use paquad::io::matrix_market::write_symmetric_file;
use paquad::modal::{solve_system, Method, ModalError, ModalOptions, ReducedSystem};

/// The eigen route, as given on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Dense for small reduced systems, shift-invert Lanczos for large ones.
    Auto,
    /// Dense Cholesky reduction and full symmetric eigensolver.
    Dense,
    /// Sparse shift-invert Lanczos in the M inner product.
    ShiftInvert,
}

#[derive(Debug, clap::Args)]
pub struct FrameArgs {
    /// The frame file (JSON).
    pub file: PathBuf,
    /// Number of lowest natural frequencies to print.
    #[arg(long, default_value_t = 6)]
    pub modes: usize,
    /// Eigen route.
    #[arg(long, value_enum, default_value_t = MethodArg::Auto)]
    pub method: MethodArg,
    /// Also print the mode shapes (all node DoFs, node order, M-orthonormal).
    #[arg(long)]
    pub shapes: bool,
    /// Number of zero-frequency (rigid-body) modes allowed.
    #[arg(long, default_value_t = 0)]
    pub rigid_modes: usize,
    /// Write the reduced mass and stiffness matrices as Matrix Market files (M_r.mtx, K_r.mtx)
    /// into this directory.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: FrameArgs) -> CliResult {
    if args.modes == 0 {
        return Err(CliError::input("--modes must be at least 1"));
    }
    let model = read_frame(&args.file).map_err(|e| CliError::input(e.to_string()))?;
    let file = args.file.display().to_string();
    let numeric = |e: ModalError| match e {
        ModalError::Model(_) => CliError::input(format!("{file}: {e}")),
        _ => CliError::failure(format!("{file}: {e}")),
    };
    let sys = ReducedSystem::new(&model).map_err(numeric)?;
    if let Some(dir) = &args.export {
        std::fs::create_dir_all(dir).map_err(|e| CliError::input(format!("{}: cannot create: {e}", dir.display())))?;
        for (name, a) in [("M_r.mtx", &sys.m), ("K_r.mtx", &sys.k)] {
            let p = dir.join(name);
            write_symmetric_file(&p, a, &format!("reduced {} of {file}", &name[..1]))
                .map_err(|e| CliError::input(format!("{}: cannot write: {e}", p.display())))?;
        }
    }
    let method = match args.method {
        MethodArg::Auto => Method::Auto,
        MethodArg::Dense => Method::Dense,
        MethodArg::ShiftInvert => Method::ShiftInvert,
    };
    let opts =
        ModalOptions { n_modes: args.modes, want_shapes: args.shapes, method, max_rigid_modes: args.rigid_modes };
    let r = solve_system(&sys, &opts).map_err(numeric)?;
    if !args.quiet {
        let mut out = serde_json::json!({
            "file": file,
            "n_free_dofs": r.n_free_dofs,
            "frequencies_hz": r.frequencies_hz,
            "eigenvalues": r.eigenvalues,
        });
        if let Some(s) = r.shapes {
            out["shapes"] = serde_json::json!(s);
        }
        println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
    }
    Ok(())
}

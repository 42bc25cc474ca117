//! # paquad
//!
//! Elastodynamic design studies of parallel manipulators, first of all the PaQuad PM
//! (four PRS limbs carrying an articulated traveling plate).
//!
//! The modules follow the pipeline, and dependencies point one way (down this list):
//!
//! * [`kinematics`]: inverse kinematics of the PaQuad PM (paper Section 2, eqs. (1)-(6)).
//! * [`mechanism`]: the PaQuad builder: parameters, substructures (translation, bar, ATP) and
//!   the mechanism assembly (paper Section 3, eqs. (13)-(35)), producing a generic frame model.
//! * [`fe`]: the generic frame finite-element model: nodes, Euler-Bernoulli beams, lumped
//!   masses, springs, fixed DoFs and linear multi-point constraints eliminated by a
//!   transformation (paper eq. (12) and the B, D, A matrices of the appendix).
//! * [`modal`]: the generalized symmetric eigenproblem K phi = w^2 M phi (paper eq. (35)).
//! * [`doe`]: design space, samplers, surrogate fit, metrics, reliability and sensitivity
//!   (paper Section 5, eqs. (36)-(46)). Numeric kernels, no I/O.
//! * [`models`]: the "parameter vector in, response vector out" models a study evaluates.
//! * [`study`]: orchestration of a study file: design, parallel evaluation, fits, ranking.
//! * [`workbench`]: the PaQuad's own tools beside the study pipeline: workspace maps,
//!   elasticity previews, evaluation benchmarks.
//! * [`io`]: files at the edges: frame JSON, tables (Parquet/CSV), plots (SVG), progress.
//!
//! The command-line front end lives in the `paquad` binary only (`src/main.rs`, `src/cli/`):
//! the library knows no flags and no exit codes; its errors are typed values that the binary
//! phrases.

pub mod doe;
pub mod fe;
pub mod io;
pub mod kinematics;
pub mod mechanism;
pub mod modal;
pub mod models;
pub mod study;
pub mod workbench;

/// The layering rules, checked on the source: `study` knows no mechanism (only model kinds),
/// `io` knows no study, the library has no CLI and its messages name no command-line flag.
#[cfg(test)]
mod layering {
    use std::path::Path;

    fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                sources(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap()));
            }
        }
    }

    fn files(sub: &str) -> Vec<(String, String)> {
        let mut v = Vec::new();
        sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(sub), &mut v);
        assert!(!v.is_empty(), "no sources under src/{sub}");
        v
    }

    #[test]
    fn study_knows_no_mechanism_and_io_no_study() {
        for (f, text) in files("study") {
            for bad in ["crate::mechanism", "crate::kinematics", "crate::workbench"] {
                assert!(!text.contains(bad), "{f} uses {bad}");
            }
        }
        for (f, text) in files("io") {
            assert!(!text.contains("crate::study"), "{f} uses crate::study");
        }
    }

    #[test]
    fn the_library_has_no_cli_and_names_no_flag() {
        let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
        assert!(!lib.lines().any(|l| l.trim_start().starts_with("pub mod cli")), "lib.rs exports the CLI");
        let flag = |s: &str| {
            // A `--word` inside a string literal on a line that is not a comment.
            let mut in_str = false;
            let b = s.as_bytes();
            for i in 0..b.len() {
                if b[i] == b'"' && (i == 0 || b[i - 1] != b'\\') {
                    in_str = !in_str;
                } else if in_str && b[i..].starts_with(b"--") && b.get(i + 2).is_some_and(|c| c.is_ascii_lowercase()) {
                    return true;
                }
            }
            false
        };
        for sub in ["study", "models", "workbench", "mechanism", "doe", "fe", "modal", "io", "kinematics"] {
            for (f, text) in files(sub) {
                for (i, l) in text.lines().enumerate() {
                    let code = l.trim_start();
                    if code.starts_with("//") {
                        continue;
                    }
                    assert!(!flag(code), "{f}:{}: a library message names a flag: {l}", i + 1);
                }
            }
        }
    }
}

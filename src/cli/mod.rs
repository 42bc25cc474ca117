//! Command-line front end: clap argument structs (one file per command) validated into the
//! library's configurations, and the typed [`CliError`] that `main.rs` turns into an exit code.

use clap::{Parser, Subcommand};

pub mod analyze;
pub mod bench;
pub mod calibrate;
pub mod compare;
pub mod export;
pub mod frame;
pub mod freq;
pub mod ik;
pub mod map;
pub mod plan;
pub mod preview;
pub mod run;
pub mod summary;
pub mod table2;

/// What kind of failure, which decides the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a file, field, value or path the user gave. Exit code 2.
    Input,
    /// A numerical failure or an internal error. Exit code 1.
    Failure,
    /// Interrupted by the user (Ctrl-C). Exit code 130.
    Interrupted,
}

/// The error every command returns: a one-line message and its kind.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{message}")]
pub struct CliError {
    pub kind: ErrorKind,
    pub message: String,
}

impl CliError {
    pub fn input(message: impl Into<String>) -> Self {
        CliError { kind: ErrorKind::Input, message: message.into() }
    }
    pub fn failure(message: impl Into<String>) -> Self {
        CliError { kind: ErrorKind::Failure, message: message.into() }
    }
    pub fn interrupted(message: impl Into<String>) -> Self {
        CliError { kind: ErrorKind::Interrupted, message: message.into() }
    }
    pub fn exit_code(&self) -> i32 {
        match self.kind {
            ErrorKind::Input => 2,
            ErrorKind::Failure => 1,
            ErrorKind::Interrupted => 130,
        }
    }
}

pub type CliResult<T = ()> = Result<T, CliError>;

#[derive(Debug, Parser)]
#[command(name = "paquad", version, about = "Elastodynamic design studies of parallel manipulators (the PaQuad PM)")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Natural frequencies of a generic frame given as JSON.
    Frame(frame::FrameArgs),
    /// Inverse kinematics of the PaQuad PM: actuator travels for a pose.
    Ik(ik::IkArgs),
    /// Natural frequencies of the PaQuad PM at a pose.
    Freq(freq::FreqArgs),
    /// Workspace maps of the frequencies over an alpha x beta grid.
    Map(map::MapArgs),
    /// Time full model evaluations at random parameter sets.
    Bench(bench::BenchArgs),
    /// Elasticities of the lowest frequencies to the 20 design parameters at a pose.
    SensitivityPreview(preview::PreviewArgs),
    /// Fit the unknown constants of the mechanism file to the paper's Table 2.
    Calibrate(calibrate::CalibrateArgs),
    /// Reproduce the paper's Table 2 side by side.
    Table2(table2::Table2Args),
    /// Run a study file: design, evaluation, fits, accuracy, sensitivity, ranking.
    Run(run::RunArgs),
    /// Validate a study file and print its plan (design, model, estimated time); writes nothing.
    Plan(plan::PlanArgs),
    /// Fit, score and rank again from the samples of a results directory.
    Analyze(analyze::AnalyzeArgs),
    /// Compare surrogate orders of one or more results directories (the paper's Table 4).
    Compare(compare::CompareArgs),
    /// Export the ranked design variables of a results directory.
    Export(export::ExportArgs),
}

/// Run one command.
pub fn dispatch(cli: Cli) -> CliResult {
    match cli.command {
        Command::Frame(a) => frame::run(a),
        Command::Ik(a) => ik::run(a),
        Command::Freq(a) => freq::run(a),
        Command::Map(a) => map::run(a),
        Command::Bench(a) => bench::run(a),
        Command::SensitivityPreview(a) => preview::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Table2(a) => table2::run(a),
        Command::Run(a) => run::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Export(a) => export::run(a),
    }
}

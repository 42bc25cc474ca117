//! What can go wrong with a study and its results directory, as typed values: each variant says
//! what went wrong and names the path or field. The library does not say which command-line
//! flag would help, nor which exit code applies: the binary phrases that from the variant.

use std::path::PathBuf;

use super::config::ConfigError;

/// Where an interrupted run stopped, so that the caller can say how to continue it.
#[derive(Debug, Clone, PartialEq)]
pub struct ResumePoint {
    /// The study file.
    pub study: PathBuf,
    /// The results directory.
    pub out: PathBuf,
    /// Shard (K, N), None unsharded.
    pub shard: Option<(usize, usize)>,
}

/// Errors of the study pipeline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StudyError {
    /// The study file is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The design cannot be drawn (the study file's parameters).
    #[error("{}: {message}", study.display())]
    Design {
        /// The study file.
        study: PathBuf,
        /// What the design space says.
        message: String,
    },
    /// The model cannot be built from the study.
    #[error("{}: [model] {message}", study.display())]
    Model {
        /// The study file.
        study: PathBuf,
        /// What the model says.
        message: String,
    },
    /// Shard K of N with K outside 0..N.
    #[error("shard {k}/{n}: K must be in 0..N")]
    BadShard {
        /// K.
        k: usize,
        /// N.
        n: usize,
    },
    /// The results path exists and is not a directory.
    #[error("{}: exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// A new run into a results directory that already holds results.
    #[error("{}: results directory exists and is not empty", .0.display())]
    DirectoryNotEmpty(PathBuf),
    /// Another process is writing the directory (or parts of it): its lock is held.
    #[error("{}: in use by {}", dir.display(), in_use_text(holder, parts))]
    InUse {
        /// The results directory.
        dir: PathBuf,
        /// Who holds the directory lock, as it wrote it (when no shard holds it).
        holder: String,
        /// The shards (K, N) whose part locks are held, with their holders.
        parts: Vec<((usize, usize), String)>,
    },
    /// A non-empty directory that is not a results directory (it is never cleared).
    #[error("{}: not empty and not a paquad results directory", .0.display())]
    ForeignDirectory(PathBuf),
    /// Resuming into a non-empty directory without a manifest.
    #[error("{}: not empty and has no manifest.json: not a results directory of this study; not resuming", .0.display())]
    NoManifest(PathBuf),
    /// The directory was made by another study file or seed.
    #[error(
        "{}: made by another study file or seed (manifest {} seed {found_seed}, this study {} seed {seed}); not resuming",
        dir.display(), short(found_sha), short(sha)
    )]
    OtherStudy {
        /// The results directory.
        dir: PathBuf,
        /// Study hash in its manifest.
        found_sha: String,
        /// Seed in its manifest.
        found_seed: u64,
        /// This study's hash.
        sha: String,
        /// This study's seed.
        seed: u64,
    },
    /// A file the model reads (a mechanism file, ...) changed since the directory was made.
    #[error(
        "{}: made with another {path} ([model] {field}: sha256 {} in manifest.json, {} now); not resuming",
        dir.display(), short(found_sha), short(sha)
    )]
    ModelInputChanged {
        /// The results directory.
        dir: PathBuf,
        /// The `[model]` field naming the file.
        field: String,
        /// The file as the study names it.
        path: String,
        /// Its hash in the manifest (empty: not recorded).
        found_sha: String,
        /// Its hash now (empty: no longer an input).
        sha: String,
    },
    /// A shard's records file already exists (neither resumed nor redone).
    #[error("{}: shard {k}/{n} exists", path.display())]
    ShardExists {
        /// The shard's records file.
        path: PathBuf,
        /// K.
        k: usize,
        /// N.
        n: usize,
    },
    /// The results directory's files disagree with each other or with the study (another
    /// study file, seed or sharding, a record outside the design, a missing part, ...).
    #[error("{}: {reason}", path.display())]
    Inconsistent {
        /// The file or directory at fault.
        path: PathBuf,
        /// What does not match.
        reason: String,
    },
    /// A file of the results directory that should be there cannot be read or parsed.
    #[error("{}: {reason}", path.display())]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The directory has no `analysis.json` yet.
    #[error("{}: no analysis in this directory ({reason})", path.display())]
    NoAnalysis {
        /// The missing file.
        path: PathBuf,
        /// The I/O error.
        reason: String,
    },
    /// Samples are missing: the run (or a shard) is not finished.
    #[error(
        "{}: {missing} of {total} samples are missing (first: {first}{})",
        dir.display(),
        part.map(|(k, n)| format!(", of part-{k}-of-{n}")).unwrap_or_default()
    )]
    Incomplete {
        /// The results directory.
        dir: PathBuf,
        /// Missing samples.
        missing: usize,
        /// Design points.
        total: usize,
        /// First missing index.
        first: usize,
        /// The part it belongs to, for a sharded directory.
        part: Option<(usize, usize)>,
    },
    /// An analysis override (another study file) asks for what the records cannot give.
    #[error("{}: {reason}", study.display())]
    Override {
        /// The overriding study file.
        study: PathBuf,
        /// What it asks that cannot be done.
        reason: String,
    },
    /// The analysis could not be made (for example an order with no design sets).
    #[error("{0}")]
    Analysis(String),
    /// Stopped by the caller's flag after `done` new samples.
    #[error("interrupted after {done} new samples")]
    Interrupted {
        /// Samples evaluated by this invocation.
        done: usize,
        /// How to continue.
        resume: ResumePoint,
    },
    /// The evaluation itself failed (a thread pool, a records write).
    #[error("{0}")]
    Evaluation(String),
    /// Every sample failed.
    #[error("all {n} samples failed (first error: {first_error}); the results in {} hold the failures only", dir.display())]
    AllFailed {
        /// Samples.
        n: usize,
        /// The first message.
        first_error: String,
        /// The results directory.
        dir: PathBuf,
    },
    /// Writing a table, the report or a plot failed (its message names the file).
    #[error("{0}")]
    Output(String),
    /// Reading or writing the results failed (I/O, a full disk, serialization).
    #[error("{}: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        reason: String,
    },
    /// Creating the results directory failed.
    #[error("{}: cannot create the results directory: {reason}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The error.
        reason: String,
    },
}

fn in_use_text(holder: &str, parts: &[((usize, usize), String)]) -> String {
    if parts.is_empty() {
        return holder.to_string();
    }
    let list: Vec<String> = parts.iter().map(|((k, n), who)| format!("part-{k}-of-{n} ({who})")).collect();
    format!("the running shard{} {}", if parts.len() > 1 { "s" } else { "" }, list.join(", "))
}

fn short(sha: &str) -> &str {
    &sha[..12.min(sha.len())]
}

impl StudyError {
    /// True when the error is in what the caller gave (a study file, a directory, an option), not
    /// a numerical, internal or I/O failure.
    pub fn is_input(&self) -> bool {
        !matches!(
            self,
            StudyError::Interrupted { .. }
                | StudyError::Evaluation(_)
                | StudyError::AllFailed { .. }
                | StudyError::Output(_)
                | StudyError::Io { .. }
        )
    }
}

/// An I/O failure on `path`.
pub(crate) fn io_err(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> StudyError {
    StudyError::Io { path: path.into(), reason: e.to_string() }
}

/// An inconsistency of the file or directory `path`.
pub(crate) fn inconsistent(path: impl Into<PathBuf>, reason: impl Into<String>) -> StudyError {
    StudyError::Inconsistent { path: path.into(), reason: reason.into() }
}

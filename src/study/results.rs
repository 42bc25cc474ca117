//! The results directory of a study: run (evaluate what is missing, streaming records), collect
//! the records back in design order, analyze, and write every final file atomically.
//!
//! Layout of `DIR` (default `results/<study name>/`):
//!
//! * `study.toml`: a copy of the study file; `manifest.json`: hashes, seed, version, counts,
//!   failed samples, timings, threads (the only file with timings);
//! * `records/part-K-of-N.jsonl`: the append-only records of shard K of N (0 of 1 unsharded);
//! * `samples.parquet`, `samples.csv`, `coefficients.csv`, `accuracy.csv`, `sensitivity.csv`,
//!   `design_variables.csv`, `analysis.json`, `report.md`, `plots/*.svg`, and `report.html`
//!   (written last: it embeds the manifest).
//!
//! Every table lists rows in design order and depends only on the study file and the records,
//! so it is bit-identical for any thread count.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::doe::Criterion;
use crate::io::progress::Progress;
use crate::io::tables::{atomic_write_bytes, Table};
use crate::models::{BuildContext, Model, ModelInput, INPUTS_DIR};

use super::analysis::{analyze, Analysis, AnalysisDetail};
use super::config::StudyConfig;
use super::design::StudyDesign;
use super::evaluate::{evaluate, EvaluateError};
use super::lock::{lock_dir, lock_part, DIR_LOCK};
use super::records::{self, part_path, Record, RecordTable, RecordsWriter, Status};
pub use super::store::Spill;

use super::error::{inconsistent, io_err};
pub use super::error::{ResumePoint, StudyError};

/// Options of `paquad run`.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Results directory.
    pub out: PathBuf,
    /// Evaluation threads.
    pub threads: usize,
    /// Overwrite an existing results directory.
    pub force: bool,
    /// Continue from the records.
    pub resume: bool,
    /// Shard K of N (0 of 1 unsharded).
    pub shard: (usize, usize),
    /// Arrays of the study (design points, responses) above this size wait in scratch files
    /// ([`Spill`]; the results do not depend on it).
    pub spill: Spill,
}

/// Counts of one set in the manifest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SetManifest {
    /// Name.
    pub name: String,
    /// Order.
    pub order: u8,
    /// Points.
    pub size: usize,
    /// Seed of its design.
    pub seed: u64,
    /// Evaluated ok.
    pub ok: usize,
    /// Failed.
    pub failed: usize,
    /// Sampler criterion.
    pub criterion: Option<Criterion>,
}

/// One failed sample in the manifest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FailedSample {
    /// Global index.
    pub index: usize,
    /// Set.
    pub set: String,
    /// Error message.
    pub error: String,
}

/// Timings per stage, s.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Timings {
    /// Drawing the design.
    pub design: f64,
    /// Evaluating the model (this invocation).
    pub evaluation: f64,
    /// Fits, accuracy, selection.
    pub fitting: f64,
    /// Reliability, sensitivity, Monte Carlo.
    pub sensitivity: f64,
    /// Writing tables, report and plots.
    pub writing: f64,
    /// Total of this invocation.
    pub total: f64,
}

/// `manifest.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// paquad version.
    pub paquad_version: String,
    /// Study name.
    pub study: String,
    /// The study file as given.
    pub study_file: String,
    /// SHA-256 of the study file's text.
    pub study_sha256: String,
    /// SHA-256 of the study file's parsed content ([`canonical_study`]: comments, blank lines,
    /// key order and formatting do not count); what `--resume` compares.
    #[serde(default)]
    pub study_canonical_sha256: String,
    /// The files the model reads besides the study file (a mechanism file, ...), with their
    /// SHA-256; copies are kept in `inputs/`.
    #[serde(default)]
    pub model_inputs: Vec<ModelInput>,
    /// Master seed.
    pub seed: u64,
    /// Evaluation threads of the last run.
    pub threads: usize,
    /// Shards (N; 1 unsharded).
    pub shards: usize,
    /// This shard (K) of a shard manifest; 0 for the directory's manifest.
    #[serde(default)]
    pub shard: usize,
    /// Parameters (design order).
    pub parameters: Vec<String>,
    /// Responses.
    pub responses: Vec<String>,
    /// Sets.
    pub sets: Vec<SetManifest>,
    /// Total points.
    pub n_points: usize,
    /// Evaluated ok.
    pub n_ok: usize,
    /// Failed.
    pub n_failed: usize,
    /// Not evaluated yet.
    pub n_missing: usize,
    /// Failed samples with their messages (the first 1000).
    pub failed_samples: Vec<FailedSample>,
    /// Records lines dropped when read (torn or corrupt).
    pub dropped_records: usize,
    /// Timings of the last invocation.
    pub timings: Timings,
    /// True once the analysis files are written.
    pub complete: bool,
}

/// SHA-256 (hex) of a text.
pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// The parsed content of a study file's text in a canonical form: the TOML value tree with every
/// table's keys sorted, one `path = value` line per leaf (strings and floats printed so that
/// they read back the same), so that two texts that differ only in comments, blank lines,
/// key order, quoting or layout give the same string. A text that does not parse gives itself.
pub fn canonical_study(text: &str) -> String {
    fn walk(prefix: &str, v: &toml::Value, out: &mut String) {
        match v {
            toml::Value::Table(t) => {
                let mut entries: Vec<(&String, &toml::Value)> = t.iter().collect();
                entries.sort_by(|a, b| a.0.cmp(b.0));
                for (k, x) in entries {
                    walk(&format!("{prefix}.{k:?}"), x, out);
                }
                if t.is_empty() {
                    out.push_str(&format!("{prefix} = {{}}\n"));
                }
            }
            toml::Value::Array(a) => {
                out.push_str(&format!("{prefix} = array of {}\n", a.len()));
                for (i, x) in a.iter().enumerate() {
                    walk(&format!("{prefix}[{i}]"), x, out);
                }
            }
            toml::Value::String(x) => out.push_str(&format!("{prefix} = string {x:?}\n")),
            toml::Value::Integer(x) => out.push_str(&format!("{prefix} = integer {x}\n")),
            toml::Value::Float(x) => out.push_str(&format!("{prefix} = float {x:?}\n")),
            toml::Value::Boolean(x) => out.push_str(&format!("{prefix} = boolean {x}\n")),
            toml::Value::Datetime(x) => out.push_str(&format!("{prefix} = datetime {x}\n")),
        }
    }
    match text.parse::<toml::Table>() {
        Ok(t) => {
            let mut out = String::new();
            walk("", &toml::Value::Table(t), &mut out);
            out
        }
        Err(_) => text.to_string(),
    }
}

/// True when a manifest was made from this study text, or from one whose parsed content is the
/// same (a comment or layout change): what `--resume` and shards accept.
fn same_study(m: &Manifest, text: &str) -> bool {
    m.study_sha256 == sha256_hex(text)
        || (!m.study_canonical_sha256.is_empty() && m.study_canonical_sha256 == sha256_hex(&canonical_study(text)))
}

/// The model of a study, built by its kind from the varied parameters.
pub fn build_model(cfg: &StudyConfig, ctx: &BuildContext) -> Result<Box<dyn Model>, StudyError> {
    cfg.model.build(&cfg.nominal_parameters(), ctx).map_err(|e| StudyError::Model {
        study: cfg.path.clone(),
        message: match e {
            crate::models::ModelConfigError::Toml(e) => e.message().to_string(),
            crate::models::ModelConfigError::Field { key, message, .. } => format!("{key}: {message}"),
        },
    })
}

/// Refuse a directory whose manifest records other model inputs than the study's now.
fn check_inputs(dir: &Path, found: &[ModelInput], now: &[ModelInput]) -> Result<(), StudyError> {
    let key = |i: &ModelInput| (i.field.clone(), i.path.clone());
    for n in now {
        let f = found.iter().find(|f| key(f) == key(n));
        if f.map(|f| &f.sha256) != Some(&n.sha256) {
            return Err(StudyError::ModelInputChanged {
                dir: dir.to_path_buf(),
                field: n.field.clone(),
                path: n.path.clone(),
                found_sha: f.map(|f| f.sha256.clone()).unwrap_or_default(),
                sha: n.sha256.clone(),
            });
        }
    }
    if let Some(f) = found.iter().find(|f| !now.iter().any(|n| key(n) == key(f))) {
        return Err(StudyError::ModelInputChanged {
            dir: dir.to_path_buf(),
            field: f.field.clone(),
            path: f.path.clone(),
            found_sha: f.sha256.clone(),
            sha: String::new(),
        });
    }
    Ok(())
}

/// Copy the model's input files into `DIR/inputs/` (where a study loaded from `DIR/study.toml`
/// finds them).
fn copy_inputs(dir: &Path, inputs: &[ModelInput]) -> Result<(), StudyError> {
    for i in inputs {
        let name = Path::new(&i.path).file_name().map(|n| n.to_os_string()).unwrap_or_default();
        let dest = dir.join(INPUTS_DIR).join(name);
        if Path::new(&i.resolved) == dest {
            continue;
        }
        let bytes = std::fs::read(&i.resolved).map_err(|e| io_fail(Path::new(&i.resolved), e))?;
        std::fs::create_dir_all(dir.join(INPUTS_DIR)).map_err(|e| io_fail(&dir.join(INPUTS_DIR), e))?;
        atomic_write_bytes(&dest, &bytes).map_err(|e| io_err(&dest, e))?;
    }
    Ok(())
}

fn io_fail(path: &Path, e: impl std::fmt::Display) -> StudyError {
    io_err(path, e)
}

/// Read `manifest.json` of a results directory.
pub fn read_manifest(dir: &Path) -> Result<Manifest, StudyError> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| StudyError::Unreadable { path: p.clone(), reason: format!("not a results directory ({e})") })?;
    serde_json::from_str(&text)
        .map_err(|e| StudyError::Unreadable { path: p.clone(), reason: format!("invalid manifest: {e}") })
}

fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), StudyError> {
    let p = dir.join("manifest.json");
    let mut text = serde_json::to_string_pretty(m).map_err(|e| io_fail(&p, e))?;
    text.push('\n');
    atomic_write_bytes(&p, text.as_bytes()).map_err(|e| io_err(&p, e))
}

/// All records of a results directory (every `records/part-*.jsonl`), one per design point in
/// design order (`None`: not evaluated), and the number of lines dropped.
pub(crate) fn collect_records(
    dir: &Path,
    design: &StudyDesign,
    n_responses: usize,
) -> Result<(RecordTable, usize), StudyError> {
    let files: Vec<PathBuf> = list_records(dir, "part-", ".jsonl").into_iter().map(|(p, _, _)| p).collect();
    read_records(&files, design, n_responses)
}

/// Files `records/{prefix}K-of-N{suffix}` of a results directory, sorted, with (K, N).
pub(crate) fn list_records(dir: &Path, prefix: &str, suffix: &str) -> Vec<(PathBuf, usize, usize)> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir.join("records")) {
        for e in rd.flatten() {
            let p = e.path();
            let name = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            if let Some(kn) = name.strip_prefix(prefix).and_then(|r| r.strip_suffix(suffix)) {
                if let Some((k, n)) = kn.split_once("-of-") {
                    if let (Ok(k), Ok(n)) = (k.parse::<usize>(), n.parse::<usize>()) {
                        out.push((p, k, n));
                    }
                }
            }
        }
    }
    out.sort();
    out
}

/// The records of these files, one slot per design point (first valid record wins), and the
/// number of dropped lines. Each record's `x` and set are checked against the design point and
/// then dropped: the design holds them ([`RecordTable`] keeps the status and the responses).
pub(crate) fn read_records(
    files: &[PathBuf],
    design: &StudyDesign,
    n_responses: usize,
) -> Result<(RecordTable, usize), StudyError> {
    let mut out = RecordTable::with_spill(design.len(), n_responses, design.spill);
    let mut dropped = 0;
    // The design points the records are checked against, a block at a time: records arrive in
    // about design order from as many regions of the design as threads evaluated it, so a few
    // blocks are kept (least recently used replaced) and a spilled design is read a block per
    // call, not a point.
    const CHECK_BLOCK: usize = 256;
    const CHECK_BLOCKS: usize = 64;
    let dim = design.space.dim();
    let mut blocks = super::store::BlockCache::new(CHECK_BLOCK, dim, CHECK_BLOCKS);
    for f in files {
        // A record that does not fit the design stops the reading (carried out as an I/O error
        // of kind Other holding the message, told apart from a real one by `bad`).
        let mut bad: Option<StudyError> = None;
        let mut each = |r: Record| -> std::io::Result<()> {
            let fail = |msg: String, bad: &mut Option<StudyError>| {
                *bad = Some(inconsistent(f, msg));
                Err(std::io::Error::other("inconsistent record"))
            };
            let Some(set) = design.set_of(r.index) else {
                return fail(format!("record {} is outside the design of this study", r.index), &mut bad);
            };
            let (x, _) = blocks.row_mut(r.index, design.len(), |start, values| design.read_points(start, values));
            let x = &*x;
            let same = set.spec.name == r.set
                && r.x.len() == x.len()
                && r.x.iter().zip(x).all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs().max(1e-300));
            if !same {
                return fail(
                    format!("record {} does not match the design of this study file and seed", r.index),
                    &mut bad,
                );
            }
            if r.status == Status::Ok && r.y.len() != n_responses {
                return fail(
                    format!("record {} has {} responses, the study has {n_responses}", r.index, r.y.len()),
                    &mut bad,
                );
            }
            out.insert(r);
            Ok(())
        };
        let rep = records::read_each(f, &mut each);
        if let Some(e) = bad {
            return Err(e);
        }
        let rep = rep.map_err(|e| io_fail(f, e))?;
        dropped += rep.corrupt_lines + rep.torn_tail as usize;
    }
    Ok((out, dropped))
}

fn manifest_for(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    threads: usize,
    shards: usize,
    dropped: usize,
    timings: Timings,
    complete: bool,
) -> Manifest {
    let mut sets = Vec::new();
    for s in &design.sets {
        let range = s.first_index..s.first_index + s.spec.size;
        sets.push(SetManifest {
            name: s.spec.name.clone(),
            order: s.spec.order,
            size: s.spec.size,
            seed: s.seed,
            ok: range.clone().filter(|&i| recs.is_ok(i)).count(),
            failed: range.filter(|&i| recs.is_failed(i)).count(),
            criterion: s.criterion.clone(),
        });
    }
    let failed_samples: Vec<FailedSample> = recs
        .failed()
        .take(1000)
        .map(|(i, e)| FailedSample {
            index: i,
            set: design.set_of(i).map(|s| s.spec.name.clone()).unwrap_or_default(),
            error: e.unwrap_or_default().to_string(),
        })
        .collect();
    let n_ok = sets.iter().map(|s| s.ok).sum();
    let n_failed = sets.iter().map(|s| s.failed).sum();
    Manifest {
        paquad_version: env!("CARGO_PKG_VERSION").to_string(),
        study: cfg.name.clone(),
        study_file: cfg.path.display().to_string(),
        study_sha256: sha256_hex(&cfg.text),
        study_canonical_sha256: sha256_hex(&canonical_study(&cfg.text)),
        model_inputs: cfg.model.inputs(),
        seed: cfg.seed,
        threads,
        shards,
        shard: 0,
        parameters: cfg.parameters.iter().map(|p| p.name.clone()).collect(),
        responses: cfg.responses.clone(),
        sets,
        n_points: design.len(),
        n_ok,
        n_failed,
        n_missing: recs.n_missing(),
        failed_samples,
        dropped_records: dropped,
        timings,
        complete,
    }
}

/// Files of ours a results directory may hold (what `--force` removes).
const OUTPUTS: &[&str] = &[
    "manifest.json",
    "study.toml",
    "samples.parquet",
    "samples.csv",
    "coefficients.csv",
    "accuracy.csv",
    "sensitivity.csv",
    "design_variables.csv",
    "sobol.csv",
    "analysis.json",
    "report.md",
    "report.html",
    "compare.csv",
    "tracking.csv",
    "series_reliability.csv",
    SETTINGS_FILE,
];

/// The analysis settings of `analyze` with another study file: that file's text, beside the
/// `study.toml` the samples were run with.
pub const SETTINGS_FILE: &str = "analysis-settings.toml";

/// The samples of part K of N (global index i belongs to part i mod N) that have no record yet,
/// and where their records go.
struct PartWork<'a> {
    design: &'a StudyDesign,
    model: &'a dyn Model,
    recs: &'a RecordTable,
    k: usize,
    n: usize,
    part: &'a Path,
}

impl PartWork<'_> {
    /// Evaluates the missing samples in parallel, appending their records to the part file;
    /// returns the evaluation time in seconds and the part file's sync to disk, which runs on
    /// beside what follows. An interruption names `resume`, the command that continues.
    fn evaluate(
        &self,
        label: &str,
        resume: &ResumePoint,
        threads: usize,
        progress: &dyn Progress,
        stop: &AtomicBool,
    ) -> Result<(f64, RecordsSync), StudyError> {
        let (k, n) = (self.k, self.n);
        let todo = |i: usize| i % n == k && !self.recs.has(i);
        let n_todo = (0..self.design.len()).filter(|&i| todo(i)).count();
        let mine = (0..self.design.len()).filter(|i| i % n == k).count();
        let writer = RecordsWriter::open(self.part).map_err(|e| io_fail(self.part, e))?;
        progress.start(label, mine as u64, (mine - n_todo) as u64);
        let res = evaluate(self.design, self.model, &todo, &writer, threads, progress, stop);
        progress.finish();
        drop(writer);
        match res {
            Ok(s) => Ok((s.seconds, RecordsSync::start(self.part))),
            Err(e) => {
                RecordsSync::start(self.part).wait();
                match e {
                    EvaluateError::Interrupted { done } => {
                        Err(StudyError::Interrupted { done, resume: resume.clone() })
                    }
                    e => Err(StudyError::Evaluation(e.to_string())),
                }
            }
        }
    }
}

/// The sync to disk of a records file just written, on a thread of its own (it waits on the
/// disk while the records are read back and analyzed); [`RecordsSync::wait`] comes before any
/// manifest is written, so that a manifest never counts records that are not on disk.
struct RecordsSync(Option<std::thread::JoinHandle<()>>);

impl RecordsSync {
    /// Start syncing the records file `part` (best effort, as its appends are: a failure to
    /// sync leaves the records as the OS holds them).
    fn start(part: &Path) -> Self {
        let sync = |p: &Path| {
            let _ = std::fs::File::open(p).and_then(|f| f.sync_all());
        };
        let p = part.to_path_buf();
        match std::thread::Builder::new().name("paquad-records-sync".into()).spawn(move || sync(&p)) {
            Ok(h) => RecordsSync(Some(h)),
            Err(_) => {
                sync(part);
                RecordsSync(None)
            }
        }
    }

    fn wait(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }

    fn none() -> Self {
        RecordsSync(None)
    }
}

impl Drop for RecordsSync {
    fn drop(&mut self) {
        self.wait();
    }
}

/// True when `dir` holds nothing but temporary files of an interrupted atomic write and the
/// directory lock.
fn is_empty_dir(dir: &Path) -> bool {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd.flatten().all(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            (n.starts_with('.') && n.contains(".tmp-")) || n == DIR_LOCK
        }),
        Err(_) => true,
    }
}

fn clear_outputs(dir: &Path) -> Result<(), StudyError> {
    for f in OUTPUTS {
        let p = dir.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| io_fail(&p, e))?;
        }
    }
    for sub in ["records", "plots", INPUTS_DIR] {
        let p = dir.join(sub);
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(|e| io_fail(&p, e))?;
        }
    }
    Ok(())
}

/// `paquad run`: evaluate what is missing of the study into `opts.out`, then analyze.
pub fn run(
    cfg: &StudyConfig,
    opts: &RunOptions,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<Manifest, StudyError> {
    let t_all = Instant::now();
    let dir = &opts.out;
    let (k, n) = opts.shard;
    if n == 0 || k >= n {
        return Err(StudyError::BadShard { k, n });
    }
    if dir.exists() && !dir.is_dir() {
        return Err(StudyError::NotADirectory(dir.clone()));
    }
    if n > 1 {
        return run_shard(cfg, opts, progress, stop);
    }
    // Everything that can reject the input comes before the directory is touched (so that a bad
    // study never clears an existing directory, even with --force).
    let t = Instant::now();
    let design = StudyDesign::build_with(cfg, opts.spill)
        .map_err(|e| StudyError::Design { study: cfg.path.clone(), message: e.to_string() })?;
    let design_seconds = t.elapsed().as_secs_f64();
    let model = build_model(cfg, &BuildContext { results_dir: Some(dir.clone()) })?;
    // One writer per directory: the lock comes before anything in it is read or written, and
    // is held to the end (a second run, a --force, an analyze on the same directory are refused).
    std::fs::create_dir_all(dir).map_err(|e| StudyError::CreateDir { path: dir.clone(), reason: e.to_string() })?;
    let mut lock = lock_dir(dir)?;
    let exists_nonempty = !is_empty_dir(dir);
    // On --resume with a study file edited in comments or layout only: the manifest is
    // rewritten with the new text's hash at once (study.toml is replaced below).
    let mut edited = false;
    if exists_nonempty {
        if opts.resume {
            match read_manifest(dir) {
                Ok(m) => {
                    edited = m.study_sha256 != sha256_hex(&cfg.text);
                    if !same_study(&m, &cfg.text) || m.seed != cfg.seed {
                        return Err(StudyError::OtherStudy {
                            dir: dir.clone(),
                            found_sha: m.study_sha256,
                            found_seed: m.seed,
                            sha: sha256_hex(&cfg.text),
                            seed: cfg.seed,
                        });
                    }
                    check_inputs(dir, &m.model_inputs, &cfg.model.inputs())?;
                }
                Err(_) => return Err(StudyError::NoManifest(dir.clone())),
            }
        } else if opts.force {
            if !dir.join("manifest.json").exists() && !dir.join("records").exists() {
                return Err(StudyError::ForeignDirectory(dir.clone()));
            }
            clear_outputs(dir)?;
        } else {
            return Err(StudyError::DirectoryNotEmpty(dir.clone()));
        }
    }
    lock.stamp()?;

    let mut timings = Timings { design: design_seconds, ..Default::default() };

    // The study copy and a first manifest before any sample, so that even a run killed at
    // once can be resumed (and refused for another study).
    // The manifest comes first: a directory holding anything holds a manifest.
    let (recs, dropped) = collect_records(dir, &design, cfg.responses.len())?;
    if edited || !dir.join("manifest.json").exists() {
        write_manifest(dir, &manifest_for(cfg, &design, &recs, opts.threads, n, dropped, timings.clone(), false))?;
    }
    let study_copy = dir.join("study.toml");
    atomic_write_bytes(&study_copy, cfg.text.as_bytes()).map_err(|e| io_err(&study_copy, e))?;
    copy_inputs(dir, &cfg.model.inputs())?;

    // Evaluate what is missing of this shard (global index i belongs to shard i mod N).
    let resume = ResumePoint { study: cfg.path.clone(), out: dir.clone(), shard: None };
    let part = part_path(dir, k, n);
    let todo = PartWork { design: &design, model: model.as_ref(), recs: &recs, k, n, part: &part };
    let (seconds, synced) = todo.evaluate("evaluating", &resume, opts.threads, progress, stop)?;
    timings.evaluation = seconds;
    // The records are read again, whole, below: this first reading goes before.
    drop(recs);

    // Reading the records back, the analysis and the outputs run in a pool of the run's threads.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.max(1))
        .build()
        .map_err(|e| StudyError::Evaluation(format!("cannot start {} threads: {e}", opts.threads)))?;
    pool.install(|| after_evaluation(cfg, &design, dir, opts.threads, n, timings, t_all, synced))
}

/// The end of [`run`] once this invocation's samples are recorded: analyze and write when every
/// sample has a record.
#[allow(clippy::too_many_arguments)]
fn after_evaluation(
    cfg: &StudyConfig,
    design: &StudyDesign,
    dir: &Path,
    threads: usize,
    n: usize,
    timings: Timings,
    t_all: Instant,
    mut synced: RecordsSync,
) -> Result<Manifest, StudyError> {
    let (recs, dropped) = collect_records(dir, design, cfg.responses.len())?;
    if recs.n_missing() > 0 {
        // A shard: the others are not done (analyze combines them).
        synced.wait();
        let mut m = manifest_for(cfg, design, &recs, threads, n, dropped, timings.clone(), false);
        m.timings.total = t_all.elapsed().as_secs_f64();
        write_manifest(dir, &m)?;
        return Ok(m);
    }
    let m = finish(cfg, design, &recs, dir, threads, n, dropped, timings, t_all, None, synced)?;
    if m.n_ok == 0 && m.n_points > 0 {
        return Err(StudyError::AllFailed {
            n: m.n_points,
            first_error: m.failed_samples.first().map(|f| f.error.clone()).unwrap_or_else(|| "?".into()),
            dir: dir.to_path_buf(),
        });
    }
    Ok(m)
}

/// Analyze and write every final file, then the manifest.
#[allow(clippy::too_many_arguments)]
fn finish(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    dir: &Path,
    threads: usize,
    shards: usize,
    dropped: usize,
    mut timings: Timings,
    t_all: Instant,
    settings: Option<&StudyConfig>,
    mut synced: RecordsSync,
) -> Result<Manifest, StudyError> {
    // The directory says which settings its analysis files follow: another study file's
    // (`analyze --study`), copied beside study.toml, or study.toml's (a stale copy goes).
    let copy = dir.join(SETTINGS_FILE);
    match settings {
        Some(o) => atomic_write_bytes(&copy, o.text.as_bytes()).map_err(|e| io_err(&copy, e))?,
        None if copy.exists() => std::fs::remove_file(&copy).map_err(|e| io_err(&copy, e))?,
        None => {}
    }
    let (mut analysis, detail) = analyze(cfg, design, recs).map_err(StudyError::Analysis)?;
    analysis.settings_from = settings.map(|o| o.path.display().to_string());
    timings.fitting = detail.fit_seconds;
    timings.sensitivity = detail.sensitivity_seconds;
    let t = Instant::now();
    // The files' syncs overlap each other and the writing (`io::tables::SyncScope`); every
    // output is on disk before the manifest says the directory is complete.
    let syncs = crate::io::tables::defer_syncs(dir);
    write_outputs(cfg, design, recs, &analysis, &detail, dir)?;
    syncs.settle().map_err(tw)?;
    synced.wait();
    timings.writing = t.elapsed().as_secs_f64();
    timings.total = t_all.elapsed().as_secs_f64();
    let m = manifest_for(cfg, design, recs, threads, shards, dropped, timings, true);
    write_manifest(dir, &m)?;
    // The page embeds the manifest (read back from its file), so it comes last.
    super::report::write_html(dir, &m).map_err(StudyError::Output)?;
    Ok(m)
}

/// `paquad analyze`: fit, score and rank again from the records of `dir`. `override_cfg`
/// replaces the surrogate, reliability and export settings (not the design). With `out` (not
/// `dir`), the analysis files, `study.toml`, `inputs/` and `manifest.json` go there and `dir` is
/// only read (its lock taken shared). Arrays above `spill` wait in scratch files ([`Spill`]; the
/// results do not depend on it).
pub fn reanalyze(
    dir: &Path,
    override_cfg: Option<&StudyConfig>,
    out: Option<&Path>,
    spill: Spill,
) -> Result<Manifest, StudyError> {
    let t_all = Instant::now();
    let out = out.filter(|o| !same_dir(o, dir));
    // Refused while a run or a shard writes the directory (naming the shards in use).
    let mut lock = match (dir.is_dir(), out) {
        (false, _) => None,
        (true, None) => Some(lock_dir(dir)?),
        (true, Some(_)) => Some(super::lock::lock_dir_shared(dir)?),
    };
    let target = out.unwrap_or(dir);
    let mut out_lock = match out {
        Some(o) => Some(prepare_out(dir, o)?),
        None => None,
    };
    let sharded = combine_shards(dir, target)?;
    let study_path = target.join("study.toml");
    let (threads, shards) = match sharded {
        Some(n) => (0, n),
        None => {
            let manifest = read_manifest(dir)?;
            let src = dir.join("study.toml");
            let text = std::fs::read_to_string(&src)
                .map_err(|e| StudyError::Unreadable { path: src.clone(), reason: e.to_string() })?;
            if sha256_hex(&text) != manifest.study_sha256 {
                return Err(inconsistent(&src, "does not match the hash in manifest.json"));
            }
            if out.is_some() {
                atomic_write_bytes(&study_path, text.as_bytes()).map_err(|e| io_err(&study_path, e))?;
            }
            (manifest.threads, manifest.shards)
        }
    };
    if let Some(o) = out {
        copy_dir_files(&dir.join(INPUTS_DIR), &o.join(INPUTS_DIR))?;
    }
    let mut cfg = StudyConfig::load(&study_path)?;
    let design = StudyDesign::build_with(&cfg, spill).map_err(|e| StudyError::Analysis(e.to_string()))?;
    if let Some(o) = override_cfg {
        for order in &o.surrogate.orders {
            if !cfg.surrogate.orders.contains(order) {
                return Err(StudyError::Override {
                    study: o.path.clone(),
                    reason: format!(
                        "[surrogate] orders: order {order} was not evaluated in {} (evaluated: {:?})",
                        dir.display(),
                        cfg.surrogate.orders
                    ),
                });
            }
        }
        if o.responses != cfg.responses || o.parameters != cfg.parameters {
            return Err(StudyError::Override {
                study: o.path.clone(),
                reason: format!(
                    "its model or parameters differ from the study in {}; it may change only [surrogate], [reliability] and [export]",
                    dir.display()
                ),
            });
        }
        cfg.surrogate = o.surrogate.clone();
        cfg.reliability = o.reliability.clone();
        cfg.export = o.export.clone();
    }
    let (recs, dropped) = collect_records(dir, &design, cfg.responses.len())?;
    if let Some(first) = recs.missing().next() {
        return Err(StudyError::Incomplete {
            dir: dir.to_path_buf(),
            missing: recs.n_missing(),
            total: recs.len(),
            first,
            part: sharded.map(|n| (first % n, n)),
        });
    }
    match (out_lock.as_mut(), lock.as_mut()) {
        (Some(l), _) | (None, Some(l)) => l.stamp()?,
        (None, None) => {}
    }
    let timings = Timings { evaluation: 0.0, ..Default::default() };
    finish(&cfg, &design, &recs, target, threads, shards, dropped, timings, t_all, override_cfg, RecordsSync::none())
}

/// Whether two paths name the same directory (both existing), or are equal.
fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Create and lock the output directory of an analysis written elsewhere. It must not be a
/// results directory with records of its own, nor another directory with files in it.
fn prepare_out(dir: &Path, out: &Path) -> Result<super::lock::DirLock, StudyError> {
    if out.exists() && !out.is_dir() {
        return Err(StudyError::NotADirectory(out.to_path_buf()));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| StudyError::CreateDir { path: out.to_path_buf(), reason: e.to_string() })?;
    let lock = lock_dir(out)?;
    if out.join("records").exists() {
        return Err(inconsistent(out, "holds records of its own: the analysis of another directory cannot go there"));
    }
    if !is_empty_dir(out) && !out.join("manifest.json").exists() {
        return Err(inconsistent(
            out,
            format!("is not empty and holds no analysis: not writing the analysis of {} there", dir.display()),
        ));
    }
    Ok(lock)
}

/// Copy the files of directory `from` (if any) into `to`.
fn copy_dir_files(from: &Path, to: &Path) -> Result<(), StudyError> {
    let Ok(rd) = std::fs::read_dir(from) else { return Ok(()) };
    std::fs::create_dir_all(to).map_err(|e| io_fail(to, e))?;
    for e in rd.flatten() {
        let p = e.path();
        if p.is_file() {
            let bytes = std::fs::read(&p).map_err(|e| io_fail(&p, e))?;
            let dest = to.join(e.file_name());
            atomic_write_bytes(&dest, &bytes).map_err(|e| io_err(&dest, e))?;
        }
    }
    Ok(())
}

fn shard_manifest_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join("records").join(format!("manifest-{k}-of-{n}.json"))
}

fn shard_study_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join("records").join(format!("study-{k}-of-{n}.toml"))
}

fn write_json(p: &Path, m: &Manifest) -> Result<(), StudyError> {
    let mut text = serde_json::to_string_pretty(m).map_err(|e| io_fail(p, e))?;
    text.push('\n');
    atomic_write_bytes(p, text.as_bytes()).map_err(|e| io_err(p, e))
}

/// Shard K of N (N > 1): evaluates the design points i with i mod N = K into
/// `records/part-K-of-N.jsonl`, with its own `records/manifest-K-of-N.json` and
/// `records/study-K-of-N.toml`: no two shards write the same file. `paquad analyze` combines
/// the parts and writes the directory's tables, `study.toml` and `manifest.json`.
fn run_shard(
    cfg: &StudyConfig,
    opts: &RunOptions,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<Manifest, StudyError> {
    let t_all = Instant::now();
    let dir = &opts.out;
    let (k, n) = opts.shard;
    std::fs::create_dir_all(dir.join("records"))
        .map_err(|e| StudyError::CreateDir { path: dir.clone(), reason: e.to_string() })?;
    // Shards of one study run side by side; the same shard twice, or a whole-directory writer
    // beside them, is refused.
    let _lock = lock_part(dir, k, n)?;
    // Everything already in the directory must come from this study, seed and sharding.
    if let Ok(m) = read_manifest(dir) {
        if !same_study(&m, &cfg.text) || m.seed != cfg.seed {
            return Err(inconsistent(dir, "made by another study file or seed; not adding a shard"));
        }
        check_inputs(dir, &m.model_inputs, &cfg.model.inputs())?;
    }
    for (p, _, pn) in list_records(dir, "manifest-", ".json") {
        let text = std::fs::read_to_string(&p).map_err(|e| io_fail(&p, e))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| StudyError::Unreadable { path: p.clone(), reason: format!("invalid shard manifest: {e}") })?;
        if !same_study(&m, &cfg.text) || m.seed != cfg.seed {
            return Err(inconsistent(&p, "a shard of another study file or seed"));
        }
        check_inputs(dir, &m.model_inputs, &cfg.model.inputs())?;
        if pn != n {
            return Err(inconsistent(&p, format!("a shard of another sharding (N = {pn}, not {n})")));
        }
    }
    for (p, _, pn) in list_records(dir, "part-", ".jsonl") {
        if pn != n {
            return Err(inconsistent(&p, format!("records of another sharding (N = {pn}, not {n})")));
        }
    }
    let own = part_path(dir, k, n);
    let own_manifest = shard_manifest_path(dir, k, n);
    let own_study = shard_study_path(dir, k, n);
    if own.exists() || own_manifest.exists() {
        if opts.force {
            for p in [&own, &own_manifest, &own_study] {
                if p.exists() {
                    std::fs::remove_file(p).map_err(|e| io_fail(p, e))?;
                }
            }
        } else if !opts.resume {
            return Err(StudyError::ShardExists { path: own, k, n });
        }
    }
    let t = Instant::now();
    let design = StudyDesign::build_with(cfg, opts.spill)
        .map_err(|e| StudyError::Design { study: cfg.path.clone(), message: e.to_string() })?;
    let mut timings = Timings { design: t.elapsed().as_secs_f64(), ..Default::default() };
    let model = build_model(cfg, &BuildContext { results_dir: Some(dir.clone()) })?;
    atomic_write_bytes(&own_study, cfg.text.as_bytes()).map_err(|e| io_err(&own_study, e))?;
    copy_inputs(dir, &cfg.model.inputs())?;
    let (recs, dropped) = read_records(std::slice::from_ref(&own), &design, cfg.responses.len())?;
    let shard_manifest = |recs: &RecordTable, dropped, timings: Timings| {
        let mut m = manifest_for(cfg, &design, recs, opts.threads, n, dropped, timings, false);
        m.shard = k;
        m.n_missing = (0..design.len()).filter(|&i| i % n == k && !recs.has(i)).count();
        m
    };
    write_json(&own_manifest, &shard_manifest(&recs, dropped, timings.clone()))?;
    let resume = ResumePoint { study: cfg.path.clone(), out: dir.clone(), shard: Some((k, n)) };
    let todo = PartWork { design: &design, model: model.as_ref(), recs: &recs, k, n, part: &own };
    let (seconds, mut synced) = todo.evaluate(&format!("shard {k}/{n}"), &resume, opts.threads, progress, stop)?;
    timings.evaluation = seconds;
    let (recs, dropped) = read_records(std::slice::from_ref(&own), &design, cfg.responses.len())?;
    synced.wait();
    timings.total = t_all.elapsed().as_secs_f64();
    let m = shard_manifest(&recs, dropped, timings);
    write_json(&own_manifest, &m)?;
    Ok(m)
}

/// For a sharded directory: check that the parts 0..N are all present, of one study file and
/// seed, and complete; write the directory's `study.toml` (into `target`). Returns N (None: not
/// sharded).
fn combine_shards(dir: &Path, target: &Path) -> Result<Option<usize>, StudyError> {
    let manifests = list_records(dir, "manifest-", ".json");
    if manifests.is_empty() {
        return Ok(None);
    }
    let ns: std::collections::BTreeSet<usize> = manifests.iter().map(|m| m.2).collect();
    if ns.len() > 1 {
        return Err(inconsistent(dir, format!("parts of different shardings (N = {ns:?})")));
    }
    let n = *ns.iter().next().expect("non-empty");
    let have: Vec<usize> = manifests.iter().map(|m| m.1).collect();
    let missing: Vec<String> = (0..n).filter(|k| !have.contains(k)).map(|k| format!("part-{k}-of-{n}")).collect();
    if !missing.is_empty() {
        return Err(inconsistent(dir, format!("missing parts: {}", missing.join(", "))));
    }
    let extra: Vec<String> = have.iter().filter(|&&k| k >= n).map(|k| format!("part-{k}-of-{n}")).collect();
    if !extra.is_empty() {
        return Err(inconsistent(dir, format!("parts outside 0..{n}: {}", extra.join(", "))));
    }
    let mut first: Option<Manifest> = None;
    for (p, k, _) in &manifests {
        let text = std::fs::read_to_string(p).map_err(|e| io_fail(p, e))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| StudyError::Unreadable { path: p.clone(), reason: format!("invalid shard manifest: {e}") })?;
        match &first {
            None => first = Some(m.clone()),
            Some(f) => {
                // The same study: the same text, or the same parsed content (a shard resumed
                // after a comment was edited).
                let same = f.study_sha256 == m.study_sha256
                    || (!m.study_canonical_sha256.is_empty() && f.study_canonical_sha256 == m.study_canonical_sha256);
                if !same || m.seed != f.seed {
                    return Err(inconsistent(p, format!("part {k} of another study file or seed")));
                }
            }
        }
        let st = shard_study_path(dir, *k, n);
        let text = std::fs::read_to_string(&st)
            .map_err(|e| StudyError::Unreadable { path: st.clone(), reason: e.to_string() })?;
        if sha256_hex(&text) != m.study_sha256 {
            return Err(inconsistent(&st, "does not match its shard manifest"));
        }
        if *k == 0 {
            let copy = target.join("study.toml");
            atomic_write_bytes(&copy, text.as_bytes()).map_err(|e| io_err(&copy, e))?;
        }
    }
    Ok(Some(n))
}

/// Read `analysis.json` of a results directory.
pub fn read_analysis(dir: &Path) -> Result<Analysis, StudyError> {
    let p = dir.join("analysis.json");
    let text =
        std::fs::read_to_string(&p).map_err(|e| StudyError::NoAnalysis { path: p.clone(), reason: e.to_string() })?;
    serde_json::from_str(&text)
        .map_err(|e| StudyError::Unreadable { path: p.clone(), reason: format!("invalid analysis: {e}") })
}

fn tw(e: crate::io::tables::TableError) -> StudyError {
    StudyError::Output(e.to_string())
}

/// Write the tables, the analysis, the report and the plots: the samples tables, the other
/// tables with the report, and the figures side by side (rayon, in the caller's pool); each
/// file's content does not depend on the order they are written in. Of several failures, the
/// first in that order is reported.
pub(crate) fn write_outputs(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    analysis: &Analysis,
    detail: &AnalysisDetail,
    dir: &Path,
) -> Result<(), StudyError> {
    let (samples, (tables, plots)) = rayon::join(
        || write_samples(cfg, design, recs, analysis, dir),
        || {
            rayon::join(
                || write_tables(cfg, design, recs, analysis, detail, dir),
                || {
                    super::report::write_plots(&dir.join("plots"), cfg, design, recs, analysis, detail)
                        .map_err(StudyError::Output)
                },
            )
        },
    );
    samples?;
    tables?;
    plots
}

/// Rows of the samples tables built and written at a time.
pub const SAMPLES_BATCH: usize = 16384;

/// `samples.parquet` and `samples.csv`, written side by side in batches of [`SAMPLES_BATCH`]
/// rows ([`crate::io::tables::write_batched`]): only one batch's columns are held at a time.
fn write_samples(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    analysis: &Analysis,
    dir: &Path,
) -> Result<(), StudyError> {
    let batch = |b: usize| {
        let rows = (b * SAMPLES_BATCH).min(recs.len())..((b + 1) * SAMPLES_BATCH).min(recs.len());
        let (dim, m, r0) = (design.space.dim(), recs.responses(), rows.start);
        let mut x = vec![0.0; rows.len() * dim];
        design.read_points(r0, &mut x);
        let mut y = vec![0.0; rows.len() * m];
        recs.read_block(r0, &mut y);
        let mut t = Table::new("samples")
            .u64("index", rows.clone().map(|i| i as u64).collect())
            .str("set", rows.clone().map(|i| design.set_of(i).expect("in design").spec.name.clone()).collect());
        for (j, p) in cfg.parameters.iter().enumerate() {
            t = t.f64(&p.name, (0..rows.len()).map(|r| x[r * dim + j]).collect());
        }
        for (k, name) in cfg.responses.iter().enumerate() {
            t = t.opt_f64(name, rows.clone().map(|i| recs.is_ok(i).then(|| y[(i - r0) * m + k])).collect());
        }
        t = super::tracking::with_mac_columns(t, analysis, recs, rows.clone());
        t.str(
            "status",
            rows.clone().map(|i| if recs.is_ok(i) { "ok".to_string() } else { "failed".to_string() }).collect(),
        )
        .opt_str("error", rows.map(|i| recs.error(i).map(str::to_string)).collect())
    };
    let n_batches = recs.len().div_ceil(SAMPLES_BATCH);
    crate::io::tables::write_batched(&dir.join("samples.parquet"), &dir.join("samples.csv"), n_batches, batch)
        .map_err(tw)
}

/// The coefficient, accuracy, sensitivity, Sobol' and tracking tables, `analysis.json`,
/// `report.md` and `compare.csv`.
fn write_tables(
    cfg: &StudyConfig,
    design: &StudyDesign,
    recs: &RecordTable,
    analysis: &Analysis,
    detail: &AnalysisDetail,
    dir: &Path,
) -> Result<(), StudyError> {
    // coefficients
    let names: Vec<&str> = cfg.parameters.iter().map(|p| p.name.as_str()).collect();
    let (mut cr, mut co, mut ct, mut cc) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (f, s) in analysis.fits.iter().zip(&detail.surfaces) {
        if let Some(s) = s {
            for (term, c) in s.basis.term_names(&names).into_iter().zip(&s.coefficients) {
                cr.push(f.response.clone());
                co.push(f.order as u64);
                ct.push(term);
                cc.push(*c);
            }
        }
    }
    Table::new("coefficients")
        .str("response", cr)
        .u64("order", co)
        .str("term", ct)
        .f64("coefficient", cc)
        .write_csv(&dir.join("coefficients.csv"))
        .map_err(tw)?;

    // accuracy
    let fits = &analysis.fits;
    let acc = |g: fn(&crate::doe::Accuracy) -> f64| fits.iter().map(|f| f.accuracy.as_ref().map(g)).collect::<Vec<_>>();
    let th = crate::doe::Thresholds::default();
    let flag = |g: fn(&crate::doe::AccuracyFlags) -> bool| {
        fits.iter()
            .map(|f| f.accuracy.as_ref().map(|a| if g(&a.flags(&th)) { "ok".to_string() } else { "fail".to_string() }))
            .collect::<Vec<_>>()
    };
    Table::new("accuracy")
        .str("response", fits.iter().map(|f| f.response.clone()).collect())
        .u64("order", fits.iter().map(|f| f.order as u64).collect())
        .u64("n_terms", fits.iter().map(|f| f.n_terms as u64).collect())
        .u64("n_train", fits.iter().map(|f| f.n_train as u64).collect())
        .u64("n_validation", fits.iter().map(|f| f.n_validation as u64).collect())
        .opt_f64("RS", acc(|a| a.rs))
        .opt_f64("RAAE", acc(|a| a.raae))
        .opt_f64("RMAE", acc(|a| a.rmae))
        .opt_f64("RMSE", acc(|a| a.rmse))
        .opt_f64("NRMSE", acc(|a| a.nrmse))
        .opt_f64("condition_number", fits.iter().map(|f| f.condition_number).collect())
        .opt_f64("PRESS", fits.iter().map(|f| f.press).collect())
        .opt_f64("Q2", fits.iter().map(|f| f.q2).collect())
        .opt_f64("train_RMSE", fits.iter().map(|f| f.train_rmse).collect())
        .opt_str("RS_flag", flag(|a| a.rs))
        .opt_str("RAAE_flag", flag(|a| a.raae))
        .opt_str("RMAE_flag", flag(|a| a.rmae))
        .opt_str("NRMSE_flag", flag(|a| a.rmse))
        .u64("failed_train", fits.iter().map(|f| f.failed_train as u64).collect())
        .u64("failed_validation", fits.iter().map(|f| f.failed_validation as u64).collect())
        .bool("selected", fits.iter().map(|f| f.selected).collect())
        .opt_str("skipped", fits.iter().map(|f| f.skipped.clone()).collect())
        .write_csv(&dir.join("accuracy.csv"))
        .map_err(tw)?;

    write_sensitivity(cfg, analysis, dir)?;
    write_sobol(analysis, dir)?;
    super::tracking::write_tables(analysis, dir).map_err(StudyError::Output)?;

    // analysis.json, report
    let mut json = serde_json::to_string_pretty(analysis).map_err(|e| StudyError::Output(e.to_string()))?;
    json.push('\n');
    atomic_write_bytes(&dir.join("analysis.json"), json.as_bytes()).map_err(tw)?;
    let report = super::report::report(cfg, design, recs, analysis);
    atomic_write_bytes(&dir.join("report.md"), report.as_bytes()).map_err(tw)?;
    // The order comparison of this directory, as `paquad compare DIR` writes it.
    super::compare::write_compare_csv(&super::compare::compare_rows(".", analysis), &dir.join("compare.csv"))
        .map_err(tw)?;
    Ok(())
}

/// `sobol.csv`: the Sobol' indices of every fitted surface, one row per (response, order,
/// parameter); an undefined index (a constant surface) is empty.
fn write_sobol(analysis: &Analysis, dir: &Path) -> Result<(), StudyError> {
    let (mut resp, mut order, mut param, mut first, mut total, mut var) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in &analysis.sobol {
        for (j, p) in analysis.parameters.iter().enumerate() {
            resp.push(s.response.clone());
            order.push(s.order as u64);
            param.push(p.clone());
            first.push(s.indices.first_order.get(j).copied().flatten());
            total.push(s.indices.total.get(j).copied().flatten());
            var.push(s.indices.variance.is_finite().then_some(s.indices.variance));
        }
    }
    Table::new("sobol")
        .str("response", resp)
        .u64("order", order)
        .str("parameter", param)
        .opt_f64("first_order", first)
        .opt_f64("total", total)
        .opt_f64("variance", var)
        .write_csv(&dir.join("sobol.csv"))
        .map_err(tw)
}

/// `sensitivity.csv` and `design_variables.csv` (removed when the study has no sensitivity).
fn write_sensitivity(cfg: &StudyConfig, analysis: &Analysis, dir: &Path) -> Result<(), StudyError> {
    let sens_path = dir.join("sensitivity.csv");
    let dv_path = dir.join("design_variables.csv");
    match &analysis.sensitivity {
        Some(s) => {
            let rows = &s.rows;
            let n = rows.len();
            let col = |g: fn(&super::analysis::SensitivityRow) -> f64| rows.iter().map(g).collect::<Vec<_>>();
            let mc = s.monte_carlo;
            Table::new("sensitivity")
                .str("response", vec![s.response.clone(); n])
                .str("parameter", rows.iter().map(|r| r.parameter.clone()).collect())
                .f64("kappa", col(|r| r.kappa))
                .f64("sigma", col(|r| r.sigma))
                .f64("epsilon", col(|r| r.epsilon))
                .u64("rank", rows.iter().map(|r| r.rank as u64).collect())
                .f64("epsilon_mean", col(|r| r.epsilon_mean))
                .f64("epsilon_variance", col(|r| r.epsilon_variance))
                .f64("kappa_fosm", col(|r| r.kappa_fosm))
                .f64("sigma_fosm", col(|r| r.sigma_fosm))
                .f64("epsilon_fosm", col(|r| r.epsilon_fosm))
                .f64("kappa_exact", col(|r| r.kappa_exact))
                .f64("sigma_exact", col(|r| r.sigma_exact))
                .f64("epsilon_exact", col(|r| r.epsilon_exact))
                .f64("input_mean", col(|r| r.input_mean))
                .f64("input_variance", col(|r| r.input_variance))
                .u64("order", vec![s.order as u64; n])
                .str("method", vec![s.method.clone(); n])
                .str("ranking", vec![s.ranking.clone(); n])
                .f64("allowable", vec![s.allowable; n])
                .f64("beta_exact", vec![s.exact.beta; n])
                .f64("Rp_exact", vec![s.exact.rp; n])
                .f64("beta_fosm", vec![s.fosm.beta; n])
                .f64("Rp_fosm", vec![s.fosm.rp; n])
                .opt_f64("Rp_mc", vec![mc.map(|m| m.rp); n])
                .opt_f64("Rp_mc_low", vec![mc.map(|m| m.ci_low); n])
                .opt_f64("Rp_mc_high", vec![mc.map(|m| m.ci_high); n])
                .opt_u64("mc_n", vec![mc.map(|m| m.n as u64); n])
                .f64("kappa_scaled_sd", col(|r| r.kappa_scaled_sd))
                .f64("sigma_scaled_sd", col(|r| r.sigma_scaled_sd))
                .f64("mean_scaled_sd", col(|r| r.epsilon_mean_scaled_sd))
                .f64("variance_scaled_sd", col(|r| r.epsilon_variance_scaled_sd))
                .f64("global_scaled_sd", col(|r| r.epsilon_global_scaled_sd))
                .f64("kappa_scaled_mean", col(|r| r.kappa_scaled_mean))
                .f64("sigma_scaled_mean", col(|r| r.sigma_scaled_mean))
                .f64("mean_scaled_mean", col(|r| r.epsilon_mean_scaled_mean))
                .f64("variance_scaled_mean", col(|r| r.epsilon_variance_scaled_mean))
                .f64("global_scaled_mean", col(|r| r.epsilon_global_scaled_mean))
                .write_csv(&sens_path)
                .map_err(tw)?;
            let r = &s.ranked;
            let unit =
                |name: &str| cfg.parameters.iter().find(|p| p.name == name).map(|p| p.unit.clone()).unwrap_or_default();
            Table::new("design_variables")
                .u64("rank", r.iter().map(|v| v.rank as u64).collect())
                .str("parameter", r.iter().map(|v| v.name.clone()).collect())
                .str("unit", r.iter().map(|v| unit(&v.name)).collect())
                .f64("nominal", r.iter().map(|v| v.nominal).collect())
                .f64("lower", r.iter().map(|v| v.lower).collect())
                .f64("upper", r.iter().map(|v| v.upper).collect())
                .f64("index", r.iter().map(|v| v.index).collect())
                .f64("kappa", r.iter().map(|v| v.kappa).collect())
                .f64("sigma", r.iter().map(|v| v.sigma).collect())
                .f64("epsilon", r.iter().map(|v| v.epsilon).collect())
                .str("ranking", vec![s.ranking.clone(); r.len()])
                .bool("exported", r.iter().map(|v| s.exported.contains(&v.name)).collect())
                .f64("kappa_scaled_sd", r.iter().map(|v| v.kappa_scaled_sd).collect())
                .f64("sigma_scaled_sd", r.iter().map(|v| v.sigma_scaled_sd).collect())
                .f64("kappa_scaled_mean", r.iter().map(|v| v.kappa_scaled_mean).collect())
                .f64("sigma_scaled_mean", r.iter().map(|v| v.sigma_scaled_mean).collect())
                .write_csv(&dv_path)
                .map_err(tw)?;
        }
        None => {
            for p in [&sens_path, &dv_path] {
                if p.exists() {
                    std::fs::remove_file(p).map_err(|e| io_fail(p, e))?;
                }
            }
        }
    }

    Ok(())
}

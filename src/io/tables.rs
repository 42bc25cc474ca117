//! Result tables (polars): a small column builder, and CSV / Parquet writers that write to a
//! temporary name and rename, so a reader never sees half a file.

use std::path::{Path, PathBuf};

use polars::prelude::*;

/// Why a table could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// I/O error on a path.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// Why.
        message: String,
    },
    /// polars refused the columns.
    #[error("table {name}: {message}")]
    Build {
        /// Table name.
        name: String,
        /// Why.
        message: String,
    },
}

/// A table built column by column (all columns the same length).
#[derive(Debug, Clone, Default)]
pub struct Table {
    name: String,
    columns: Vec<Column>,
}

impl Table {
    /// An empty table called `name` (used in error messages).
    pub fn new(name: &str) -> Self {
        Table { name: name.to_string(), columns: Vec::new() }
    }

    /// Add a float column.
    pub fn f64(mut self, name: &str, v: Vec<f64>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add a float column with missing values.
    pub fn opt_f64(mut self, name: &str, v: Vec<Option<f64>>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add an unsigned integer column.
    pub fn u64(mut self, name: &str, v: Vec<u64>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add an unsigned integer column with missing values.
    pub fn opt_u64(mut self, name: &str, v: Vec<Option<u64>>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add a string column.
    pub fn str(mut self, name: &str, v: Vec<String>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add a string column with missing values.
    pub fn opt_str(mut self, name: &str, v: Vec<Option<String>>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// Add a boolean column.
    pub fn bool(mut self, name: &str, v: Vec<bool>) -> Self {
        self.columns.push(Column::new(name.into(), v));
        self
    }

    /// The polars data frame.
    pub fn frame(&self) -> Result<DataFrame, TableError> {
        DataFrame::new_infer_height(self.columns.clone())
            .map_err(|e| TableError::Build { name: self.name.clone(), message: e.to_string() })
    }

    /// Write as CSV (header, full float precision) to `path`, atomically.
    pub fn write_csv(&self, path: &Path) -> Result<(), TableError> {
        let mut df = self.frame()?;
        atomic_write(path, |f| CsvWriter::new(f).include_header(true).finish(&mut df).map_err(|e| e.to_string()))
    }

    /// Write as Parquet to `path`, atomically.
    pub fn write_parquet(&self, path: &Path) -> Result<(), TableError> {
        let mut df = self.frame()?;
        atomic_write(path, |f| {
            ParquetWriter::new(f)
                .with_compression(ParquetCompression::Zstd(None))
                .set_parallel(false)
                .finish(&mut df)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
    }
}

/// Write a table given in batches of rows (`batch(b)` for `b` in `0..n_batches`, each with the
/// same columns) to `parquet` and `csv` at once, atomically: only one batch is held at a time.
/// Each batch becomes one Parquet row group (a table of one batch gives the file
/// [`Table::write_parquet`] writes, byte for byte); the CSV text is [`Table::write_csv`]'s.
pub fn write_batched(
    parquet: &Path,
    csv: &Path,
    n_batches: usize,
    batch: impl Fn(usize) -> Table,
) -> Result<(), TableError> {
    use polars::io::parquet::write::BatchedWriter as ParquetBatched;
    let first = batch(0).frame()?;
    let schema = first.schema().as_ref().clone();
    atomic_write(parquet, |fp| {
        let mut pw: ParquetBatched<&mut std::fs::File> = ParquetWriter::new(fp)
            .with_compression(ParquetCompression::Zstd(None))
            .set_parallel(false)
            .batched(&schema)
            .map_err(|e| e.to_string())?;
        let csv_res = atomic_write(csv, |fc| {
            let mut cw = CsvWriter::new(fc).include_header(true).batched(&schema).map_err(|e| e.to_string())?;
            let mut df = Some(first);
            for b in 0..n_batches.max(1) {
                let df = match df.take() {
                    Some(d) => d,
                    None => batch(b).frame().map_err(|e| e.to_string())?,
                };
                let (p, c) = rayon::join(|| pw.write_batch(&df), || cw.write_batch(&df));
                p.map_err(|e| format!("{}: {e}", parquet.display()))?;
                c.map_err(|e| e.to_string())?;
            }
            cw.finish().map_err(|e| e.to_string())
        });
        csv_res.map_err(|e| e.to_string())?;
        pw.finish().map(|_| ()).map_err(|e| e.to_string())
    })
}

/// Temporary name used while writing `path`.
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// The atomic writes whose sync runs in the background: per directory scope
/// ([`defer_syncs`]), the writes still syncing and the directories to sync at the end.
struct Deferred {
    dir: PathBuf,
    id: u64,
    pending: Vec<(PathBuf, std::thread::JoinHandle<Result<(), TableError>>)>,
    dirs: std::collections::BTreeSet<PathBuf>,
    failed: Vec<TableError>,
}

static DEFERRED: std::sync::Mutex<Vec<Deferred>> = std::sync::Mutex::new(Vec::new());
static DEFERRED_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn deferred() -> std::sync::MutexGuard<'static, Vec<Deferred>> {
    DEFERRED.lock().unwrap_or_else(|p| p.into_inner())
}

/// A scope in which the atomic writes of files under `dir` ([`atomic_write`], every table,
/// figure and text of this module's writers) return once their content is written to the
/// temporary file: its sync to disk and the rename run on a thread of their own (waiting on
/// the disk, not computing), so that the syncs of many files overlap each other and the work
/// that follows instead of queueing one journal commit after another. [`SyncScope::settle`]
/// waits for them, then syncs each directory once; until then a file may still be at its
/// temporary name. A file written twice in one scope keeps the later content (the first
/// write's rename is waited for before the second is handed off). Each file is still synced
/// before it is renamed: after a crash it holds the old or the new content, whole.
#[derive(Debug)]
pub struct SyncScope {
    id: u64,
}

/// Open a [`SyncScope`] over the files under `dir` (scopes of other directories are
/// independent: runs in one process do not wait for each other).
pub fn defer_syncs(dir: &Path) -> SyncScope {
    let id = DEFERRED_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    deferred().push(Deferred {
        dir: dir.to_path_buf(),
        id,
        pending: Vec::new(),
        dirs: Default::default(),
        failed: Vec::new(),
    });
    SyncScope { id }
}

impl SyncScope {
    /// Wait for every write of the scope to be synced and renamed, then sync the directories
    /// they are in. The first failure (in path order) is returned.
    pub fn settle(self) -> Result<(), TableError> {
        let r = self.close();
        std::mem::forget(self);
        r
    }

    fn close(&self) -> Result<(), TableError> {
        let d = {
            let mut all = deferred();
            match all.iter().position(|d| d.id == self.id) {
                Some(k) => all.remove(k),
                None => return Ok(()),
            }
        };
        let mut errors = d.failed;
        for (path, h) in d.pending {
            match h.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => errors.push(e),
                Err(_) => errors.push(TableError::Write {
                    path: path.display().to_string(),
                    message: "the sync thread panicked".into(),
                }),
            }
        }
        for dir in &d.dirs {
            if let Err(e) = std::fs::File::open(dir).and_then(|f| f.sync_all()) {
                errors.push(TableError::Write { path: dir.display().to_string(), message: e.to_string() });
            }
        }
        errors.sort_by_key(|e| e.to_string());
        match errors.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Drop for SyncScope {
    /// A scope left early (an error) still waits for its writes; their errors are dropped.
    fn drop(&mut self) {
        let _ = self.close();
    }
}

/// Wait for a write of `path` still syncing in a scope (its temporary file is about to be
/// written again); its failure stays with the scope.
fn wait_same(path: &Path) {
    let h = {
        let mut all = deferred();
        let Some(d) = all.iter_mut().rev().find(|d| path.starts_with(&d.dir)) else { return };
        match d.pending.iter().position(|(p, _)| p == path) {
            Some(k) => (d.id, d.pending.remove(k).1),
            None => return,
        }
    };
    let failure = match h.1.join() {
        Ok(Ok(())) => return,
        Ok(Err(e)) => e,
        Err(_) => TableError::Write { path: path.display().to_string(), message: "the sync thread panicked".into() },
    };
    if let Some(d) = deferred().iter_mut().find(|d| d.id == h.0) {
        d.failed.push(failure);
    }
}

/// Hand the sync and rename of `tmp` (written, open as `f`) over `path` to a thread of the
/// scope covering `path`; gives `f` back when no scope covers it.
fn hand_off(path: &Path, tmp: &Path, f: std::fs::File) -> Option<std::fs::File> {
    let mut all = deferred();
    let Some(d) = all.iter_mut().rev().find(|d| path.starts_with(&d.dir)) else { return Some(f) };
    let (p, t) = (path.to_path_buf(), tmp.to_path_buf());
    let job = move || {
        let err = |m: String| TableError::Write { path: p.display().to_string(), message: m };
        f.sync_all().map_err(|e| err(e.to_string()))?;
        drop(f);
        std::fs::rename(&t, &p).map_err(|e| err(e.to_string()))
    };
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    match std::thread::Builder::new().name("paquad-sync".into()).spawn(job) {
        Ok(h) => {
            d.pending.push((path.to_path_buf(), h));
            d.dirs.insert(parent);
            None
        }
        Err(e) => {
            // No thread: the write is reported failed at the scope's end (never lost silently).
            d.failed.push(TableError::Write { path: path.display().to_string(), message: e.to_string() });
            None
        }
    }
}

/// Write a file through `write` into a temporary file next to `path`, sync it, rename it over
/// `path` (atomic on POSIX file systems) and sync the directory: after a crash or a power loss
/// `path` holds either the old or the new content, whole. Inside a [`SyncScope`] of a
/// directory holding `path`, the sync and rename finish in the background (see there).
pub(crate) fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), TableError> {
    let err = |m: String| TableError::Write { path: path.display().to_string(), message: m };
    let tmp = temp_path(path);
    wait_same(path);
    let mut f = std::fs::File::create(&tmp).map_err(|e| err(e.to_string()))?;
    if let Err(m) = write(&mut f) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(m));
    }
    let Some(f) = hand_off(path, &tmp, f) else { return Ok(()) };
    f.sync_all().map_err(|e| err(e.to_string()))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))?;
    // Sync the directory too, so that the rename itself survives a power loss.
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::File::open(parent).and_then(|d| d.sync_all()).map_err(|e| err(e.to_string()))
}

/// Write bytes to `path` atomically.
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), TableError> {
    use std::io::Write;
    atomic_write(path, |f| f.write_all(bytes).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sync_scope_renames_every_file_by_its_end_and_keeps_the_last_write() {
        let dir = std::env::temp_dir().join(format!("paquad-syncscope-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let other = std::env::temp_dir().join(format!("paquad-syncscope-other-{}", std::process::id()));
        std::fs::create_dir_all(&other).unwrap();
        let scope = defer_syncs(&dir);
        for i in 0..20 {
            atomic_write_bytes(&dir.join(format!("f{i}.txt")), format!("file {i}").as_bytes()).unwrap();
        }
        // Written twice: the second content wins.
        atomic_write_bytes(&dir.join("sub/twice.txt"), b"first").unwrap();
        atomic_write_bytes(&dir.join("sub/twice.txt"), b"second").unwrap();
        // A file outside the scope's directory is written at once.
        atomic_write_bytes(&other.join("now.txt"), b"now").unwrap();
        assert_eq!(std::fs::read(other.join("now.txt")).unwrap(), b"now");
        scope.settle().unwrap();
        for i in 0..20 {
            assert_eq!(std::fs::read_to_string(dir.join(format!("f{i}.txt"))).unwrap(), format!("file {i}"));
        }
        assert_eq!(std::fs::read(dir.join("sub/twice.txt")).unwrap(), b"second");
        // No temporary file is left behind.
        let names = |d: &Path| {
            std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
                .collect::<Vec<_>>()
        };
        assert!(names(&dir).iter().chain(&names(&dir.join("sub"))).all(|n| !n.contains(".tmp-")), "{:?}", names(&dir));
        // After the scope, writes are synchronous again.
        atomic_write_bytes(&dir.join("after.txt"), b"after").unwrap();
        assert_eq!(std::fs::read(dir.join("after.txt")).unwrap(), b"after");
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(&other);
    }

    #[test]
    fn a_write_that_cannot_start_fails_at_once_inside_a_sync_scope() {
        let dir = std::env::temp_dir().join(format!("paquad-syncscope-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scope = defer_syncs(&dir);
        // The write itself fails at once (no such directory), whatever the scope.
        assert!(atomic_write_bytes(&dir.join("missing/x.txt"), b"x").is_err());
        atomic_write_bytes(&dir.join("ok.txt"), b"ok").unwrap();
        scope.settle().unwrap();
        assert_eq!(std::fs::read(dir.join("ok.txt")).unwrap(), b"ok");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

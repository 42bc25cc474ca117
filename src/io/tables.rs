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

/// Write a file through `write` into a temporary file next to `path`, sync it, rename it over
/// `path` (atomic on POSIX file systems) and sync the directory: after a crash or a power loss
/// `path` holds either the old or the new content, whole.
pub(crate) fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> Result<(), String>,
) -> Result<(), TableError> {
    let err = |m: String| TableError::Write { path: path.display().to_string(), message: m };
    let tmp = temp_path(path);
    let mut f = std::fs::File::create(&tmp).map_err(|e| err(e.to_string()))?;
    if let Err(m) = write(&mut f) {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(m));
    }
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

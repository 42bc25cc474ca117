//! The large arrays of a study (its design points, its responses), held in memory or spilled
//! to a scratch file, so that a study's memory stays flat in its number of samples (issue 16).
//!
//! A [`Rows`] is `len` rows of `width` f64 values. Below the [`Spill`] threshold (in bytes) it
//! is one vector; above it, one file in the system's temporary directory (`$TMPDIR`, else
//! `/tmp`), created and unlinked at once (Unix), so that nothing is left behind even by a
//! SIGKILL, read and written with positioned I/O (`pread`/`pwrite`, one call per row or block).
//! The file's pages live in the OS page cache, not in the process: paquad's resident memory
//! does not grow with the array. Values are the same bits either way (little-endian f64).
//!
//! A spill file is written in full when it is created (its blocks allocated), so a full disk
//! shows there, and the array is then held in memory instead: spilling never changes a
//! result, only where the numbers wait. Reading or writing rows of a file this process created
//! and holds open does not fail in practice; if the OS reports an error anyway it is a fault of
//! the machine, and the row accessors panic with the OS's message rather than return wrong
//! numbers.

use std::fs::File;

/// When a [`Rows`] goes to a scratch file: arrays of more than `bytes` bytes do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spill {
    /// Arrays above this size (bytes) are spilled; `usize::MAX`: never.
    pub bytes: usize,
}

impl Spill {
    /// The default threshold: 1 MiB (6 553 design points of 20 parameters; every set of the
    /// paper's studies stays in memory).
    pub const DEFAULT_BYTES: usize = 1 << 20;

    /// Never spill.
    pub fn never() -> Self {
        Spill { bytes: usize::MAX }
    }

    /// Spill arrays above `bytes` bytes (0: every non-empty array).
    pub fn above(bytes: usize) -> Self {
        Spill { bytes }
    }

    /// True when an array of `values` values goes to a scratch file (if one can be made).
    pub fn wants(&self, values: usize) -> bool {
        cfg!(unix) && values.saturating_mul(8) > self.bytes
    }
}

impl Default for Spill {
    fn default() -> Self {
        Spill { bytes: Spill::DEFAULT_BYTES }
    }
}

#[derive(Debug)]
enum Data {
    Memory(Vec<f64>),
    File(File),
}

/// `len` rows of `width` f64 values, in memory or in a scratch file (module docs).
#[derive(Debug)]
pub struct Rows {
    len: usize,
    width: usize,
    data: Data,
}

/// Values per block when a spill file is filled or copied.
const BLOCK_VALUES: usize = 1 << 16;

impl Rows {
    /// `len` rows of `width` values, every value `fill`: a scratch file when `spill` asks for
    /// one and it can be made (written in full), else memory.
    pub fn new(len: usize, width: usize, fill: f64, spill: Spill) -> Rows {
        let values = len * width;
        if spill.wants(values) {
            if let Ok(file) = scratch_file(values, fill) {
                return Rows { len, width, data: Data::File(file) };
            }
        }
        Rows { len, width, data: Data::Memory(vec![fill; values]) }
    }

    /// The rows of `values` (`len * width` values, row-major), kept in memory.
    pub fn from_vec(values: Vec<f64>, width: usize) -> Rows {
        let len = if width == 0 { 0 } else { values.len() / width };
        Rows { len, width, data: Data::Memory(values) }
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True without rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// True when the rows are in a scratch file.
    pub fn is_spilled(&self) -> bool {
        matches!(self.data, Data::File(_))
    }

    /// Copies rows `start..start + out.len() / width` into `out` (row-major).
    pub fn read(&self, start: usize, out: &mut [f64]) {
        self.read_values(start * self.width, out)
    }

    /// Copies values `at..at + out.len()` (row-major numbering) into `out`.
    pub fn read_values(&self, at: usize, out: &mut [f64]) {
        assert!(at + out.len() <= self.len * self.width, "values {at}.. past the end of {} rows", self.len);
        match &self.data {
            Data::Memory(v) => out.copy_from_slice(&v[at..at + out.len()]),
            Data::File(f) => read_at(f, at, out).unwrap_or_else(|e| panic!("reading a paquad scratch file: {e}")),
        }
    }

    /// Writes `values` (whole rows, row-major) as rows `start..`.
    pub fn write(&mut self, start: usize, values: &[f64]) {
        let at = start * self.width;
        assert!(at + values.len() <= self.len * self.width, "rows {start}.. past the end of {} rows", self.len);
        match &mut self.data {
            Data::Memory(v) => v[at..at + values.len()].copy_from_slice(values),
            Data::File(f) => write_at(f, at, values).unwrap_or_else(|e| panic!("writing a paquad scratch file: {e}")),
        }
    }
}

/// A few blocks of rows of a larger array held in memory, for accesses that come in about
/// ascending order from several regions at once (as many as threads evaluated): the least
/// recently used block makes room for a new one. The blocks are loaded by the caller's
/// function and a replaced one is handed back (for a caller that writes it back), so that the
/// cache serves both a read-only copy (a spilled design read by blocks) and a write-back
/// buffer (a spilled table's inserts).
#[derive(Debug)]
pub struct BlockCache {
    block_rows: usize,
    width: usize,
    max_blocks: usize,
    clock: u64,
    blocks: Vec<Block>,
}

#[derive(Debug)]
struct Block {
    start: usize,
    values: Vec<f64>,
    used: u64,
}

impl BlockCache {
    /// Up to `max_blocks` blocks of `block_rows` rows of `width` values.
    pub fn new(block_rows: usize, width: usize, max_blocks: usize) -> Self {
        BlockCache { block_rows: block_rows.max(1), width, max_blocks: max_blocks.max(1), clock: 0, blocks: Vec::new() }
    }

    /// Row `i` (of `len` rows) in its block: the block is `load(start, values)`-ed first when
    /// it is not held (rows `start..` up to the block's size or `len`); the block it replaced,
    /// if any, comes back as `(start, values)`.
    pub fn row_mut(
        &mut self,
        i: usize,
        len: usize,
        load: impl FnOnce(usize, &mut [f64]),
    ) -> (&mut [f64], Option<(usize, Vec<f64>)>) {
        self.clock += 1;
        let start = i / self.block_rows * self.block_rows;
        let mut replaced = None;
        let k = match self.blocks.iter().position(|b| b.start == start) {
            Some(k) => k,
            None => {
                if self.blocks.len() == self.max_blocks {
                    let (old, _) = self.blocks.iter().enumerate().min_by_key(|(_, b)| b.used).expect("blocks held");
                    let b = self.blocks.swap_remove(old);
                    replaced = Some((b.start, b.values));
                }
                let mut values = vec![0.0; self.block_rows.min(len - start) * self.width];
                load(start, &mut values);
                self.blocks.push(Block { start, values, used: 0 });
                self.blocks.len() - 1
            }
        };
        let (b, w) = (&mut self.blocks[k], self.width);
        b.used = self.clock;
        (&mut b.values[(i - start) * w..(i - start + 1) * w], replaced)
    }

    /// The blocks held, as (first row, values).
    pub fn blocks(&self) -> impl Iterator<Item = (usize, &[f64])> {
        self.blocks.iter().map(|b| (b.start, b.values.as_slice()))
    }
}

/// A scratch file of `values` values `fill`, unlinked (Unix) as soon as it is open.
fn scratch_file(values: usize, fill: f64) -> std::io::Result<File> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir();
    let file = loop {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path = dir.join(format!(".paquad-scratch-{}-{n}", std::process::id()));
        match std::fs::OpenOptions::new().read(true).write(true).create_new(true).open(&path) {
            Ok(f) => {
                std::fs::remove_file(&path)?;
                break f;
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    };
    let block = vec![fill; BLOCK_VALUES.min(values)];
    let mut at = 0;
    while at < values {
        let k = block.len().min(values - at);
        write_at(&file, at, &block[..k])?;
        at += k;
    }
    Ok(file)
}

#[cfg(unix)]
fn read_at(f: &File, at: usize, out: &mut [f64]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let mut bytes = vec![0u8; out.len() * 8];
    f.read_exact_at(&mut bytes, (at * 8) as u64)?;
    for (o, b) in out.iter_mut().zip(bytes.chunks_exact(8)) {
        *o = f64::from_le_bytes(b.try_into().expect("8 bytes"));
    }
    Ok(())
}

#[cfg(unix)]
fn write_at(f: &File, at: usize, values: &[f64]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    f.write_all_at(&bytes, (at * 8) as u64)
}

// Spill::wants is false off Unix, so these are never called there.
#[cfg(not(unix))]
fn read_at(_: &File, _: usize, _: &mut [f64]) -> std::io::Result<()> {
    Err(std::io::Error::other("scratch files are Unix only"))
}

#[cfg(not(unix))]
fn write_at(_: &File, _: usize, _: &[f64]) -> std::io::Result<()> {
    Err(std::io::Error::other("scratch files are Unix only"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spilled array holds the bits a memory array holds, whatever was written where.
    #[test]
    fn spilled_rows_hold_the_bits_of_memory_rows() {
        let (len, width) = (1000, 7);
        let mut mem = Rows::new(len, width, f64::NAN, Spill::never());
        let mut file = Rows::new(len, width, f64::NAN, Spill::above(0));
        assert!(!mem.is_spilled());
        assert_eq!(file.is_spilled(), cfg!(unix));
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        for k in 0..300 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let start = (s % len as u64) as usize;
            let rows = 1 + (k % 5).min(len - 1 - start);
            let v: Vec<f64> = (0..rows * width).map(|i| f64::from_bits(s.rotate_left(i as u32) >> 2)).collect();
            mem.write(start, &v);
            file.write(start, &v);
        }
        let (mut a, mut b) = (vec![0.0; len * width], vec![0.0; len * width]);
        mem.read(0, &mut a);
        file.read(0, &mut b);
        assert_eq!(
            a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        let (mut r, mut q) = (vec![0.0; 3 * width], vec![0.0; 3 * width]);
        mem.read(len - 3, &mut r);
        file.read(len - 3, &mut q);
        assert_eq!(
            r.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            q.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    /// The threshold: at or below it memory, above it a file (on Unix).
    #[test]
    fn the_threshold_decides() {
        assert!(!Rows::new(16, 8, 0.0, Spill::above(16 * 8 * 8)).is_spilled());
        assert_eq!(Rows::new(16, 8, 0.0, Spill::above(16 * 8 * 8 - 1)).is_spilled(), cfg!(unix));
        assert!(!Rows::new(0, 8, 0.0, Spill::above(0)).is_spilled());
    }
}

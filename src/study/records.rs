//! The append-only records files of a results directory: one JSON line per evaluated sample,
//! written as samples finish (completion order), each line complete or absent.
//!
//! A line is `{"index":..,"set":"train_2","x":[..],"status":"ok"|"failed","y":[..],
//! "error":null|"msg","check":"<hex>"}` where `check` is the first 16 hex digits of the SHA-256
//! of the line's text before `,"check"` with a closing `}`. When read back, a last line without
//! its newline (a torn write), a line that is not JSON, or one whose check does not match is
//! dropped and counted; the writer cuts a torn tail off before appending (resume).
//!
//! The file name is `records/part-K-of-N.jsonl` for shard K of N (0 of 1 unsharded), so that
//! shards never write the same file.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::store::{BlockCache, Rows, Spill};

/// Outcome of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// The model returned finite responses.
    Ok,
    /// The model returned an error (recorded in `error`).
    Failed,
}

/// One evaluated design point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// Global index of the design point.
    pub index: usize,
    /// Its set (`train_2`, `val_2`, ...).
    pub set: String,
    /// Parameter values (physical units).
    pub x: Vec<f64>,
    /// Outcome.
    pub status: Status,
    /// Responses (empty when failed).
    pub y: Vec<f64>,
    /// Error message when failed.
    pub error: Option<String>,
    /// The tracked assignment of a study whose responses follow modes (absent otherwise, and
    /// then not written, so the records of other studies are unchanged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<crate::models::tracking::TrackRecord>,
}

/// The records of a study's design points held compactly, slot `i` for design point `i` (what
/// the analysis and the tables read once every record is back from the records files): a status
/// byte per point in memory, the responses of every point in one [`Rows`] array (`responses`
/// values per point; in a scratch file for a large study, [`Spill`]), the rare error messages
/// and tracked assignments beside them. The set name and the parameter values are the
/// design's (checked against each record when it is read back), so a point costs one byte of
/// memory here (plus `8 * responses` bytes in memory or in the scratch file) instead of a
/// [`Record`] with its allocations.
#[derive(Debug)]
pub struct RecordTable {
    responses: usize,
    /// 0: no record, 1: ok, 2: failed.
    status: Vec<u8>,
    y: Rows,
    /// The blocks of a spilled `y` that inserts go to (records arrive in about design order,
    /// from as many regions of the design as threads evaluated it): the least recently used is
    /// written back to the file when an insert needs another one, and the readers read them
    /// over the file, so that a spilled table costs about one `pwrite` per block, not per record.
    pending: BlockCache,
    errors: std::collections::BTreeMap<usize, Option<String>>,
    tracking: std::collections::BTreeMap<usize, crate::models::tracking::TrackRecord>,
}

/// Points per block of [`RecordTable`]'s pending responses.
const PENDING_POINTS: usize = 512;

/// Pending blocks at most (more than the threads of a machine evaluate regions at once).
const PENDING_BLOCKS: usize = 64;

const NONE: u8 = 0;
const OK: u8 = 1;
const FAILED: u8 = 2;

impl RecordTable {
    /// `n` empty slots for records of `responses` responses (responses in a scratch file above
    /// [`Spill::default`]).
    pub fn new(n: usize, responses: usize) -> Self {
        Self::with_spill(n, responses, Spill::default())
    }

    /// [`RecordTable::new`] with the responses spilled above `spill`.
    pub fn with_spill(n: usize, responses: usize, spill: Spill) -> Self {
        RecordTable {
            responses,
            status: vec![NONE; n],
            y: Rows::new(n, responses, f64::NAN, spill),
            pending: BlockCache::new(PENDING_POINTS, responses, PENDING_BLOCKS),
            errors: Default::default(),
            tracking: Default::default(),
        }
    }

    /// A complete table of these records (`records[i].index == i`, tests and callers that hold
    /// records in memory).
    pub fn from_records(records: Vec<Record>, responses: usize) -> Self {
        let mut t = RecordTable::new(records.len(), responses);
        for r in records {
            t.insert(r);
        }
        t
    }

    /// Slots (design points).
    pub fn len(&self) -> usize {
        self.status.len()
    }

    /// True without slots.
    pub fn is_empty(&self) -> bool {
        self.status.is_empty()
    }

    /// Responses per point.
    pub fn responses(&self) -> usize {
        self.responses
    }

    /// Store record `r` in slot `r.index` unless it has one already (the first valid record
    /// wins); true when stored. An ok record must hold `responses` values (the caller checks).
    pub fn insert(&mut self, r: Record) -> bool {
        let i = r.index;
        if self.status[i] != NONE {
            return false;
        }
        match r.status {
            Status::Ok => {
                self.status[i] = OK;
                self.write_y(i, &r.y[..self.responses]);
            }
            Status::Failed => {
                self.status[i] = FAILED;
                self.errors.insert(i, r.error);
            }
        }
        if let Some(t) = r.tracking {
            self.tracking.insert(i, t);
        }
        true
    }

    /// The status of point `i` (None: no record).
    pub fn status(&self, i: usize) -> Option<Status> {
        match self.status[i] {
            OK => Some(Status::Ok),
            FAILED => Some(Status::Failed),
            _ => None,
        }
    }

    /// True when point `i` has a record.
    pub fn has(&self, i: usize) -> bool {
        self.status[i] != NONE
    }

    /// True when point `i` was evaluated ok.
    pub fn is_ok(&self, i: usize) -> bool {
        self.status[i] == OK
    }

    /// True when point `i` failed.
    pub fn is_failed(&self, i: usize) -> bool {
        self.status[i] == FAILED
    }

    /// The responses of point `i` (empty unless ok).
    pub fn y(&self, i: usize) -> Vec<f64> {
        let mut y = vec![0.0; self.responses];
        if self.read_y(i, &mut y) {
            y
        } else {
            Vec::new()
        }
    }

    /// Copies the responses of point `i` into `y` (`responses` values) when it is ok; false
    /// (and `y` untouched) otherwise.
    pub fn read_y(&self, i: usize, y: &mut [f64]) -> bool {
        if self.status[i] == OK {
            self.read_block(i, y);
            true
        } else {
            false
        }
    }

    /// Copies the responses of points `start..start + out.len() / responses` into `out`
    /// (row-major; a point that is not ok holds NaN or what it held before: check its status).
    pub fn read_block(&self, start: usize, out: &mut [f64]) {
        let m = self.responses;
        self.y.read(start, out);
        if m == 0 {
            return;
        }
        for (p, values) in self.pending.blocks() {
            // The pending rows inside the range, over what the file holds.
            let (a, b) = (start.max(p), (start + out.len() / m).min(p + values.len() / m));
            if a < b {
                out[(a - start) * m..(b - start) * m].copy_from_slice(&values[(a - p) * m..(b - p) * m]);
            }
        }
    }

    /// Stores the responses of point `i`: straight into memory, or into its pending block of a
    /// spilled table (loaded from the file first, the least recently used block written back
    /// when [`PENDING_BLOCKS`] are pending).
    fn write_y(&mut self, i: usize, y: &[f64]) {
        let m = self.responses;
        if !self.y.is_spilled() || m == 0 {
            self.y.write(i, y);
            return;
        }
        let (n, rows) = (self.status.len(), &self.y);
        let (row, replaced) = self.pending.row_mut(i, n, |start, values| rows.read(start, values));
        row.copy_from_slice(y);
        if let Some((start, values)) = replaced {
            self.y.write(start, &values);
        }
    }

    /// The error message of a failed point `i`.
    pub fn error(&self, i: usize) -> Option<&str> {
        self.errors.get(&i).and_then(|s| s.as_deref())
    }

    /// The tracked assignment of point `i`, if recorded.
    pub fn tracking(&self, i: usize) -> Option<&crate::models::tracking::TrackRecord> {
        self.tracking.get(&i)
    }

    /// The failed points, ascending, with their messages.
    pub fn failed(&self) -> impl Iterator<Item = (usize, Option<&str>)> + '_ {
        self.errors.iter().map(|(i, e)| (*i, e.as_deref()))
    }

    /// Number of failed points.
    pub fn n_failed(&self) -> usize {
        self.errors.len()
    }

    /// Points without a record, ascending.
    pub fn missing(&self) -> impl Iterator<Item = usize> + '_ {
        self.status.iter().enumerate().filter(|(_, s)| **s == NONE).map(|(i, _)| i)
    }

    /// Number of points without a record.
    pub fn n_missing(&self) -> usize {
        self.status.iter().filter(|s| **s == NONE).count()
    }
}

/// Path of shard `k` of `n`'s records file inside a results directory.
pub fn part_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join("records").join(format!("part-{k}-of-{n}.jsonl"))
}

fn check_of(body: &str) -> String {
    let h = Sha256::digest(body.as_bytes());
    h.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// The line (with its newline) for a record.
pub fn encode(r: &Record) -> String {
    let body = serde_json::to_string(r).expect("a record always serializes");
    let check = check_of(&body);
    format!("{},\"check\":\"{check}\"}}\n", &body[..body.len() - 1])
}

/// Parse one line (without its newline): `None` when it is not a valid record.
pub fn decode(line: &str) -> Option<Record> {
    const KEY: &str = ",\"check\":\"";
    let pos = line.rfind(KEY)?;
    let rest = &line[pos + KEY.len()..];
    let check = rest.strip_suffix("\"}")?;
    let body = format!("{}}}", &line[..pos]);
    if check_of(&body) != check {
        return None;
    }
    serde_json::from_str(&body).ok()
}

/// What reading a records file found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadReport {
    /// Valid records.
    pub records: Vec<Record>,
    /// Complete lines that were not valid records (bad JSON, bad check).
    pub corrupt_lines: usize,
    /// True when the file ended with a partial line (no newline), which was dropped.
    pub torn_tail: bool,
    /// Length in bytes of the file up to its last newline.
    pub complete_len: u64,
}

/// Read a records file (a missing file reads as empty): [`read_each`] collecting the records.
pub fn read(path: &Path) -> std::io::Result<ReadReport> {
    let mut records = Vec::new();
    let mut rep = read_each(path, &mut |r| {
        records.push(r);
        Ok(())
    })?;
    rep.records = records;
    Ok(rep)
}

/// Read a records file (a missing file reads as empty), handing each valid record to `each` in
/// file order; the report's `records` stays empty. The file is read in blocks of lines, each
/// block decoded in parallel (in the caller's rayon pool), so that only one block of text and
/// records is held at a time. An error of `each` stops the reading and is returned.
pub fn read_each(path: &Path, each: &mut dyn FnMut(Record) -> std::io::Result<()>) -> std::io::Result<ReadReport> {
    use std::io::BufRead;
    const BLOCK: usize = 4096;
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(ReadReport::default()),
        Err(e) => return Err(e),
    };
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    let mut rep = ReadReport::default();
    let mut block: Vec<Vec<u8>> = Vec::with_capacity(BLOCK);
    let mut decode_block = |block: &mut Vec<Vec<u8>>, rep: &mut ReadReport| -> std::io::Result<()> {
        let decoded: Vec<Option<Record>> =
            block.par_iter().with_min_len(256).map(|line| std::str::from_utf8(line).ok().and_then(decode)).collect();
        block.clear();
        for r in decoded {
            match r {
                Some(r) => each(r)?,
                None => rep.corrupt_lines += 1,
            }
        }
        Ok(())
    };
    loop {
        let mut line = Vec::new();
        let len = reader.read_until(b'\n', &mut line)?;
        if len == 0 {
            break;
        }
        if line.last() != Some(&b'\n') {
            rep.torn_tail = true;
            break;
        }
        rep.complete_len += len as u64;
        line.pop();
        block.push(line);
        if block.len() == BLOCK {
            decode_block(&mut block, &mut rep)?;
        }
    }
    decode_block(&mut block, &mut rep)?;
    Ok(rep)
}

/// Where the evaluation puts each finished sample: the records file ([`RecordsWriter`]), memory
/// ([`MemorySink`]) or anything else that can take a record from several threads at once.
pub trait RecordSink: Sync {
    /// Store one record (called from the evaluation threads, in completion order).
    fn put(&self, r: &Record) -> std::io::Result<()>;
    /// What to call the sink in an error message (a path).
    fn name(&self) -> String;
}

impl RecordSink for RecordsWriter {
    fn put(&self, r: &Record) -> std::io::Result<()> {
        self.append(r)
    }
    fn name(&self) -> String {
        self.path.display().to_string()
    }
}

/// Records kept in memory (tests, and callers that want the samples without files).
#[derive(Debug, Default)]
pub struct MemorySink {
    records: Mutex<Vec<Record>>,
}

impl MemorySink {
    /// The records received, sorted by design index.
    pub fn into_records(self) -> Vec<Record> {
        let mut v = self.records.into_inner().unwrap_or_else(|p| p.into_inner());
        v.sort_by_key(|r| r.index);
        v
    }
}

impl RecordSink for MemorySink {
    fn put(&self, r: &Record) -> std::io::Result<()> {
        self.records.lock().unwrap_or_else(|p| p.into_inner()).push(r.clone());
        Ok(())
    }
    fn name(&self) -> String {
        "memory".into()
    }
}

/// Appends records to one records file from many threads; each record is one `write` of a
/// whole line (no buffering in the process, so a line reaches the OS as soon as it is done).
#[derive(Debug)]
pub struct RecordsWriter {
    file: Mutex<File>,
    path: PathBuf,
}

impl RecordsWriter {
    /// Open (create) the records file for appending; a torn last line is cut off first so the
    /// next record starts on a fresh line.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        let rep = read_each(path, &mut |_| Ok(()))?;
        // Append mode: every write goes to the end of the file, whatever else writes it, so no
        // record can overwrite another (the lock keeps a second writer out in the first place).
        let file = OpenOptions::new().create(true).read(true).append(true).open(path)?;
        if rep.torn_tail {
            file.set_len(rep.complete_len)?;
        }
        Ok(RecordsWriter { file: Mutex::new(file), path: path.to_path_buf() })
    }

    /// Append one record.
    pub fn append(&self, r: &Record) -> std::io::Result<()> {
        let line = encode(r);
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(line.as_bytes())
    }

    /// Flush to the OS and sync to disk.
    pub fn sync(&self) -> std::io::Result<()> {
        let f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.sync_all()
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(i: usize) -> Record {
        Record {
            index: i,
            set: "train_1".into(),
            x: vec![0.1 * i as f64, -3.25e-7],
            status: if i % 3 == 2 { Status::Failed } else { Status::Ok },
            y: if i % 3 == 2 { vec![] } else { vec![1.0 / (i as f64 + 1.0)] },
            error: if i % 3 == 2 { Some("boom \"quoted\"".into()) } else { None },
            tracking: None,
        }
    }

    #[test]
    fn table_keeps_the_first_record_of_each_slot_compactly() {
        let mut t = RecordTable::new(6, 1);
        assert_eq!((t.len(), t.n_missing(), t.n_failed()), (6, 6, 0));
        for i in [4, 0, 2, 5] {
            assert!(t.insert(rec(i)));
        }
        // A second record of a slot is not kept.
        let mut again = rec(0);
        again.y = vec![9.0];
        assert!(!t.insert(again));
        assert_eq!(t.y(0), &[1.0]);
        assert_eq!(t.y(4), &[0.2]);
        assert!(t.is_ok(4) && t.has(4) && !t.is_failed(4));
        // rec(2) and rec(5) failed: no responses, their messages in index order.
        assert!(t.is_failed(2) && t.y(2).is_empty() && t.status(2) == Some(Status::Failed));
        assert_eq!(t.failed().collect::<Vec<_>>(), vec![(2, Some("boom \"quoted\"")), (5, Some("boom \"quoted\""))]);
        assert_eq!(t.error(5), Some("boom \"quoted\""));
        assert_eq!(t.missing().collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(t.status(1), None);
        assert!(t.y(1).is_empty() && t.error(1).is_none() && t.tracking(1).is_none());
        let full = RecordTable::from_records((0..6).map(rec).collect(), 1);
        assert_eq!(full.n_missing(), 0);
        assert_eq!(full.n_failed(), 2);
        for i in 0..6 {
            assert_eq!(full.status(i), Some(rec(i).status));
            assert_eq!(full.y(i), rec(i).y.as_slice());
        }
    }

    /// A spilled table (responses in a scratch file, inserts through its pending block) reads
    /// as the table in memory, whatever the order the records come in and wherever a block
    /// read starts, pending block or not.
    #[test]
    fn a_spilled_table_reads_as_the_table_in_memory() {
        let (n, m) = (3 * PENDING_POINTS + 77, 3);
        let mut mem = RecordTable::with_spill(n, m, Spill::never());
        let mut file = RecordTable::with_spill(n, m, Spill::above(0));
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        // About design order, with jumps back and forth across blocks, and a few failures.
        let mut order: Vec<usize> = (0..n).collect();
        for i in 0..n {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let j = (i + (s % 2500) as usize).min(n - 1);
            order.swap(i, j);
        }
        for (k, &i) in order.iter().enumerate() {
            let r = Record {
                index: i,
                set: "train_1".into(),
                x: vec![],
                status: if i % 17 == 5 { Status::Failed } else { Status::Ok },
                y: if i % 17 == 5 { vec![] } else { (0..m).map(|j| (i * m + j) as f64 * 0.25 + 1e-3).collect() },
                error: (i % 17 == 5).then(|| "boom".into()),
                tracking: None,
            };
            assert_eq!(mem.insert(r.clone()), file.insert(r));
            if k % 997 == 0 {
                // Reads in the middle of the inserts see them too.
                for q in [0, i, n - 1] {
                    assert_eq!(mem.y(q), file.y(q), "point {q} after {k} inserts");
                }
            }
        }
        for i in 0..n {
            assert_eq!(mem.y(i), file.y(i), "point {i}");
        }
        for start in [0, 1, PENDING_POINTS - 5, 2 * PENDING_POINTS + 3, n - 100] {
            let (mut a, mut b) = (vec![0.0; 100 * m], vec![0.0; 100 * m]);
            mem.read_block(start, &mut a);
            file.read_block(start, &mut b);
            for q in 0..100 {
                if mem.is_ok(start + q) {
                    assert_eq!(a[q * m..(q + 1) * m], b[q * m..(q + 1) * m], "block from {start}, point {}", start + q);
                }
            }
        }
    }

    #[test]
    fn round_trip_and_check() {
        let r = rec(5);
        let line = encode(&r);
        assert!(line.ends_with("\"}\n"));
        assert_eq!(decode(line.trim_end()).unwrap(), r);
        // A flipped digit breaks the check.
        let bad = line.trim_end().replacen("0.5", "0.6", 1);
        assert!(decode(&bad).is_none());
    }

    #[test]
    fn torn_and_corrupt_lines_are_dropped_and_cut_before_append() {
        let dir = std::env::temp_dir().join(format!("paquad-records-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = part_path(&dir, 0, 1);
        {
            let w = RecordsWriter::open(&path).unwrap();
            for i in 0..4 {
                w.append(&rec(i)).unwrap();
            }
        }
        // Corrupt line 2 (a complete line with a bad check) and tear a fifth line.
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines[1] = lines[1].replace("train_1", "train_2");
        let torn = encode(&rec(4));
        let new = format!("{}\n{}", lines.join("\n"), &torn[..torn.len() / 2]);
        std::fs::write(&path, new).unwrap();
        let rep = read(&path).unwrap();
        assert_eq!(rep.records.iter().map(|r| r.index).collect::<Vec<_>>(), vec![0, 2, 3]);
        assert_eq!(rep.corrupt_lines, 1);
        assert!(rep.torn_tail);
        // Appending after a torn tail starts on a fresh line.
        {
            let w = RecordsWriter::open(&path).unwrap();
            w.append(&rec(4)).unwrap();
        }
        let rep = read(&path).unwrap();
        assert_eq!(rep.records.iter().map(|r| r.index).collect::<Vec<_>>(), vec![0, 2, 3, 4]);
        assert!(!rep.torn_tail);
        assert_eq!(rep.records[3], rec(4));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

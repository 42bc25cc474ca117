//! One writer per results directory: advisory locks that the kernel releases when the process
//! ends, however it ends (a crash or `kill -9` leaves no stale lock, and there is no PID file
//! to clean up).
//!
//! Two kinds of lock file, both inside the results directory (each removed by its holder when it
//! lets go; one left by a process that was killed is simply taken over by the next):
//!
//! * `DIR/.paquad.lock`, the directory lock. An unsharded `run`, `analyze` and an export hold it
//!   **exclusively**; a shard holds it **shared**, so shards of one study run side by side but
//!   never beside a whole-directory writer (whose `--force` would delete their files).
//! * `DIR/records/.part-K-of-N.lock`, the part lock, held exclusively by the shard writing
//!   `records/part-K-of-N.jsonl`: the same shard started twice is refused.
//!
//! The holder writes `pid PID on host HOST since YYYY-MM-DD hh:mm:ss UTC` into the file it holds
//! exclusively,
//! so that a refused process can say who holds it. The locks are `flock(2)` locks, taken through
//! the standard library's [`std::fs::File::try_lock`] / [`std::fs::File::try_lock_shared`]
//! (stable since Rust 1.89; on Linux they are `flock`): no crate is needed for them.
//!
//! Limits: advisory locks bind only processes that take them (every paquad command that
//! writes does). On NFS, Linux clients (kernel 2.6.12 and later) emulate `flock` with POSIX
//! byte-range locks through the NFS lock manager (NLM for NFSv3, built into NFSv4), so the locks
//! hold across clients as long as the server's lock service runs; a client that loses contact
//! with the server can lose its lock after the server's grace period. Mounting with `nolock` or
//! `local_lock=all` makes the locks local to each client: do not run two writers from two hosts
//! on such a mount.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::error::{io_err, StudyError};

/// Name of the directory lock file.
pub const DIR_LOCK: &str = ".paquad.lock";

/// The lock file of records part K of N.
pub fn part_lock_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join("records").join(format!(".part-{k}-of-{n}.lock"))
}

/// One lock file held.
#[derive(Debug)]
struct Held {
    file: File,
    path: PathBuf,
    /// Held exclusively (only then is it stamped and removed).
    exclusive: bool,
    /// This process created the file, or wrote its name into it: it removes it on release.
    ours: bool,
}

/// A held lock (released when dropped, or by the kernel when the process ends).
#[derive(Debug)]
pub struct DirLock {
    held: Vec<Held>,
}

impl DirLock {
    /// Write this process's identity into the exclusively held lock files, for a refused
    /// process to name. Called when the holder starts writing (a command refused by its own
    /// checks leaves a directory as it found it, even a stale lock file of a killed run).
    pub fn stamp(&mut self) -> Result<(), StudyError> {
        for h in self.held.iter_mut().filter(|h| h.exclusive) {
            stamp(&mut h.file, &h.path)?;
            h.ours = true;
        }
        Ok(())
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // Remove our exclusively held files while still holding them: a process that opened
        // one meanwhile finds, once it has the lock, that its file is no longer at the path
        // (see `acquire`), and starts again on a new file.
        for h in &self.held {
            if h.exclusive && h.ours {
                let _ = std::fs::remove_file(&h.path);
            }
        }
    }
}

/// Whether `f` is still the file at `path` (it may have been removed by its last holder after
/// we opened it).
fn still_at(f: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Open (create) the lock file `path` and take it, exclusively or shared, without waiting.
/// `Ok(None)`: another process holds it.
fn acquire(path: &Path, exclusive: bool) -> Result<Option<Held>, StudyError> {
    for _ in 0..100 {
        let existed = path.exists();
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| io_err(path, e))?;
        let r = if exclusive { f.try_lock() } else { f.try_lock_shared() };
        match r {
            Ok(()) if still_at(&f, path) => {
                return Ok(Some(Held { file: f, path: path.to_path_buf(), exclusive, ours: !existed }))
            }
            Ok(()) => continue,
            Err(TryLockError::WouldBlock) => return Ok(None),
            Err(TryLockError::Error(e)) => return Err(io_err(path, e)),
        }
    }
    Err(io_err(path, "the lock file keeps being replaced"))
}

/// Who holds a lock, as its holder wrote it (`pid 123 on host h since 2026-12-17 12:00:00 UTC`),
/// or a note that the holder did not say (shards hold the directory lock shared and say
/// nothing in it; or the holder has only just taken it).
fn holder(path: &Path) -> String {
    let mut s = String::new();
    let _ = File::open(path).and_then(|mut f| f.read_to_string(&mut s));
    let s = s.trim();
    if s.is_empty() {
        "another process".into()
    } else {
        s.to_string()
    }
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// A Unix time as `YYYY-MM-DD hh:mm:ss UTC` (the civil-from-days algorithm of H. Hinnant).
fn utc(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem / 60 % 60, rem % 60)
}

/// Write this process's identity into a file it holds exclusively.
fn stamp(f: &mut File, path: &Path) -> Result<(), StudyError> {
    let since = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let text = format!("pid {} on host {} since {}\n", std::process::id(), hostname(), utc(since));
    f.set_len(0).map_err(|e| io_err(path, e))?;
    f.seek(SeekFrom::Start(0)).map_err(|e| io_err(path, e))?;
    f.write_all(text.as_bytes()).map_err(|e| io_err(path, e))?;
    f.flush().map_err(|e| io_err(path, e))
}

fn in_use(dir: &Path, parts: Vec<((usize, usize), String)>, who: String) -> StudyError {
    StudyError::InUse { dir: dir.to_path_buf(), holder: who, parts }
}

/// The parts of `dir` whose shard lock is held now, with their holders.
pub fn parts_in_use(dir: &Path) -> Vec<((usize, usize), String)> {
    let mut out = Vec::new();
    for (path, k, n) in super::results::list_records(dir, ".part-", ".lock") {
        if let Ok(f) = File::open(&path) {
            if let Err(TryLockError::WouldBlock) = f.try_lock_shared() {
                out.push(((k, n), holder(&path)));
            }
        }
    }
    out
}

/// Take the directory lock exclusively (an unsharded run, analyze, export). `dir` must exist.
/// The holder says who it is with [`DirLock::stamp`] once it starts writing.
/// Refused at once with [`StudyError::InUse`] if any other process holds it, naming the holder
/// (or the shard in use).
pub fn lock_dir(dir: &Path) -> Result<DirLock, StudyError> {
    let path = dir.join(DIR_LOCK);
    match acquire(&path, true)? {
        Some(h) => Ok(DirLock { held: vec![h] }),
        None => Err(in_use(dir, parts_in_use(dir), holder(&path))),
    }
}

/// Take the directory lock shared (a reader, e.g. an analysis written elsewhere): writers of
/// the directory are refused meanwhile, other readers and shards are not.
pub fn lock_dir_shared(dir: &Path) -> Result<DirLock, StudyError> {
    let path = dir.join(DIR_LOCK);
    match acquire(&path, false)? {
        Some(h) => Ok(DirLock { held: vec![h] }),
        None => Err(in_use(dir, Vec::new(), holder(&path))),
    }
}

/// Take the locks of shard K of N: the directory lock shared, the part lock exclusively.
/// `dir/records` must exist.
pub fn lock_part(dir: &Path, k: usize, n: usize) -> Result<DirLock, StudyError> {
    let dpath = dir.join(DIR_LOCK);
    let d = acquire(&dpath, false)?.ok_or_else(|| in_use(dir, Vec::new(), holder(&dpath)))?;
    let ppath = part_lock_path(dir, k, n);
    let p = acquire(&ppath, true)?.ok_or_else(|| in_use(dir, vec![((k, n), holder(&ppath))], String::new()))?;
    let mut lock = DirLock { held: vec![d, p] };
    lock.stamp()?;
    Ok(lock)
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_dates() {
        assert_eq!(super::utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(super::utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(super::utc(1_797_510_293), "2026-12-17 12:24:53 UTC");
    }
}

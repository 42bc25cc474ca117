//! Matrix Market export (`coordinate real symmetric`, lower triangle, 1-based) of sparse
//! matrices such as the reduced M_r and K_r.

use std::io::Write;
use std::path::Path;

use faer::sparse::SparseColMat;

/// Write a symmetric sparse matrix (both triangles stored) as Matrix Market text: only
/// entries with row >= col are written, with 17 significant digits.
pub(crate) fn write_symmetric<W: Write>(
    out: &mut W,
    a: &SparseColMat<usize, f64>,
    comment: &str,
) -> std::io::Result<()> {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let mut entries = Vec::new();
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            if ri[p] >= j && v[p] != 0.0 {
                entries.push((ri[p], j, v[p]));
            }
        }
    }
    writeln!(out, "%%MatrixMarket matrix coordinate real symmetric")?;
    for line in comment.lines() {
        writeln!(out, "% {line}")?;
    }
    writeln!(out, "{} {} {}", a.nrows(), a.ncols(), entries.len())?;
    for (i, j, x) in entries {
        writeln!(out, "{} {} {:.17e}", i + 1, j + 1, x)?;
    }
    Ok(())
}

/// [`write_symmetric`] to a file.
pub fn write_symmetric_file(path: &Path, a: &SparseColMat<usize, f64>, comment: &str) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    write_symmetric(&mut f, a, comment)?;
    f.flush()
}

/// Read a `coordinate real symmetric` or `general` Matrix Market text into a dense
/// row-major matrix (for tests and small checks). Returns `(n_rows, n_cols, values)`.
pub fn read_dense(text: &str) -> Result<(usize, usize, Vec<f64>), String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("empty file")?;
    let symmetric = header.contains("symmetric");
    let mut lines = lines.filter(|l| !l.starts_with('%') && !l.trim().is_empty());
    let size: Vec<usize> = lines
        .next()
        .ok_or("no size line")?
        .split_whitespace()
        .map(|t| t.parse().map_err(|e| format!("{e}")))
        .collect::<Result<_, _>>()?;
    if size.len() != 3 {
        return Err("bad size line".into());
    }
    let (r, c) = (size[0], size[1]);
    let mut a = vec![0.0; r * c];
    for l in lines {
        let t: Vec<&str> = l.split_whitespace().collect();
        if t.len() != 3 {
            return Err(format!("bad entry line {l:?}"));
        }
        let i: usize = t[0].parse().map_err(|e| format!("{e}"))?;
        let j: usize = t[1].parse().map_err(|e| format!("{e}"))?;
        let v: f64 = t[2].parse().map_err(|e| format!("{e}"))?;
        a[(i - 1) * c + (j - 1)] = v;
        if symmetric {
            a[(j - 1) * c + (i - 1)] = v;
        }
    }
    Ok((r, c, a))
}

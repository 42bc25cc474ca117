#!/usr/bin/env python3
"""Every sample of a PaQuad study's samples table against an independent dense oracle.

For each row of a `samples.csv` written by `paquad run` (a PaQuad study at one pose), this
re-exports the reduced K and M of that design point (`paquad freq --set NAME=VALUE ...
--export DIR`, Matrix Market) and solves the pencil densely with scipy: the eigenvalues of
`M phi = mu K phi`, lambda = 1 / mu (LAPACK sygvd on the inverted pencil, the same reading as
`modal::dense::lowest_by_inversion`), then f = sqrt(lambda) / (2 pi). It prints the largest and
the median relative difference of the table's f1..fN from these, and how many samples exceed
--threshold.

The median measures the oracle's own floor (about 5e-12 on the PaQuad PM: the exported
matrices are written with 18 significant digits and the dense inversion has its own
rounding), so only the largest differences say something about paquad's solver. With
--compare OTHER/samples.csv, a second table with the same design (an earlier run) is scored
against the same oracle.

Needs numpy and scipy (`pip install numpy scipy`). Takes about 25 s for the 2322 samples of
`studies/paper.toml` on 2 cores.

Usage:
  python3 benches/oracle_samples.py --paquad target/release/paquad \\
      --samples results/paper/samples.csv [--pose 1,0,0,0] [--modes 6] [--jobs 2] \\
      [--threshold 1e-10] [--compare OTHER/samples.csv]
"""

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.io
import scipy.linalg


def oracle_hz(paquad, pose, sets, modes, work):
    """The lowest `modes` frequencies (Hz) of the design `sets` at `pose`, dense."""
    args = [paquad, "freq", "--pose", pose, "--quiet", "--export", work]
    for name, value in sets:
        args += ["--set", f"{name}={value}"]
    subprocess.run(args, check=True)
    k = scipy.io.mmread(os.path.join(work, "K.mtx")).toarray()
    m = scipy.io.mmread(os.path.join(work, "M.mtx")).toarray()
    mu = scipy.linalg.eigh(m, k, eigvals_only=True)
    lam = np.sort(1.0 / mu[mu > 0])[:modes]
    return np.sqrt(lam) / (2.0 * np.pi)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paquad", required=True, help="the paquad binary")
    ap.add_argument("--samples", required=True, help="samples.csv of a PaQuad study")
    ap.add_argument("--pose", default="1,0,0,0", help="the study's pose Z,ALPHA,BETA,GAMMA")
    ap.add_argument("--modes", type=int, default=6, help="columns f1..fN compared")
    ap.add_argument("--jobs", type=int, default=2, help="samples in parallel")
    ap.add_argument("--threshold", type=float, default=1e-10, help="relative difference counted")
    ap.add_argument("--compare", help="a second samples.csv of the same design to score")
    a = ap.parse_args()

    rows = list(csv.DictReader(open(a.samples)))
    if not rows:
        sys.exit(f"{a.samples}: no rows")
    cols = list(rows[0].keys())
    fcols = [f"f{i}" for i in range(1, a.modes + 1)]
    missing = [c for c in ["set"] + fcols if c not in cols]
    if missing:
        sys.exit(f"{a.samples}: no column {missing[0]} (a PaQuad study's samples table?)")
    # the design parameters: the columns between `set` and `f1`
    params = cols[cols.index("set") + 1 : cols.index("f1")]
    rows = [r for r in rows if r.get("status", "ok") == "ok"]
    other = None
    if a.compare:
        other = {r["index"]: r for r in csv.DictReader(open(a.compare))}

    with tempfile.TemporaryDirectory() as tmp:

        def one(r):
            work = os.path.join(tmp, r["index"])
            f = oracle_hz(a.paquad, a.pose, [(p, r[p]) for p in params], a.modes, work)
            rel = lambda row: float(np.max(np.abs(np.array([float(row[c]) for c in fcols]) - f) / f))
            return rel(r), (rel(other[r["index"]]) if other is not None else None)

        with ThreadPoolExecutor(a.jobs) as ex:
            res = list(ex.map(one, rows))

    def report(name, errs):
        e = np.array(errs)
        worst = int(np.argmax(e))
        print(
            f"{name}: {len(e)} samples, largest relative difference {e.max():.2e} (index "
            f"{rows[worst]['index']}), median {np.median(e):.1e}, above {a.threshold:g}: "
            f"{int((e > a.threshold).sum())}"
        )

    report(a.samples, [r[0] for r in res])
    if other is not None:
        report(a.compare, [r[1] for r in res])


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""scipy's eigen-solves on the PaQuad PM's reduced matrices, beside `paquad bench`.

Exports the reduced M and K at a pose (`paquad freq --export DIR`, Matrix Market), times
scipy's candidate routes for the lowest N eigenvalues of K phi = lambda M phi (eq. (35)) on
them, runs `paquad bench --json` (full evaluations: kinematics, assembly, reduction, N modes)
in the same run, and prints the ratio of scipy's best eigen-solve alone to paquad's median
full evaluation.

Routes timed (medians over --repeat calls, after one warm-up):
  * dense `scipy.linalg.eigh(K, M, subset_by_index=[0, N-1], eigvals_only=True)` (LAPACK
    sygvx), with the `gvx` and `gvd`-style drivers where scipy offers them;
  * sparse `scipy.sparse.linalg.eigsh(K, N, M, sigma=0)` (ARPACK shift-invert, SuperLU).

Needs numpy and scipy (`pip install numpy scipy threadpoolctl`). BLAS threads are limited to
--blas-threads (default 1, as paquad's evaluation is sequential) through threadpoolctl.

Usage:
  python3 benches/scipy_eigen.py --paquad target/release/paquad [--evaluations 2000]
      [--pose 1,0,0,0] [--modes 6] [--repeat 50] [--blas-threads 1] [--json]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.io
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg


def median_ms(fn, repeat):
    fn()  # warm-up
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paquad", default="target/release/paquad", help="the paquad binary")
    ap.add_argument("--pose", default="1,0,0,0")
    ap.add_argument("--modes", type=int, default=6)
    ap.add_argument("--evaluations", type=int, default=2000, help="evaluations of `paquad bench`")
    ap.add_argument("--repeat", type=int, default=50, help="timed calls per scipy route")
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--matrices", help="a directory with M.mtx and K.mtx (default: export them)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()

    from threadpoolctl import threadpool_info, threadpool_limits

    tmp = None
    if a.matrices:
        d = a.matrices
    else:
        tmp = tempfile.TemporaryDirectory()
        d = tmp.name
        subprocess.run([a.paquad, "freq", "--pose", a.pose, "--modes", str(a.modes), "--export", d, "--quiet"],
                       check=True)
    k = scipy.io.mmread(os.path.join(d, "K.mtx")).tocsc()
    m = scipy.io.mmread(os.path.join(d, "M.mtx")).tocsc()
    n = k.shape[0]
    nev = a.modes
    kd, md = k.toarray(), m.toarray()

    routes = {}
    values = {}
    with threadpool_limits(limits=a.blas_threads):
        blas = [{"api": i.get("internal_api"), "version": i.get("version"), "threads": i.get("num_threads"),
                 "kernel": i.get("architecture")} for i in threadpool_info() if i.get("user_api") == "blas"]
        for driver in ["gvx", "gvd", "gv"]:
            sub = [0, nev - 1] if driver == "gvx" else None

            def dense(driver=driver, sub=sub):
                return scipy.linalg.eigh(kd, md, subset_by_index=sub, eigvals_only=True, driver=driver,
                                         check_finite=False)[:nev]

            routes[f"dense eigh driver={driver}" + (" subset" if sub else "")] = median_ms(dense, a.repeat)
            values[driver] = dense()

        def arpack():
            return np.sort(scipy.sparse.linalg.eigsh(k, nev, m, sigma=0.0, which="LM", return_eigenvectors=False))

        routes["sparse eigsh sigma=0 (ARPACK+SuperLU)"] = median_ms(arpack, a.repeat)
        values["arpack"] = arpack()

    best_name = min(routes, key=routes.get)
    best = routes[best_name]
    bench = subprocess.run([a.paquad, "bench", "--evaluations", str(a.evaluations), "--threads", "1", "--pose", a.pose,
                            "--modes", str(nev), "--json"], check=True, capture_output=True, text=True)
    rep = json.loads(bench.stdout)
    paquad_ms = 1e3 * rep["median_seconds_per_evaluation"]
    ref = values["arpack"]
    spread = max(float(np.max(np.abs(v - ref) / ref)) for v in values.values())
    out = {
        "n": n,
        "nnz_k": int(k.nnz),
        "modes": nev,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": blas,
        "scipy_ms": routes,
        "scipy_best": best_name,
        "scipy_best_ms": best,
        "paquad_median_evaluation_ms": paquad_ms,
        "paquad_evaluations": a.evaluations,
        "ratio_scipy_best_over_paquad": best / paquad_ms,
        "scipy_routes_max_rel_spread": spread,
        "frequencies_hz": [float(np.sqrt(max(v, 0.0)) / (2 * np.pi)) for v in ref],
    }
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"n = {n}, nnz(K) = {k.nnz}, {nev} modes; numpy {np.__version__}, scipy {scipy.__version__}, "
              f"BLAS {blas}")
        for r, t in routes.items():
            print(f"  scipy {r:45s} {t:8.3f} ms")
        print(f"  paquad full evaluation (median of {a.evaluations}, 1 thread) {paquad_ms:8.4f} ms")
        print(f"ratio scipy best ({best_name}) / paquad = {best / paquad_ms:.1f}")
        print(f"scipy routes agree to {spread:.1e} relative")
    if tmp:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())

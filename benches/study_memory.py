#!/usr/bin/env python3
"""Peak memory and wall time of the large PaQuad study at several sizes (issue 16: "memory
flat in the number of samples").

Writes copies of `studies/large.toml` with N samples each (two thirds training, one third
validation, everything else as in the file) into a temporary directory, runs
`paquad run COPY --out DIR --force --quiet --threads T` on each, and prints per size the wall
time and the peak resident memory of the process (`ru_maxrss` of `os.wait4`, the kernel's
high-water mark of the run's RSS: what the machine had to give it). Each size is run --repeat
times (alternating sizes) and the medians are printed; with --paquad given twice, both
binaries are run alternately (old and new side by side on the same host in the same minutes).

The standard library only (no numpy). Usage:
  python3 benches/study_memory.py --paquad target/release/paquad
      [--paquad OTHER] [--sizes 10000,30000,100000,300000] [--threads 2] [--repeat 1]
      [--study studies/large.toml] [--json]
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time


def run(paquad, study, out, threads):
    t0 = time.monotonic()
    p = subprocess.Popen(
        [paquad, "run", study, "--out", out, "--force", "--quiet", "--threads", str(threads)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.monotonic() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        sys.exit(f"{paquad} run {study} exited {code}: {err.strip()}")
    return wall, usage.ru_maxrss / 1024.0  # KiB -> MiB (Linux reports KiB)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paquad", action="append", required=True, help="binary (twice: compare two)")
    ap.add_argument("--study", default=os.path.join(os.path.dirname(__file__), "..", "studies", "large.toml"))
    ap.add_argument("--sizes", default="10000,30000,100000,300000")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",") if s.strip()]
    text = open(a.study).read()
    if not re.search(r"^train_size = \[\d+\]$", text, re.M) or not re.search(r"^validation_size = \[\d+\]$", text, re.M):
        sys.exit(f"{a.study}: expected one `train_size = [N]` and one `validation_size = [N]` line")
    results = {}
    with tempfile.TemporaryDirectory(prefix="paquad-memory-") as tmp:
        studies = {}
        for n in sizes:
            train = (2 * n + 2) // 3
            t = re.sub(r"^train_size = \[\d+\]$", f"train_size = [{train}]", text, flags=re.M)
            t = re.sub(r"^validation_size = \[\d+\]$", f"validation_size = [{n - train}]", t, flags=re.M)
            # The study file names its mechanism file relative to itself, if any: keep it beside.
            path = os.path.join(tmp, f"large-{n}.toml")
            with open(path, "w") as f:
                f.write(t)
            studies[n] = path
        for _ in range(a.repeat):
            for n in sizes:
                for b in a.paquad:
                    wall, rss = run(b, studies[n], os.path.join(tmp, "out"), a.threads)
                    results.setdefault((b, n), []).append((wall, rss))
                    if not a.json:
                        print(f"  {os.path.basename(b)} n={n}: {wall:.2f} s, {rss:.1f} MiB", file=sys.stderr)
    rows = []
    for (b, n), v in results.items():
        rows.append(
            {
                "paquad": b,
                "samples": n,
                "runs": len(v),
                "wall_s": statistics.median(x[0] for x in v),
                "peak_rss_mib": statistics.median(x[1] for x in v),
            }
        )
    if a.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'binary':<28} {'samples':>9} {'wall (s)':>9} {'peak RSS (MiB)':>15}")
    for r in rows:
        print(f"{os.path.basename(r['paquad']):<28} {r['samples']:>9} {r['wall_s']:>9.2f} {r['peak_rss_mib']:>15.1f}")


if __name__ == "__main__":
    main()

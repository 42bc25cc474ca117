#!/usr/bin/env python3
"""The borehole function (Harper and Gupta 1983; Morris et al. 1993) as an external model of a
paquad study: water flow through a borehole, m^3/yr.

paquad runs this once per sample in the sample's working directory: it reads the parameters
file (JSON {"name": value}, named by PAQUAD_PARAMETERS_FILE) and writes the results file
(JSON {"name": value}, named by PAQUAD_RESULTS_FILE). The same values are also in the
environment (PAQUAD_PARAM_RW, PAQUAD_PARAM_R, ...). See docs/study-file.md, [model] kind =
"command".
"""
import json
import math
import os

with open(os.environ.get("PAQUAD_PARAMETERS_FILE", "params.json")) as f:
    p = json.load(f)

rw, r, tu, hu, tl, hl, l, kw = (p[k] for k in ("rw", "r", "tu", "hu", "tl", "hl", "l", "kw"))
log_ratio = math.log(r / rw)
flow = 2.0 * math.pi * tu * (hu - hl) / (log_ratio * (1.0 + 2.0 * l * tu / (log_ratio * rw**2 * kw) + tu / tl))

with open(os.environ.get("PAQUAD_RESULTS_FILE", "results.json"), "w") as f:
    json.dump({"flow": flow}, f)

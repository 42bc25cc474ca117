#!/bin/sh
# A shell-script model for a paquad study (studies/external/shell.toml): reads the parameters
# from the environment (PAQUAD_PARAM_A, PAQUAD_PARAM_B) and writes the results file in the
# `name value` text form. y = a^2 + 3 b, z = a b.
set -e
awk -v a="$PAQUAD_PARAM_A" -v b="$PAQUAD_PARAM_B" 'BEGIN { printf "y %.17g\nz %.17g\n", a * a + 3 * b, a * b }' > "$PAQUAD_RESULTS_FILE"

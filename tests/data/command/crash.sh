#!/bin/sh
echo "starting" >&2
echo "fatal: the solver diverged" >&2
exit 3

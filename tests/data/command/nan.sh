#!/bin/sh
printf 'y nan\n' > results.out

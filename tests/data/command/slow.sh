#!/bin/sh
# Slow: a background child and a long sleep, both in the command's process group (recorded in
# pgid.txt); Ctrl-C of the run must kill them.
echo $$ > pgid.txt
sleep 300 &
sleep 300
echo '{"y": 1.0}' > results.json

#!/bin/sh
# Hangs: a child in the background and a sleep in the foreground, both in the command's process
# group (recorded in pgid.txt), which the timeout must kill.
echo $$ > pgid.txt
sleep 300 &
echo "hanging" >&2
sleep 300

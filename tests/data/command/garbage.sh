#!/bin/sh
printf '\x01\x02 not json {{{' > results.json

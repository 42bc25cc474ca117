#!/bin/sh
echo '{"other": 1.0}' > results.json

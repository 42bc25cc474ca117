#!/bin/sh
echo '{"y": 1.0}' > results.json

#!/bin/sh
# Builds build/ctl_runtime (the same as `make`); arguments go to make.
set -e
cd "$(dirname "$0")"
exec make "$@"

#!/usr/bin/env bash
# The test command behind `make test`: every package's unit tests plus the ROS integration
# tests (real processes on an isolated, localhost-only domain).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
. tools/env.sh
bash tools/setup_blark.sh   # blark in its own venv: the PLC source parse (never fails; the test skips without it)
python -m pytest "$@"

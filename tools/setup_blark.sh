#!/usr/bin/env bash
# blark in a venv of its own (.venv/blark), for test_plc_source.py's parse of the PLC's Structured Text:
# blark needs lark 1.x while the ROS venv pins lark-parser 0.12 (both install the module `lark`).
# Idempotent (a stamp of tools/blark.lock and this script), offline-first (wheels kept in
# ~/.cache/corhda/blark-wheels, installed without the index once there), short timeouts otherwise.
# Never fails its caller: without blark the parse tests skip, naming why.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DIR="$ROOT/.venv/blark"
LOCK="$ROOT/tools/blark.lock"
WHEELS="${CORHDA_BLARK_WHEELS:-$HOME/.cache/corhda/blark-wheels}"
STAMP="$DIR/.corhda-blark-stamp"

log() { echo "[setup_blark] $*" >&2; }

hash=$(sha256sum "$LOCK" "${BASH_SOURCE[0]}" | sha256sum | cut -c1-16)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$hash" ] && [ -x "$DIR/bin/blark" ]; then
  exit 0
fi
PY=""
for c in "$ROOT/.venv/bin/python" python3.11 python3; do
  if command -v "$c" >/dev/null 2>&1 && "$c" -c 'import sys; assert sys.version_info >= (3, 9)' 2>/dev/null; then
    PY=$(command -v "$c"); break
  fi
done
if [ -z "$PY" ]; then
  log "no Python 3.9+ found: blark not installed, the ST parse tests skip"; exit 0
fi
# the base interpreter of a venv: a venv made from a venv's python would share nothing anyway
BASE=$("$PY" -c 'import sys; print(getattr(sys, "_base_executable", sys.executable))')
rm -rf "$DIR"
if ! "$BASE" -m venv "$DIR" >/dev/null 2>&1; then
  log "could not create $DIR with $BASE: the ST parse tests skip"; rm -rf "$DIR"; exit 0
fi
PIP=("$DIR/bin/pip" --disable-pip-version-check -q)
if ! "${PIP[@]}" install --no-index --find-links "$WHEELS" -r "$LOCK" >/dev/null 2>&1; then
  mkdir -p "$WHEELS"
  if ! "${PIP[@]}" download --timeout 30 --retries 1 -d "$WHEELS" -r "$LOCK" >/dev/null 2>&1 \
      || ! "${PIP[@]}" install --no-index --find-links "$WHEELS" -r "$LOCK" >/dev/null 2>&1; then
    log "could not install $(grep -v '^#' "$LOCK" | tr '\n' ' ')(no index reachable, no wheels in $WHEELS):" \
        "the ST parse tests skip"
    rm -rf "$DIR"; exit 0
  fi
fi
if ! "$DIR/bin/blark" --help >/dev/null 2>&1; then
  log "blark installed but does not run: the ST parse tests skip"; rm -rf "$DIR"; exit 0
fi
echo "$hash" > "$STAMP"
log "blark $("$DIR/bin/python" -c 'import importlib.metadata as m; print(m.version("blark"))') in $DIR"

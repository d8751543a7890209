#!/usr/bin/env bash
# The one command that runs every test: builds the Python venv from the
# pinned requirements (once), then cargo test, then the pytest suite against
# the real release binary. CI (.ci/run) calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${MAVSWARM_VENV:-.venv}
REQ=tests/python/requirements.txt
if [ ! -x "$VENV/bin/python" ] || ! cmp -s "$REQ" "$VENV/.requirements.txt"; then
    echo "== creating Python venv in $VENV from $REQ"
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -r "$REQ"
    cp "$REQ" "$VENV/.requirements.txt"
fi

echo "== cargo test"
cargo test --all-targets
cargo test --doc

echo "== cargo build --release (the binary the Python tests start)"
cargo build --release

echo "== pytest"
MAVSWARM_BIN="$PWD/target/release/mavswarm" "$VENV/bin/python" -m pytest tests/python -m "not scale" "$@"

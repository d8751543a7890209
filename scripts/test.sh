#!/usr/bin/env bash
# The one command that runs every test: builds the Python venv from the
# pinned requirements (once), then cargo test, then the pytest suite against
# the real release binary. CI (.ci/run) calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${MAVSWARM_VENV:-.venv}
REQ=tests/python/requirements.txt
if [ ! -x "$VENV/bin/python" ]; then
    echo "== creating Python venv in $VENV"
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
fi
if ! cmp -s "$REQ" "$VENV/.requirements.txt"; then
    echo "== installing $REQ into $VENV"
    "$VENV/bin/python" -m pip install --quiet -r "$REQ"
    cp "$REQ" "$VENV/.requirements.txt"
fi

echo "== formatting, lints, docs"
cargo fmt --all -- --check
cargo clippy --release --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --no-deps --quiet
# The core never reads the wall clock, an unseeded RNG or a socket.
if grep -rnE 'Instant::now|SystemTime::now|thread_rng|rand::rng\(|tokio::|UdpSocket' \
    src/model src/control src/vehicle src/env src/params src/world.rs src/math.rs; then
    echo "determinism deny-list: the lines above do not belong in the pure core" >&2
    exit 1
fi

# One build profile for everything: the Rust tests, and the binary the
# Python tests start, are all built with --release.
echo "== cargo test --release"
# tests/record.rs checks that pymavlink reads a tlog with this Python.
MAVSWARM_PYTHON="$(cd "$VENV" && pwd)/bin/python"
export MAVSWARM_PYTHON
cargo test --release --all-targets
cargo test --release --doc

echo "== cargo build --release (the binary the Python tests start)"
cargo build --release

# Two workers; the tests of one file run on one worker, one after another,
# so port bases need only be unique across files. Long scale runs are
# marked and skipped.
echo "== pytest (two workers; long scale runs are marked and skipped)"
MAVSWARM_BIN="$PWD/target/release/mavswarm" "$VENV/bin/python" -m pytest tests/python \
    -m "not scale" -n 2 --dist loadfile "$@"

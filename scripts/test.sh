#!/usr/bin/env bash
# The one command that runs every test: builds the two Python venvs (MAVSDK
# 4.x and 3.x) from the pinned requirements (once), then cargo test, then the
# pytest suite against the real release binary, then the MAVSDK 3.x tests.
# CI (.ci/run) calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."

# phase WHAT: a heading with the seconds since the start, so a CI log shows
# where the run's time goes.
phase() { echo "== [${SECONDS} s] $*"; }

# make_venv DIR REQUIREMENTS: a venv in DIR with REQUIREMENTS installed,
# reinstalled only when the file differs from the copy kept in DIR.
make_venv() {
    local venv=$1 req=$2
    if [ ! -x "$venv/bin/python" ]; then
        echo "== creating Python venv in $venv"
        python3 -m venv "$venv"
        "$venv/bin/python" -m pip install --quiet --upgrade pip
    fi
    if ! cmp -s "$req" "$venv/.requirements.txt"; then
        echo "== installing $req into $venv"
        "$venv/bin/python" -m pip install --quiet -r "$req"
        cp "$req" "$venv/.requirements.txt"
    fi
}
# Two MAVSDK-Python lines, each in its own venv: 4.x (the native binding)
# with everything else in the main one, 3.x (gRPC, bundled mavsdk_server)
# for tests/python/mavsdk3/.
VENV=${MAVSWARM_VENV:-.venv}
VENV3=${MAVSWARM_VENV3:-.venv-mavsdk3}
make_venv "$VENV" tests/python/requirements.txt
make_venv "$VENV3" tests/python/requirements-mavsdk3.txt
# PyO3 (crates/mavswarm-py) takes its interpreter from PYO3_PYTHON, else from
# PATH, and rebuilds when either changes: one interpreter for every cargo
# step here, so that the wheel's own cargo build of the workspace (below,
# with the venv first on PATH) finds everything built (30 s less).
PYO3_PYTHON="$(cd "$VENV" && pwd)/bin/python"
export PYO3_PYTHON

# install_or_skip PKG WHAT: Debian's PKG (its command of the same name)
# installed where we can (root with apt-get); elsewhere WHAT skips and says
# why.
install_or_skip() {
    local pkg=$1 what=$2
    command -v "$pkg" >/dev/null 2>&1 && return 0
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "== installing $pkg for $what"
        apt-get install -y "$pkg" >/dev/null 2>&1 \
            || { apt-get update >/dev/null 2>&1 && apt-get install -y "$pkg" >/dev/null 2>&1; } \
            || echo "== $pkg could not be installed: $what will skip"
    else
        echo "== no $pkg, and no root with apt-get to install it: $what will skip"
    fi
}
# The browser tests (tests/python/test_view.py) drive Debian's chromium
# through Playwright (the system executable: no browser download).
install_or_skip chromium "the browser tests"
# The instruction-count guard (scripts/instructions.py) counts with
# valgrind's callgrind.
install_or_skip valgrind "the instruction-count guard"

phase "formatting, lints, docs"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --quiet
# The core (its own crate, crates/mavswarm-core) never reads the wall
# clock, an unseeded RNG or a socket.
if grep -rnE 'Instant::now|SystemTime::now|thread_rng|rand::rng\(|tokio::|UdpSocket' \
    crates/mavswarm-core/src; then
    echo "determinism deny-list: the lines above do not belong in the pure core" >&2
    exit 1
fi

# One build profile for everything: the Rust tests, and the binary the
# Python tests start, are all built with --release.
phase "cargo test --release"
# tests/protocol/record/ checks that pymavlink reads a tlog with this Python.
MAVSWARM_PYTHON="$(cd "$VENV" && pwd)/bin/python"
export MAVSWARM_PYTHON
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc

# A no-op after cargo test (Cargo.toml's resolver = "1" gives both the same
# features), kept so the binary the Python tests start is the one built.
phase "cargo build --release (the binary the Python tests start)"
cargo build --release --workspace

# The only test that judges speed: instruction counts of fixed workloads
# against the budgets in benches/instructions.toml (fails more than 3 %
# above budget).
phase "instruction-count guard (callgrind)"
python3 scripts/instructions.py --bin target/release/mavswarm

# The Python package (python/: launcher and pytest plugin) as a wheel, into
# target/wheels/, then into the main venv, so its wheel build and entry
# point are what the suite loads; tests/python/test_wheel.py installs the
# same wheel into a fresh venv without cargo. maturin (pinned in
# requirements.txt) builds from the same target/ and profile, so it reuses
# the binary just built: seconds, not a second cargo build.
phase "pip wheel ./python (into target/wheels), installed into $VENV"
WHEELS="$PWD/target/wheels"
mkdir -p "$WHEELS"
rm -f "$WHEELS"/mavswarm-*.whl
PATH="$(cd "$VENV" && pwd)/bin:$PATH" CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}" \
    "$VENV/bin/python" -m pip wheel --quiet --no-deps --no-build-isolation ./python -w "$WHEELS"
MAVSWARM_WHEEL="$(ls "$WHEELS"/mavswarm-*.whl)"
export MAVSWARM_WHEEL
"$VENV/bin/python" -m pip install --quiet --no-deps --force-reinstall "$MAVSWARM_WHEEL"

# Six workers (the fifteen slowest tests are listed at the end): the
# tests wait on simulated flights far more than they
# compute (the suite keeps about 0.9 of two cores busy with six). Every
# fleet takes ports the OS picks; the tests of one file run on one worker,
# one after another, so a file's module fixtures (one browser, one fleet)
# start once, and the tests of PX4's fixed ports (xdist_group
# "default_ports", all in one file) never overlap. Long scale runs are
# marked and skipped.
phase "pytest (six workers; long scale runs are marked and skipped)"
MAVSWARM_BIN="$PWD/target/release/mavswarm" "$VENV/bin/python" -m pytest tests/python \
    --ignore tests/python/mavsdk3 -m "not scale" -n 6 --dist loadfile --durations=15 "$@"

# The MAVSDK 3.x tests in their own venv, eight workers for their eight
# flights. Every test there has its own ports and gRPC port, so they
# spread over the workers test by test. The
# same extra arguments apply; "no tests collected" (5, e.g. for a -k that
# selects none of them) is not a failure.
phase "pytest, MAVSDK-Python 3.x ($VENV3)"
rc=0
MAVSWARM_BIN="$PWD/target/release/mavswarm" "$VENV3/bin/python" -m pytest tests/python/mavsdk3 \
    -m "not scale" -n 8 --dist load "$@" || rc=$?
if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then
    exit "$rc"
fi
phase "all tests passed"

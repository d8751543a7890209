"""pymavlink reads a mavswarm .tlog (issue 14).

Until `run --record` exists (phase 2 of the issue), the tlog comes from the
recorder itself: the Rust test `pymavlink_reads_the_tlog` in
tests/protocol/record/ writes 30 s of a synthetic two-vehicle flight with the
`record` module and reads it back with this Python's pymavlink
(MAVSWARM_PYTHON): one HEARTBEAT per simulated second, stamps from the
scenario epoch, GLOBAL_POSITION_INT matching the truth CSV. This test runs
it with the cargo profile of the binary under test, so the Python suite
checks the pymavlink side in CI.
"""

from __future__ import annotations

import os
import subprocess
import sys

from conftest import ROOT, binary


def test_pymavlink_reads_a_recorded_tlog():
    profile = [] if "/debug/" in binary() else ["--release"]
    env = dict(os.environ, MAVSWARM_PYTHON=sys.executable)
    r = subprocess.run(
        # --workspace: the features of the test command's cargo test, so
        # the test binary it built is reused, not rebuilt.
        ["cargo", "test", *profile, "--workspace", "--test", "protocol", "--", "--exact",
         "record::writers::pymavlink_reads_the_tlog"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "test record::writers::pymavlink_reads_the_tlog ... ok" in r.stdout, r.stdout
    assert "1 passed" in r.stdout, r.stdout

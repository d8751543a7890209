#!/usr/bin/env python3
"""The instruction-count guard: counts the instructions of fixed workloads
under valgrind's callgrind and compares them with the budgets committed in
benches/instructions.toml. It fails when a workload costs more than its
budget plus the tolerance (3 %).

Instruction counts, not time: the same binary on the same inputs counts the
same whatever else the machine does, so this is the one test that may judge
speed. A change that must cost more updates the budget in the same commit
(`scripts/instructions.py --update`) and says why in its message; a change
that saves instructions lowers it the same way.

    scripts/instructions.py [--bin target/release/mavswarm] [--update] [NAME ...]
"""

import argparse
import os
import re
import shutil
import concurrent.futures
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUDGETS = ROOT / "benches" / "instructions.toml"


def count(binary: Path, args: list[str], toggle: str) -> tuple[int, str]:
    """The instructions callgrind counted inside `toggle` (a function-name
    pattern), and the program's standard output."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            f"--toggle-collect={toggle}",
            str(binary),
            *args,
        ]
        # One thread and a fixed environment: the count depends only on the
        # binary and the workload.
        env = {
            "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
            "RAYON_NUM_THREADS": "1",
            "RUST_LOG": "off",
        }
        p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"instructions: {' '.join(args)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
        m = re.search(r"Collected : (\d+)", p.stderr)
        if not m:
            sys.exit(f"instructions: no count in callgrind's output:\n{p.stderr[-2000:]}")
        return int(m.group(1)), p.stdout


def write_budgets(doc: dict, counts: dict[str, int]) -> None:
    """Rewrites the budgets file with `counts` as the new budgets (the
    comments above each table are kept)."""
    text = BUDGETS.read_text()
    for name, n in counts.items():
        pattern = re.compile(
            r"(\[workload\." + re.escape(name) + r"\](?:(?!\n\[workload\.).)*?budget\s*=\s*)\d+",
            re.S,
        )
        text, k = pattern.subn(lambda m: m.group(1) + str(n), text)
        if k != 1:
            sys.exit(f"instructions: cannot find the budget of {name} in {BUDGETS}")
    BUDGETS.write_text(text)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "mavswarm"))
    ap.add_argument("--update", action="store_true", help="write the counts as the new budgets")
    ap.add_argument("names", nargs="*", help="workloads to run (default: all)")
    a = ap.parse_args()
    if shutil.which("valgrind") is None:
        print("== instructions: valgrind is not installed: the instruction-count guard is SKIPPED")
        return 0
    doc = tomllib.loads(BUDGETS.read_text())
    tol = float(doc["tolerance"])
    workloads = doc["workload"]
    names = a.names or list(workloads)
    unknown = [n for n in names if n not in workloads]
    if unknown:
        sys.exit(f"instructions: unknown workload(s) {unknown}; {BUDGETS} has {list(workloads)}")
    print(f"| workload | instructions | budget | ratio | per vehicle-step |")
    print(f"| --- | ---: | ---: | ---: | ---: |")
    failed, counts = [], {}
    # The workloads are independent and each count is deterministic: run
    # as many at once as there are cores (each one is single-threaded).
    jobs = max(1, min(len(names), os.cpu_count() or 1))
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        counted = [
            pool.submit(count, Path(a.bin), workloads[name]["args"], workloads[name]["toggle"])
            for name in names
        ]
    for name, job in zip(names, counted):
        w = workloads[name]
        n, _ = job.result()
        counts[name] = n
        budget = int(w["budget"])
        ratio = n / budget if budget else float("inf")
        per = n / w["vehicle_steps"]
        mark = ""
        if ratio > 1.0 + tol:
            failed.append(name)
            mark = f" over budget by more than {tol:.0%}"
        print(f"| {name} | {n} | {budget} | {ratio:.4f} | {per:.0f} |{mark}")
    if a.update:
        write_budgets(doc, counts)
        print(f"instructions: budgets written to {BUDGETS.relative_to(ROOT)}")
        return 0
    if failed:
        print(
            f"instructions: {', '.join(failed)} over budget. If the extra work is meant, "
            "update the budget with scripts/instructions.py --update in the same commit "
            "and say why in its message.",
            file=sys.stderr,
        )
        return 1
    print(f"instructions: {len(names)} passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())

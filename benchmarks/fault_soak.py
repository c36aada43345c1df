"""Fault soak: `dvc repro` killed with SIGKILL at random moments, many times per stage, and checked each time.

The long version of tests/test_faults.py (which kills at fixed points; the checks are the same code): mask
generation, training and alignment are killed at random moments of their uninterrupted duration, `dvc repro` runs
again, and every output must equal an uninterrupted run's.

    python -m benchmarks.fault_soak [--kills 10] [--stage masks --stage train --stage align]

Prints, per stage, how many kills, how often training resumed from a checkpoint and how often a kill truncated
DVC's dvc.lock (restored as the README's Faults section says); exits non-zero on any failed check. Takes about
a minute per kill and stage on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STAGES = ("masks", "train", "align")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=10, help="kills per stage (default 10)")
    parser.add_argument("--stage", action="append", choices=STAGES, help="a stage to kill (default: all three)")
    args = parser.parse_args()
    picked = " or ".join(args.stage or STAGES)
    env = {**os.environ, "LANDMARKS_FAULT_SOAK_KILLS": str(args.kills)}
    cmd = [sys.executable, "-m", "pytest", "-q", "-s", "-p", "no:cacheprovider", "tests/test_faults.py",
           "-k", f"test_sigkill_at_random_moments and ({picked})"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("SOAK ") or "passed" in line or "failed" in line or line.startswith("E "):
            print(line.removeprefix("SOAK "))
    if proc.returncode:
        print(proc.stdout[-4000:], proc.stderr[-2000:], sep="\n", file=sys.stderr)
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())

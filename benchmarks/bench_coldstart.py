"""Cold start: wall time of a fresh install's first ``stiffcal calibrate`` (the README's main job).

A cold run gets an empty numba cache (``NUMBA_CACHE_DIR`` set to a new temporary folder), so
it compiles every kernel it needs; a warm run reuses the cache of the cold run before it.
Cases, one line each (median of ``--repeat`` runs; wall seconds; CPU seconds of the calibrate
process, which leave out a background warm-up it started and never waits for; the load
average when the case started; the CPU model heads the output):

* ``cold``: as a user's first run (with the background warm-up of the step loop,
  ``simulators/dem/warmup.py``);
* ``cold-no-warmup``: the same with ``STIFFCAL_NO_WARMUP=1`` (one process compiles everything);
* ``warm``: a second run.

``--source DIR`` runs the code of another checkout instead (e.g. a ``git worktree`` of an older
commit) for a before/after comparison in the same session::

    python benchmarks/bench_coldstart.py                     # this checkout, 3 runs a case
    python benchmarks/bench_coldstart.py --source /tmp/old --cases cold-no-warmup,warm

The machine must be otherwise idle for the cold figures to mean anything: the warm-up uses
the second core, and compilation is single-threaded.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_model  # benchmarks/ is on the path when a script runs

ROOT = Path(__file__).resolve().parents[1]
CASES = ("cold", "cold-no-warmup", "warm")


def one_run(source: Path, cache: Path, work: Path, warmup: bool) -> tuple[float, float]:
    """(wall s, CPU s of the child and its children) of one ``stiffcal calibrate --json``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(source)}
    env.pop("STIFFCAL_NO_WARMUP", None)
    if not warmup:
        env["STIFFCAL_NO_WARMUP"] = "1"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "calib.cli.main", "calibrate", "--json", "--quiet",
                          "-o", str(work / f"run{time.monotonic_ns()}")],
                         env=env, cwd=work, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"calibrate failed ({out.returncode}): {out.stderr.strip()[-500:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", type=Path, default=ROOT, help="checkout whose code runs (default: this one)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    cases = [c for c in args.cases.split(",") if c]
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        raise SystemExit(f"--cases: unknown {', '.join(unknown)}; valid: {', '.join(CASES)}")
    print(f"{cpu_model()}, {os.cpu_count()} CPUs; source {args.source}", flush=True)
    with tempfile.TemporaryDirectory(prefix="stiffcal-cold-") as tmp:
        work = Path(tmp)
        warm_cache = work / "warm-cache"
        for case in cases:
            load = os.getloadavg()[0]
            walls, cpus = [], []
            for k in range(args.repeat):
                if case == "warm":
                    if not warm_cache.exists():  # fill it once
                        one_run(args.source, warm_cache, work, True)
                        time.sleep(15)  # let a background warm-up of that run finish
                    cache = warm_cache
                else:
                    cache = work / f"cold-{case}-{k}"
                w, c = one_run(args.source, cache, work, case != "cold-no-warmup")
                walls.append(w)
                cpus.append(c)
                if case == "cold":
                    time.sleep(15)  # the background warm-up outlives a run that did not need it long
            print(f"{case:15s} wall {statistics.median(walls):6.2f} s (runs {', '.join(f'{w:.1f}' for w in walls)}), "
                  f"CPU {statistics.median(cpus):6.2f} s, load {load:.2f} at the start", flush=True)


if __name__ == "__main__":
    main()

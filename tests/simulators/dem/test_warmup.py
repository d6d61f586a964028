"""The cold-start warm-up (simulators/dem/warmup.py, warmup_child.py) compiles the very step loop a run then loads.

Each process gets a fresh numba cache directory, so what it compiles is what the cache lacked.
"""

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]

RUN = r"""
import hashlib, json
from numba.core import event as ev
seen = []
class L(ev.Listener):
    def on_start(self, e): seen.append(e.data["dispatcher"].py_func.__qualname__)
    def on_end(self, e): pass
ev.register("numba:compile", L())
from simulators.dem import warmup
from simulators.dem.simulator import NumbaDEM
from simulators.packing import Material
from simulators.spec import PackingSpec, RadiusSpec
before = {d: warmup.step_loop_cached(d) for d in (2, 3)}
spec = PackingSpec(dim=2, n=12, radius=RadiusSpec("mono", 0.1), seed=4, material=Material(kn=1e7, ks=5e6, friction=0.3))
p = NumbaDEM().make_packing(spec)
print(json.dumps({"seen": seen, "cached": before, "digest": hashlib.sha256(p.positions.tobytes()).hexdigest()}))
"""


def _env(cache: Path) -> dict:
    # the run itself must not start a warm-up of its own: this test plays that part
    return {**os.environ, "NUMBA_CACHE_DIR": str(cache), "STIFFCAL_NO_WARMUP": "1", "PYTHONPATH": str(ROOT)}


def test_the_warmed_step_loop_is_loaded_not_compiled_and_changes_nothing(tmp_path):
    cache = tmp_path / "numba"
    # what ahead() starts in the background on a cold cache
    subprocess.run([sys.executable, "-m", "simulators.dem.warmup_child", "2"], env=_env(cache), cwd=ROOT,
                   check=True, timeout=600)
    out = subprocess.run([sys.executable, "-c", RUN], env=_env(cache), cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout.strip().splitlines()[-1])
    # the 2D step loop is in the cache for this machine, the 3D one is not (the two are told apart)
    assert d["cached"] == {"2": True, "3": False}
    # the run compiled the kernels the warm-up does not touch (the cache was cold for them) ...
    assert "_make_cell_pairs.<locals>._cell_pairs" in d["seen"] and "_rsa" in d["seen"]
    # ... and loaded the step loop and its force and integration kernels
    assert not {"_make_run.<locals>._run", "_pair_forces_2d", "_integrate_2d"} & set(d["seen"])
    # the same packing as this process makes with whatever kernels it has
    from simulators.dem.simulator import NumbaDEM
    from simulators.packing import Material
    from simulators.spec import PackingSpec, RadiusSpec

    spec = PackingSpec(dim=2, n=12, radius=RadiusSpec("mono", 0.1), seed=4,
                       material=Material(kn=1e7, ks=5e6, friction=0.3))
    p = NumbaDEM().make_packing(spec)
    assert d["digest"] == hashlib.sha256(p.positions.tobytes()).hexdigest()


def test_usage_error_and_switch(monkeypatch):
    from simulators.dem import warmup, warmup_child

    assert warmup_child.main(["4"]) == 2
    monkeypatch.setenv("STIFFCAL_NO_WARMUP", "1")
    monkeypatch.setattr(warmup, "_started", set())
    assert warmup.ahead(2) is None and warmup._started == set()


def test_settle_waits_for_the_background_compile():
    from simulators.dem import warmup

    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.5)"])
    warmup._running[3] = proc
    warmup.settle(3)
    assert proc.returncode == 0 and 3 not in warmup._running
    warmup.settle(3)  # nothing running: returns at once


def test_the_engine_waits_for_the_background_compile_before_stepping(monkeypatch):
    """The wait is the engine's (DEMState knows nothing of processes): a make_packing of 2D waits
    for a background process of 2D this process started, and leaves one of 3D running."""
    from simulators.dem import warmup
    from simulators.dem.simulator import NumbaDEM
    from simulators.packing import Material
    from simulators.spec import PackingSpec, RadiusSpec

    monkeypatch.setenv("STIFFCAL_NO_WARMUP", "1")  # the engine starts none of its own: these play that part
    two = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.5)"])
    three = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    warmup._running.update({2: two, 3: three})
    try:
        spec = PackingSpec(dim=2, n=12, radius=RadiusSpec("mono", 0.1), seed=4,
                           material=Material(kn=1e7, ks=5e6, friction=0.3))
        NumbaDEM().make_packing(spec)
        assert two.returncode == 0 and 2 not in warmup._running
        assert three.poll() is None and warmup._running[3] is three
    finally:
        warmup._running.pop(3, None)
        three.kill()
        three.wait()

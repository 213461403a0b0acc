"""The first run after an install: uncached kernels run their NumPy references while one
background process compiles them (ftnn.kernels.kernel, ftnn.scenario.warm)."""

import json
import os
import signal
import subprocess
import sys

PROBE = """
import json, numpy as np
from ftnn import kernels
from ftnn.kernels import checks, plant
from ftnn.plants import PinocchioPlant
from ftnn.robot import load_robot
r = load_robot("two_link_planar")
q, v = PinocchioPlant(r.model).step(0.0, np.zeros(2), np.zeros(2), np.ones(2), 1e-3)
print(json.dumps({"cold": type(checks.within).__name__ == "_Cold", "n_cold": len(kernels.COLD),
                  "within": bool(checks.within(np.array([0.5, -1.0]), 1.0)),
                  "nan": bool(checks.within(np.array([np.nan]), 1.0)),
                  "q": list(q), "pid": kernels._WARMING[0] if kernels._WARMING else None}))
"""


def _probe(cache, mode=None):
    env = {k: x for k, x in os.environ.items() if k != "FTNN_KERNELS"}
    env["NUMBA_CACHE_DIR"] = str(cache)
    if mode:
        env["FTNN_KERNELS"] = mode
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _stop(pid):
    if pid:
        try:
            os.killpg(pid, signal.SIGTERM)  # the background compiler this test started
        except ProcessLookupError:
            pass


def test_a_cold_cache_runs_the_references_and_starts_one_compiler(tmp_path):
    """Empty cache: every kernel runs its NumPy reference (the same results: a plant step
    equals the compiled one's to round-off), one background compiler is started and holds the
    lock; a second process meanwhile starts none."""
    first = _probe(tmp_path / "cache")
    try:
        assert first["cold"] and first["n_cold"] >= 20
        assert first["within"] is True and first["nan"] is False
        assert first["pid"]
        locks = list((tmp_path / "cache").rglob("ftnn-warming.lock"))
        assert len(locks) == 1
        second = _probe(tmp_path / "cache")
        assert second["cold"] and second["pid"] == 0  # the lock is held: no second compiler
    finally:
        _stop(first["pid"])
    compiled = _probe(tmp_path / "other", mode="compile")
    assert not compiled["cold"] and compiled["pid"] is None
    assert max(abs(a - b) for a, b in zip(first["q"], compiled["q"])) < 1e-15


def test_compile_now_makes_a_cold_process_run_the_compiled_kernels(tmp_path):
    """A sweep, the paper and the tests call compile_now(): from then on even an uncached
    kernel runs compiled (compiled on first use), never its reference, and child processes
    inherit the mode."""
    probe = (
        "import json, os, numpy as np\n"
        "from ftnn import kernels\n"
        "from ftnn.kernels import checks\n"
        "wrapper = checks.within\n"
        "cold = type(wrapper).__name__ == '_Cold'\n"
        "kernels.compile_now()\n"
        "ok = bool(wrapper(np.array([0.5]), 1.0))\n"
        "from ftnn.kernels import plant\n"  # a kernel that calls kernels (_box), compiled
        "lam, b, stuck = plant.solve_coulomb_box(np.eye(2), np.array([1.0, 0.1]), np.full(2, 0.5),"
        " np.ones(2, dtype=bool))\n"
        "ok = ok and bool(stuck[1]) and not bool(stuck[0])\n"
        "print(json.dumps({'cold': cold, 'ok': ok, 'compiled': len(wrapper.dispatcher.signatures),"
        " 'replaced': checks.within is wrapper.dispatcher,"
        " 'mode': os.environ['FTNN_KERNELS'], 'pid': kernels._WARMING[0] if kernels._WARMING else None}))\n")
    env = {k: x for k, x in os.environ.items() if k != "FTNN_KERNELS"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                         check=True, timeout=600)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["cold"] and got["ok"] and got["compiled"] >= 1 and got["mode"] == "compile"
    assert got["replaced"]  # kernels calling kernels see the dispatchers in their modules
    assert got["pid"] is None  # no reference ran, so no background compiler was started

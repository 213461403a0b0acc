"""The one harness: every compiled kernel against its NumPy reference (ftnn.kernels.reference).

Each kernel's cases are the arguments it really receives: recorded while controllers and plants
run (every controller with a compiled law and every network preset, boundary layer, leakage,
freeze, anti-windup; plants with and without viscous and Coulomb friction and a disturbance, on
revolute and continuous joints; lockstep batches), plus generated ones where a kernel is called
from one place only. Each case runs the kernel and the reference on their own copies of the
same arguments; the return values and every array argument afterwards (the in-place updates)
must agree to round-off.
"""

import copy
import itertools
from pathlib import Path

import numpy as np
import pytest

from ftnn import kernels
from ftnn.controllers import make_controller
from ftnn.kernels import law as law_module
from ftnn.kernels import plant as plant_module
from ftnn.kernels.reference import REFERENCES
from ftnn.model.friction import Friction
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import SinusoidalDisturbance, StepDisturbance
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, build
from ftnn.simulation import simulate, simulate_batch

# closed loops from an offset start command beyond the fixtures' URDF effort limits (tested
# in test_effort.py); the warning is not what these tests are about
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

RTOL = 1e-11  # relative to the largest entry of each compared array

#: Controllers of the law cases: (robot fixture, controller, parameters).
LAW_CASES = [
    ("panda", "nnftc", {}),
    ("panda", "nnftc", {"network": "paper", "boundary": "paper"}),
    ("panda", "nnftc", {"boundary": "none", "leakage": 2.0, "input": "error"}),
    ("panda", "nnftc", {"input": "state", "nodes": 3, "freeze_after": 0.004}),
    ("panda", "nnftc", {"boundary": "linear"}),
    ("panda", "ftc", {}),
    ("two_link", "nnftc", {"network": "state-grid", "Delta": 3e-4}),
    ("two_link", "nnftc", {"effort_limit": [0.5, 0.05]}),
    ("pendulum_continuous", "nnftc", {}),
    ("pendulum_continuous", "ftc", {}),
]

#: The robot mixing units (rail m, shoulder rad, quill m, wrist rad): the robust term's norms
#: and boundary layers per unit group.
GANTRY_CASES = [("nnftc", {}), ("nnftc", {"boundary": "paper", "k3": (20.0, 3.0, 50.0, 7.0)}),
                ("nnftc", {"boundary": "none"}), ("ftc", {"k3": (20.0, 3.0, 50.0, 7.0)})]


def _gantry_law_calls(monkeypatch, rng):
    """law() as the controllers call it on the gantry, at states near a reference (both units'
    z in and out of their boundary layers)."""
    gantry = load_robot(str(Path(__file__).parent / "fixtures" / "units_gantry.urdf"))
    traj = Sinusoid(amplitude=np.array([0.2, 0.5, 0.1, 0.5]), omega=1.0, offset=np.zeros(4))
    calls = []
    _record(monkeypatch, law_module, "law", calls)
    for name, params in GANTRY_CASES:
        c = make_controller(name, perturb(gantry.model, 0.2, seed=1), **params)
        if hasattr(c, "plan"):
            c.plan(traj, 1.0)
        for k in range(6):
            t = 1e-3 * k
            scale = 10.0 ** -(k % 3 * 2)  # errors of 1, 1e-2 and 1e-4 (inside the layers)
            ref = TrajectoryPoint(*traj.evaluate(t))
            c.compute(t, ref.q + scale * 0.01 * rng.standard_normal(4),
                      ref.v + scale * rng.standard_normal(4), ref)
    monkeypatch.undo()
    return calls


def _same(got, want, what):
    if isinstance(want, tuple):
        assert isinstance(got, tuple) and len(got) == len(want), what
        for i, (g, w) in enumerate(zip(got, want)):
            _same(g, w, f"{what}[{i}]")
    elif isinstance(want, np.ndarray) and want.dtype == bool:
        np.testing.assert_array_equal(got, want, err_msg=what)
    elif isinstance(want, (np.ndarray, float, int, np.floating)):
        want, got = np.asarray(want, dtype=float), np.asarray(got, dtype=float)
        finite = np.isfinite(want)
        np.testing.assert_array_equal(got[~finite], want[~finite], err_msg=what)  # inf, NaN alike
        scale = max(1.0, float(np.max(np.abs(want[finite]), initial=0.0)))
        np.testing.assert_allclose(got[finite], want[finite], rtol=0, atol=RTOL * scale,
                                   err_msg=what)
    else:
        assert got == want, what


def _record(monkeypatch, module, name, sink, limit=40):
    """Replace ``module.name`` by a wrapper that keeps copies of its first ``limit`` calls."""
    original = getattr(module, name)

    def recording(*args):
        if len(sink) < limit:
            sink.append(copy.deepcopy(args))
        return original(*args)

    monkeypatch.setattr(module, name, recording)


def _law_calls(request, monkeypatch, robot, name, params):
    robot = request.getfixturevalue(robot)
    params = dict(params)
    limit = params.pop("effort_limit", None)
    c = make_controller(name, perturb(robot.model, 0.2, seed=1), effort_limit=limit, **params)
    nv = robot.nv
    traj = Sinusoid(amplitude=np.full(nv, 0.4), omega=np.linspace(1.0, 3.0, nv),
                    offset=robot.home() + np.linspace(-0.3, 0.3, nv))  # within the limits
    plant = PinocchioPlant(robot.model, friction=Friction.create(nv, viscous=0.1, coulomb=0.2))
    calls = []
    _record(monkeypatch, law_module, "law", calls)
    q0 = robot.configuration(traj.evaluate(0.0)[0] + 0.05)
    simulate(plant, c, traj, 0.02, q0=q0, v0=np.full(nv, 0.3))
    monkeypatch.undo()
    return calls


def _plant_calls(monkeypatch, robot, kernel):
    nv = robot.nv
    calls = []
    _record(monkeypatch, plant_module, kernel, calls)
    frictions = (Friction.create(nv, viscous=0.3), Friction.create(nv, viscous=0.2, coulomb=2.0))
    disturbances = (SinusoidalDisturbance(np.full(nv, 0.5), 10.0, np.linspace(0, 1, nv)),
                    StepDisturbance(np.full(nv, 0.5), t_start=0.01))  # rk4_load_sine, rk4_load
    for friction, disturbance in itertools.product(frictions, disturbances):
        plant = PinocchioPlant(robot.model, friction=friction, disturbance=disturbance)
        q, v = robot.configuration(robot.home() + 0.3), np.linspace(-1.0, 1.0, nv)
        for k in range(30):  # joints reverse and stick under the alternating torque
            q, v = plant.step(k * 1e-3, q, v, np.full(nv, 3.0 * (-1) ** (k // 10)), 1e-3)
    monkeypatch.undo()
    return calls


def _batch_calls(monkeypatch, names, controller="nnftc", **keys):
    calls = {name: [] for name in names}
    for name in names:
        module = law_module if name in ("law_batch", "windup_batch") else plant_module
        _record(monkeypatch, module, name, calls[name])
    setups = [build(Scenario(robot="panda", controller=controller, duration=0.02, perturb=0.2,
                             seed=s, friction="explicit", viscous=0.2, coulomb=0.5, **keys))
              for s in range(3)]
    simulate_batch([s.plant for s in setups], [s.controller for s in setups], setups[0].reference,
                   0.02, q0=np.stack([s.q0 for s in setups]), v0=np.stack([s.v0 for s in setups]))
    monkeypatch.undo()
    return calls


def _generated(kernel, rng):
    """Cases of the kernels compared on arguments made here."""
    if kernel == "predict_friction":  # random SPD K⁻¹, half the joints at rest, with/without fc
        out = []
        for n in (1, 3, 7):
            for coulomb in (True, False):
                for _ in range(4):
                    a = rng.standard_normal((n, n))
                    k_inv = a @ a.T + 0.1 * np.eye(n)
                    k_inv[np.tril_indices(n, -1)] = np.nan  # only the upper triangle is read
                    v = rng.standard_normal(n) * (rng.random(n) < 0.5)
                    fc = rng.random(n) * 2.0 * coulomb
                    out.append((k_inv, v, 1e3 * rng.standard_normal(n), 10.0 * rng.random(n), fc,
                                fc > 0, 1e-3, coulomb, np.empty(n)))
        return out
    if kernel == "solve_coulomb_box":
        out = []
        for n in (1, 3, 7):
            for _ in range(10):
                m = rng.standard_normal((n, n))
                a = m @ m.T + n * np.eye(n)
                fc = np.abs(rng.standard_normal(n)) * (rng.random(n) < 0.8)
                out.append((a, rng.standard_normal(n) * 2.0, fc, fc > 0))
        return out
    if kernel == "sine_values":
        return [(rng.standard_normal(n), omega, rng.standard_normal(n), np.linspace(0, 2, 9))
                for n, omega in ((1, 0.0), (4, 7.0), (7, 100.0))]
    if kernel == "sine_sum_values":
        return [(rng.random(n), rng.random((c, n)) * 50, rng.random((c, n)) * 6,
                 np.linspace(0, 1, 11)) for n, c in ((1, 1), (3, 5), (7, 24))]
    if kernel in ("hard_stop", "hard_stop_rows"):  # joints beyond, on and within limits
        out = []
        for n, rows in ((1, 2), (3, 4), (7, 5)):
            lower, upper = -rng.random(n), rng.random(n)
            index = np.arange(n, dtype=float)
            for _ in range(4):
                q, v = rng.standard_normal((rows, n)), rng.standard_normal((rows, n))
                q[0, :1] = upper[:1]  # exactly on a limit: left alone
                case = (q, v) if kernel == "hard_stop_rows" else (q[0].copy(), v[0].copy())
                out.append((*case, np.stack([index, index, lower, upper])))
            # a subset of the joints bounded (a continuous joint's nq = 2 shifts q's index)
            sub = np.array([0, n - 1])[: min(n, 2)]
            q, v = rng.standard_normal((rows, n + 1)), rng.standard_normal((rows, n))
            case = (q, v) if kernel == "hard_stop_rows" else (q[0].copy(), v[0].copy())
            out.append((*case, np.stack([sub + 1.0, sub * 1.0, lower[sub], upper[sub]])))
        return out
    if kernel == "stop_impulse":  # joints on limits (some moving in, some out), coupled M⁻¹
        out = []
        for n in (1, 2, 3, 7):
            for _ in range(6):
                a = rng.standard_normal((n, n))
                minv = a @ a.T + 0.1 * np.eye(n)
                minv[np.tril_indices(n, -1)] = np.nan  # only the upper triangle is read
                lower, upper = -rng.random(n), rng.random(n)
                q, v = rng.uniform(lower, upper), rng.standard_normal(n)
                on = rng.random(n) < 0.7
                q = np.where(on, np.where(rng.random(n) < 0.5, upper, lower), q)
                index = np.arange(n, dtype=float)
                out.append((minv, q, v, np.stack([index, index, lower, upper])))
        return out
    if kernel == "within":
        return [(np.array([1.0, -2.0]), 2.0), (np.array([1.0, -2.5]), 2.0),
                (np.array([np.nan, 0.0]), 2.0), (np.array([0.0, np.inf]), 1e300),
                (np.zeros(0), 0.0)]
    if kernel == "state_within":  # each half failing alone, both, NaN, a batch's (B, n)
        ok, big, nan = np.array([1.0, -2.0]), np.array([1.0, -3.0]), np.array([np.nan, 0.0])
        return [(q, 2.5, v, 2.5) for q, v in ((ok, ok), (big, ok), (ok, big), (big, big),
                                               (nan, ok), (ok, nan))] + [
            (np.ones((3, 2)), 1.0, np.full((3, 2), 0.5), 0.4)]
    return []


def _cases(name, request, monkeypatch, rng):
    kernel = name.split(".", 1)[1]
    if kernel == "law":
        return [c for case in LAW_CASES for c in _law_calls(request, monkeypatch, *case)] + (
            _gantry_law_calls(monkeypatch, rng))
    if kernel in ("law_batch", "windup_batch"):
        calls = _batch_calls(monkeypatch, [kernel])[kernel]
        return calls + _batch_calls(monkeypatch, [kernel], controller_params={
            "network": "paper", "boundary": "paper"})[kernel]
    if kernel == "friction_rows":
        return _batch_calls(monkeypatch, [kernel], controller="computed-torque")[kernel]
    if kernel == "friction_correction":  # the manifold step's (continuous joints)
        return _plant_calls(monkeypatch, request.getfixturevalue("pendulum_continuous"), kernel)
    if kernel.startswith("rk4_"):
        return _plant_calls(monkeypatch, request.getfixturevalue("panda"), kernel)
    return _generated(kernel, rng)


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_kernel_equals_its_numpy_reference(name, request, monkeypatch, rng):
    compiled, reference = REFERENCES[name]
    cases = _cases(name, request, monkeypatch, rng)
    assert len(cases) >= 3, f"{name}: too few cases to compare"
    for i, args in enumerate(cases):
        mine, theirs = copy.deepcopy(args), copy.deepcopy(args)
        got, want = compiled(*mine), reference(*theirs)
        _same(got, want, f"{name} case {i}: result")
        for j, (a, b) in enumerate(zip(mine, theirs)):
            if isinstance(a, np.ndarray):
                _same(a, b, f"{name} case {i}: argument {j} after the call")


def test_every_kernel_has_a_reference():
    """Every compiled function of ftnn.kernels' modules (but the private helpers) is covered."""
    import inspect

    compiled = {f"{m.__name__.rsplit('.', 1)[-1]}.{n}" for m in (law_module, plant_module,
                                                                    kernels.checks)
                for n, f in vars(m).items()
                if not n.startswith("_") and hasattr(f, "py_func") and inspect.isfunction(f.py_func)}
    assert compiled == set(REFERENCES)

"""Issue 30: the robot × controller table of docs/robots_table.md, checked on a subset.

``tools/robots_table.py`` runs every example-robot-data robot that loads with the six
controllers; here three kinds of robot of the table (a hobby arm, a legged robot held fixed, a
robot arm with URDF friction) run the table's scenario (30 % model error, URDF friction, the
scaled sine disturbance) for 1.5 s, and the bare defaults of ``ftnn run``: every run ends ok,
NNFTC below 1e-2 rad and FTC below 5e-2 rad after 1 s, and the default run's command within the
URDF effort limits. The light robot of the issue (the Allegro hand, exact model, no friction)
runs its command's scenario.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SUBSET = ("so101", "solo8", "ur3_gripper")
CONTROLLERS = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")


def _tool():
    spec = importlib.util.spec_from_file_location("robots_table", ROOT / "tools" / "robots_table.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TABLE = _tool()


@pytest.mark.slow
@pytest.mark.parametrize("robot", SUBSET)
def test_every_controller_tracks_the_tables_scenario_within_the_effort_limits(robot):
    rows = {c: TABLE.run_one((robot, False, c, 1.5, False)) for c in CONTROLLERS}
    assert all(r["status"] == "ok" for r in rows.values()), {c: r["status"] for c, r in rows.items()}
    assert rows["nnftc"]["rms"] < TABLE.NNFTC_TARGET, rows["nnftc"]
    assert rows["ftc"]["rms"] < TABLE.FTC_TARGET, rows["ftc"]
    bare = TABLE.run_one((robot, False, "computed-torque", 1.5, True))  # the linear loop: the
    assert bare["status"] == "ok" and bare["effort"] <= 1.0, bare  # largest command at the start


def test_the_table_counts_what_it_says():
    """The summary lines count robots, not runs, against the thresholds the page names."""
    rows = [{"robot": "a", "controller": c, "status": "ok", "rms": 1e-3, "effort": 0.5}
            for c in CONTROLLERS]
    rows += [{"robot": "b", "controller": c, "status": "ok", "rms": 2e-2, "effort": 1.5}
             for c in CONTROLLERS]
    rows[6]["status"], rows[6]["rms"] = "diverged at 0.1 s", None  # b's nnftc
    c = TABLE._counts(rows, ["a", "b"])
    assert c == {"robots": 2, "nnftc": 1, "ftc": 2, "all_ok": 1, "limited": 2, "within": 1,
                 "unheld": 0}
    text = TABLE.render(rows, rows)
    assert "| b | " in text and "diverged at 0.1 s → diverged at 0.1 s" in text
    assert "cannot hold" not in text
    for r in rows[6:]:  # b's header: it cannot hold its own weight, counted as such
        r["unheld"] = True
    assert TABLE._counts(rows, ["a", "b"])["unheld"] == 1
    assert "(1 of which cannot hold their own weight within them" in TABLE.render(rows, rows)


def test_the_light_hand_of_the_issue_tracks_with_every_controller():
    """``ftnn compare --robot allegro_right_hand --repair-inertia --friction none --perturb 0``:
    NNFTC diverged at 0.084 s and FTC chattered before issue 30 (δ was set by a URDF damping
    the plant did not have)."""
    import warnings

    from ftnn.analysis import metrics
    from ftnn.errors import UrdfRepairWarning
    from ftnn.scenario import Scenario, run

    for controller in CONTROLLERS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UrdfRepairWarning)  # the hand's four tensors
            res = run(Scenario(robot="allegro_right_hand", repair_inertia=True, friction="none",
                               perturb=0.0, controller=controller, duration=1.2))
        assert res.status == "ok"
        rms = metrics.rms_error(res, 1.0).max()
        assert rms < (1e-5 if controller in ("nnftc", "ftc") else 1e-3), (controller, rms)


@pytest.mark.slow
def test_the_reduced_icub_holds_with_every_controller():
    """The reduced iCub (loaded with repair_inertia: its head tensor is not positive definite)
    diverged within 7 ms under all six controllers before the plant's damping split looked at
    the modes its joints share (tests/test_plant.py): every run of the table's scenario now ends
    ok, NNFTC below 1e-2 rad."""
    rows = {c: TABLE.run_one(("icub_reduced", True, c, 1.5, False)) for c in CONTROLLERS}
    assert all(r["status"] == "ok" for r in rows.values()), {c: r["status"] for c, r in rows.items()}
    assert rows["nnftc"]["rms"] < TABLE.NNFTC_TARGET, rows["nnftc"]
    assert all(r["effort"] <= 1.0 for r in rows.values()), {c: r["effort"] for c, r in rows.items()}


@pytest.mark.slow
@pytest.mark.parametrize("bare", [False, True], ids=["issue scenario", "bare defaults"])
def test_the_allegro_hand_with_its_urdf_friction_holds_within_its_limits(bare):
    """The Allegro hand's URDF gives 5–12 N·m of Coulomb friction and 3–10 N·m·s/rad of damping
    on fingers of 1e-5–1e-3 kg·m², against 15 N·m limits. Before issue 30's last changes NNFTC
    diverged there (the plant's 1 ms step was inaccurate: tests/test_plant.py), the other laws
    stayed stuck 0.12 rad off (no friction fed forward), and once the laws fed it forward the
    default blend asked 1.05× a limit (its budget left out the friction). Every law now ends ok,
    NNFTC below 1e-2 rad, and the commands within the limits."""
    rows = {c: TABLE.run_one(("allegro_right_hand", True, c, 1.5, bare)) for c in CONTROLLERS}
    assert all(r["status"] == "ok" for r in rows.values()), {c: r["status"] for c, r in rows.items()}
    assert rows["nnftc"]["rms"] < TABLE.NNFTC_TARGET, rows["nnftc"]
    assert rows["ftc"]["rms"] < TABLE.FTC_TARGET, rows["ftc"]
    assert all(r["effort"] <= 1.0 for r in rows.values()), {c: r["effort"] for c, r in rows.items()}

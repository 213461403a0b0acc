"""Units per joint type (``ftnn.model.units``): a prismatic joint's quantities in m and N everywhere
(terminal tables, table.md/csv, JSON ``units``, figure axes, sweep summaries), no printed sum
adding m to rad, and a revolute robot's compare table unchanged in form.

The robot mixing joint types is tests/fixtures/units_gantry.urdf: rail (prismatic), shoulder
(revolute), quill (prismatic), wrist (revolute).
"""

import csv
import io
import json
import os
import re
from pathlib import Path

import matplotlib.figure
import numpy as np
import pinocchio as pin
import pytest

from ftnn.analysis import metrics
from ftnn.analysis.tables import compare_table, scenario_words
from ftnn.cli import main
from ftnn.errors import ParameterError
from ftnn.model.units import METRIC_UNITS, JointUnits, coordinate_units
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, build, run
from ftnn.simulation import SimulationResult
from ftnn.sweep import summarize, summary_markdown

pytestmark = pytest.mark.filterwarnings("ignore::ftnn.errors.EffortLimitWarning")

GANTRY = str(Path(__file__).parent / "fixtures" / "units_gantry.urdf")
JOINTS = ["rail", "shoulder", "quill", "wrist"]
POSITION = ["m", "rad", "m", "rad"]
LINEAR, ANGULAR = [0, 2], [1, 3]
#: Flags of a short, disturbed run on the gantry.
SHORT = ["--robot", GANTRY, "--duration", "0.3", "--perturb", "0.2", "--disturbance", "sine",
         "--disturbance-amplitude", "0.5"]


@pytest.fixture
def axis_labels(monkeypatch):
    """The y-axis labels of every figure saved meanwhile: file name → labels, read off the
    Axes when the figure is saved."""
    seen: dict[str, list[str]] = {}
    save = matplotlib.figure.Figure.savefig

    def record(fig, target, *args, **kwargs):
        # ftnn writes through a temporary file beside the target: .NAME.png.XXXX.tmp
        where = os.readlink(f"/proc/self/fd/{target.fileno()}")
        name = Path(where).name.lstrip(".").split(".png")[0] + ".png"
        seen[name] = [ax.get_ylabel() for ax in fig.axes]
        return save(fig, target, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    return seen


def test_units_follow_pinocchio_joint_types():
    assert coordinate_units(load_robot(GANTRY).model) == tuple(POSITION)
    model = pin.Model()
    parent = 0
    for joint in (pin.JointModelRUBZ(), pin.JointModelPrismaticUnaligned(0.0, 0.6, 0.8),
                  pin.JointModelRevoluteUnaligned(1.0, 0.0, 0.0), pin.JointModelFreeFlyer()):
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), f"j{parent}")
    # continuous (RUBZ: nq 2, nv 1) is an angle; a free flyer's tangent: translation first
    assert coordinate_units(model) == ("rad", "m", "rad", "m", "m", "m", "rad", "rad", "rad")


def test_every_metric_unit_is_its_formula_of_position_and_effort():
    """Each index's unit from its definition (eqs. 48-50, ...), for both kinds of joint."""
    for p, f in (("rad", "N·m"), ("m", "N")):
        u = METRIC_UNITS[p]
        sq = "N²m²" if f == "N·m" else "N²"
        expected = {"position": p, "velocity": f"{p}/s", "acceleration": f"{p}/s²", "effort": f,
                    "iae": f"{p}·s", "itae": f"{p}·s²", "isv": f"{sq}s", "iae_sum": p,
                    "itae_sum": f"{p}·s", "isv_sum": sq, "rms_error": p, "max_error": p,
                    "settling_time": "s", "chattering": f"{f}/s", "max_torque": f,
                    "residual_ratio": "1"}
        assert u == expected
    assert set(METRIC_UNITS["rad"]) >= set(metrics.SUMMARY_UNITS)
    units = JointUnits(position=tuple(POSITION))
    assert units.of("rms_error") == ["m", "rad", "m", "rad"]
    assert units.of("max_torque") == ["N", "N·m", "N", "N·m"]
    assert units.groups() == {"m": LINEAR, "rad": ANGULAR} and not units.uniform
    with pytest.raises(Exception, match="'rad' or 'm'"):
        JointUnits(position=("deg",))


def test_run_json_units_and_table_per_unit(capsys):
    assert main(["run", *SHORT, "--controller", "pd-gravity", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["joints"] == JOINTS
    per_joint = [k for k, v in out["metrics"].items()
                 if isinstance(v, list) and len(v) == 4 and k != "effort_excess"]
    assert sorted(out["units"]) == sorted(per_joint)
    assert out["units"]["rms_error"] == POSITION
    assert out["units"]["max_torque"] == ["N", "N·m", "N", "N·m"]
    assert out["units"]["isv"] == ["N²s", "N²m²s", "N²s", "N²m²s"]
    assert main(["run", *SHORT, "--controller", "pd-gravity"]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert "scenario: perturb 0.2 (seed 0), friction urdf, disturbance sine (amplitude 0.5 " \
           "N or N·m by joint type, omega 10 rad/s), 0.3 s" in lines
    assert "{" not in text
    head = next(i for i, line in enumerate(lines) if line.startswith("joint "))
    # each group's unit line, then its joints
    assert lines[head + 1].split() == ["(prismatic)", "[m·s]", "[m·s²]", "[N²s]", "[m]", "[m]"]
    assert [lines[head + k].split()[0] for k in (2, 3)] == ["rail", "quill"]
    assert lines[head + 4].split() == ["(revolute)", "[rad·s]", "[rad·s²]", "[N²m²s]", "[rad]",
                                       "[rad]"]
    assert [lines[head + k].split()[0] for k in (5, 6)] == ["shoulder", "wrist"]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_compare_sums_per_unit_never_across(capsys, tmp_path, axis_labels):
    argv = ["compare", *SHORT, "--controllers", "pd-gravity,computed-torque"]
    assert main([*argv, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["units"]["iae"] == ["m·s", "rad·s", "m·s", "rad·s"]
    assert data["units"]["chattering"] == ["N/s", "N·m/s", "N/s", "N·m/s"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    heading, header, _, *rows = text.splitlines()[:7]
    assert ("disturbance sine (amplitude 0.5 N or N·m by joint type, omega 10 rad/s)" in heading
            and "{" not in heading)
    assert heading.endswith("sums over the joints of each unit (prismatic in m and revolute "
                            "in rad), never across units")
    assert "[" not in header  # no single unit heads a column of two kinds of joint
    for c, controller in enumerate(("pd-gravity", "computed-torque")):
        m = data["controllers"][c]["metrics"]
        for row, unit, joints in ((rows[2 * c], "m", LINEAR), (rows[2 * c + 1], "rad", ANGULAR)):
            cells = _cells(row)
            assert cells[:3] == [controller, "ok", f"{'prismatic' if unit == 'm' else 'revolute'}"
                                 f" ({', '.join(JOINTS[i] for i in joints)})"]
            own = METRIC_UNITS[unit]
            units = [own[k].replace("²·", "²") for k in ("iae", "itae", "isv", "rms_error",
                                                         "chattering", "max_torque")]
            values = []
            for cell, u in zip(cells[3:9], units):
                number, said = cell.split(" ")
                assert said == u
                values.append(float(number))
            iae = sum(m["iae"][i] for i in joints)
            assert values[0] == pytest.approx(iae, rel=1e-3)
            assert values[0] != pytest.approx(sum(m["iae"]), rel=1e-3)  # not the mixed sum
            assert values[3] == pytest.approx(np.sqrt(np.mean(np.square(
                [m["rms_error"][i] for i in joints]))), rel=5e-3)
            assert values[5] == pytest.approx(max(m["max_torque"][i] for i in joints), rel=1e-3)
    out = tmp_path / "out"
    md = (out / "table.md").read_text().splitlines()
    assert _cells(md[0])[2:5] == ["IAE", "ITAE", "ISV"]
    for line in md[2:]:
        cells = _cells(line)
        unit = POSITION[JOINTS.index(cells[1])]
        assert cells[2].endswith(f" {METRIC_UNITS[unit]['iae']}")
        assert cells[-1].endswith(f" {METRIC_UNITS[unit]['max_torque']}")
    table = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert {r["joint"]: (r["IAE unit"], r["max abs τ unit"], r["RMS e after settle unit"])
            for r in table} == {"rail": ("m·s", "N", "m"), "shoulder": ("rad·s", "N·m", "rad"),
                                "quill": ("m·s", "N", "m"), "wrist": ("rad·s", "N·m", "rad")}
    assert float(table[0]["IAE"]) == pytest.approx(data["controllers"][0]["metrics"]["iae"][0],
                                                   rel=1e-9)
    # the figures' axes, read off the Axes: each joint's own unit (two columns of panels)
    for name, quantity in (("error.png", "e [{}]"), ("torque.png", "τ [{}]")):
        labels = [lab for lab in axis_labels[name] if lab]
        units = POSITION if name == "error.png" else ["N", "N·m", "N", "N·m"]
        assert labels == [f"{j}\n{quantity.format(u)}" for j, u in zip(JOINTS, units)]


def test_network_figure_axes_in_each_joints_acceleration(capsys, tmp_path, axis_labels):
    png = tmp_path / "net.png"
    assert main(["run", *SHORT, "--controller", "nnftc", "--network-plot", str(png)]) == 0
    assert axis_labels["net.png"][:4] == [f"{j}\n[{u}/s²]" for j, u in zip(JOINTS, POSITION)]


def test_network_residual_is_given_per_unit_never_over_m_and_rad_together(
        capsys, tmp_path, monkeypatch):
    """RMS(w − ŵ)/RMS(w) over the joints of each unit (by hand from the saved run's w, ŵ), in
    the JSON, the terminal line and the network figure's title; no ratio over all joints."""
    run = tmp_path / "nn.npz"
    titles = []
    save = matplotlib.figure.Figure.savefig

    def record(fig, *args, **kwargs):
        titles.append(fig._suptitle.get_text())
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    argv = ["run", *SHORT, "--controller", "nnftc", "--save", str(run)]
    assert main([*argv, "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert "residual_ratio_all" not in m and sorted(m["residual_ratio_by_unit"]) == ["m", "rad"]
    res = SimulationResult.load(run)
    d, window = res.diagnostics, metrics.residual_window(res)
    k = res.t >= res.t[-1] - window - 1e-12
    r = d["w"][k] - d["w_hat"][k]
    by_hand = {u: float(np.sqrt(np.mean(r[:, idx] ** 2) / np.mean(d["w"][k][:, idx] ** 2)))
               for u, idx in (("m", LINEAR), ("rad", ANGULAR))}
    for u in by_hand:
        assert m["residual_ratio_by_unit"][u] == pytest.approx(by_hand[u], rel=1e-9)
    # the units' ratios differ, so one over all joints would misstate at least one of them
    assert abs(by_hand["m"] - by_hand["rad"]) > 0.1 * max(by_hand.values())
    assert main([*argv, "--network-plot", str(tmp_path / "net.png")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("network:"))
    assert (f"= {by_hand['m']:.3g} over the prismatic joints, {by_hand['rad']:.3g} over the "
            f"revolute joints, over the last {window:g} s") in line
    assert titles[-1].endswith(f"RMS(w − ŵ)/RMS(w) = {by_hand['m']:.3g} prismatic, "
                               f"{by_hand['rad']:.3g} revolute (last {window:g} s)")


def test_network_residual_by_unit_by_hand():
    """Per unit, the ratio over that unit's joints; one entry (the whole ratio) if uniform."""
    class Result:
        steps = 4
        duration = 4.0
        t = np.arange(5.0)
        joint_names = ("x", "q", "z")
        provenance = {"joint_units": ["m", "rad", "m"]}
        diagnostics = {"w": np.array([[1.0, 2.0, 3.0]] * 5),
                       "w_hat": np.array([[0.5, 2.0, 3.0]] * 5)}

    by_unit = metrics.network_residual_by_unit(Result(), last=2.0)
    assert by_unit == pytest.approx({"m": np.sqrt(0.25 / 10), "rad": 0.0})
    _, whole = metrics.network_residual(Result(), last=2.0)
    uniform = metrics.network_residual_by_unit(Result(), JointUnits(position=("rad",) * 3), 2.0)
    assert uniform == {"rad": whole}


def test_compare_heads_its_rms_column_with_the_window_used(capsys, tmp_path):
    """--settle 1 on a 0.3 s run starts the window at 0.15 s (half the run): the header says so,
    and the RMS in the row is that window's; saved runs of other lengths give the range."""
    assert main(["compare", *SHORT, "--controllers", "pd-gravity", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["controllers"][0]["metrics"]
    assert main(["compare", *SHORT, "--controllers", "pd-gravity"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "| RMS e after 0.15 s |" in lines[1] and "after 1 s" not in "\n".join(lines)
    rms = float(_cells(lines[3])[6].split()[0])
    assert rms == pytest.approx(np.sqrt(np.mean(np.square([m["rms_error"][i] for i in LINEAR]))),
                                rel=5e-3)
    assert main(["compare", *SHORT, "--controllers", "pd-gravity", "--settle", "0.1"]) == 0
    assert "| RMS e after 0.1 s |" in capsys.readouterr().out.splitlines()[1]
    files = []
    for duration in ("0.3", "0.2"):
        files.append(str(tmp_path / f"run{duration}.npz"))
        assert main(["run", *SHORT, "--duration", duration, "--controller", "pd-gravity",
                     "--save", files[-1], "--json"]) == 0
    capsys.readouterr()
    assert main(["compare", *files]) == 0
    assert "| RMS e after 0.1–0.15 s |" in capsys.readouterr().out.splitlines()[1]


@pytest.mark.parametrize("command", ["run", "compare", "sweep"])
def test_help_gives_the_prismatic_unit_beside_the_revolute_one(command):
    """Every flag in joint units says both: N·m and N, rad and m, N·m·s/rad and N·s/m."""
    import argparse

    from ftnn.cli.main import parser

    sub = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.option_strings[0]: a.help or "" for a in sub.choices[command]._actions
             if a.option_strings}
    pairs = {"--viscous": "[N·m·s/rad; N·s/m on a prismatic joint]",
             "--coulomb": "[N·m; N on a prismatic joint]",
             "--disturbance-amplitude": "[N·m; N on a prismatic joint]",
             "--initial-offset": "[rad; m on a prismatic joint]",
             "--encoder-resolution": "[rad; m on a prismatic joint]",
             "--position-noise": "[rad; m on a prismatic joint]"}
    shown = {flag: said for flag, said in pairs.items() if flag in helps}
    assert "--disturbance-amplitude" in shown
    for flag, said in shown.items():
        assert said in helps[flag], flag
    revolute_only = [f for f, h in helps.items()
                     if re.search(r"\[(N·m|rad|N·m·s/rad)\]", h)]
    assert not revolute_only


def test_saved_runs_compare_per_unit(capsys, tmp_path):
    files = []
    for controller in ("pd-gravity", "computed-torque"):
        files.append(str(tmp_path / f"{controller}.npz"))
        assert main(["run", *SHORT, "--controller", controller, "--save", files[-1],
                     "--json"]) == 0
    capsys.readouterr()
    assert main(["compare", *files]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("never across units")
    assert [_cells(line)[2] for line in lines[3:7]] == [
        "prismatic (rail, quill)", "revolute (shoulder, wrist)"] * 2
    assert main(["compare", *files, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["units"]["rms_error"] == POSITION


def _old_compare_row(r):
    """The row ftnn compare printed before units per joint type (kept here to pin the form)."""
    m = r["metrics"]
    rms = float(np.sqrt(np.mean(np.square(m["rms_error"]))))
    return (f"| {r['controller']} | ok | {sum(m['iae']):.4g} | {sum(m['itae']):.4g} | "
            f"{sum(m['isv']):.4g} | {rms:.3g} | {sum(m['chattering']):.4g} | "
            f"{max(m['max_torque']):.4g} | {r['us_per_step']:.0f} |")


def test_revolute_robot_compare_unchanged_in_form(capsys):
    assert main(["compare", "--robot", "two_link_planar", "--duration", "0.2", "--controllers",
                 "pd-gravity,fidc,nnftc", "--disturbance", "sine", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["controllers"]
    for r in rows:
        # in the JSON the summary is a plain dict: give it the joint names as metrics.summary does
        r["metrics"] = metrics.Summary(r["metrics"], joints=("joint1", "joint2"))
    text = compare_table("heading; sums over joints", rows, 1.0)
    lines = text.splitlines()
    assert lines[1] == ("| controller | status | IAE [rad·s] | ITAE [rad·s²] | ISV [N²m²s] | "
                        "RMS e after 1 s [rad] | chattering [N·m/s] | max abs τ [N·m] | µs/step |")
    assert lines[3:6] == [_old_compare_row(r) for r in rows]
    # the same rows from the joints' units of the model give the same text
    units = JointUnits.of_model(load_robot("two_link_planar").model)
    assert units.uniform and compare_table("heading; sums over joints", rows, 1.0, units) == text


def test_summary_repr_gives_each_value_its_unit():
    s = metrics.Summary({"iae": [1.0, 2.0], "max_torque": [3.0, 4.0], "sensors": "exact"},
                        joints=("rail", "shoulder"), units=JointUnits(position=("m", "rad")))
    text = repr(s)
    assert "1 m·s" in text and "2 rad·s" in text and "3 N" in text and "4 N·m" in text
    assert "[rad·s]" not in text
    assert "iae [rad·s]" in repr(metrics.Summary({"iae": [1.0]}, joints=("j",)))


def test_scenario_words():
    units = JointUnits(position=("rad", "rad"))
    s = Scenario(robot="two_link_planar", perturb=0.3, seed=4, friction="none",
                 disturbance={"type": "sine", "amplitude": [0.2, 0.1], "omega": 10}, duration=2)
    assert scenario_words(s, units) == ("perturb 0.3 (seed 4), friction none, disturbance sine "
                                        "(amplitude [0.2, 0.1] N·m, omega 10 rad/s), 2 s")
    assert scenario_words(Scenario(robot="two_link_planar", perturb=0), units) == (
        "perturb 0, friction urdf, no disturbance, 5 s")
    assert scenario_words(Scenario(robot="two_link_planar"), units).startswith(
        "perturb 0.2 (seed 0), ")  # the default: a nominal model 20 % off
    noise = Scenario(robot="two_link_planar", disturbance={"type": "noise", "std": 0.1})
    assert "disturbance noise (std 0.1 N or N·m by joint type, cutoff_hz 5 Hz)" in scenario_words(
        noise, JointUnits(position=("m", "rad")))


def test_scenario_words_say_every_setting_that_is_not_the_default():
    """The reviewer's header: a step disturbance left at its defaults, explicit Coulomb
    friction, saturation and a controller parameter are each said, in the joints' units."""
    from ftnn.plants.disturbances import StepDisturbance

    mixed = JointUnits(position=("m", "rad"))
    s = Scenario(robot="two_link_planar", friction="explicit", coulomb=0.5,
                 disturbance={"type": "step"}, saturate=True, controller_params={"k3": 5},
                 position_limits="stop", initial_offset=0.05, duration=1)
    words = scenario_words(s, mixed)
    assert words == ("perturb 0.2 (seed 0), friction explicit (viscous from the URDF, coulomb 0.5 "
                     "N or N·m by joint type), disturbance step (amplitude 0.1 N or N·m by joint "
                     f"type, t_start {StepDisturbance.t_start:g} s), controller k3 = 5, effort "
                     "clipped at the URDF limits, initial offset 0.05 m or rad by joint type, "
                     "position limits stop, 1 s")
    viscous = scenario_words(s.replace(viscous=[0.1, 0.2], coulomb=None, saturate=False,
                                       controller_params={}, position_limits="warn",
                                       initial_offset=None, disturbance={"type": "none"}), mixed)
    assert viscous == ("perturb 0.2 (seed 0), friction explicit (viscous [0.1, 0.2] N·s/m or "
                       "N·m·s/rad by joint type, coulomb from the URDF), no disturbance, 1 s")
    assert "N·m·s/rad" in scenario_words(s.replace(viscous=0.1), JointUnits(position=("rad",) * 2))
    # the defaults say nothing more
    plain = scenario_words(Scenario(robot="two_link_planar"), JointUnits(position=("rad",) * 2))
    assert plain == "perturb 0.2 (seed 0), friction urdf, no disturbance, 5 s"


def _rows(values):
    return [{"controller": "a", "perturb": 0.0, "amplitude": None, "status": "ok", "seed": i,
             "iae": v, "rms_error": v} for i, v in enumerate(values)]


def test_summary_says_identical_runs_are_one_value():
    (same,) = summarize(_rows([0.5, 0.5, 0.5]))
    (spread,) = summarize(_rows([0.5, 0.5, 0.7]))
    (alone,) = summarize(_rows([0.5]))
    assert same["identical"] and not spread["identical"] and not alone["identical"]
    text = summary_markdown([same, spread], metrics=("iae",), units={"iae": "rad·s"})
    row_same, row_spread = text.splitlines()[2:]
    assert "0.5 (identical)" in row_same and "±" not in row_same
    assert "±" in row_spread and "iae [rad·s] mean ± std (worst)" in text


def _sweep(tmp_path, name, *flags):
    out = tmp_path / name
    assert main(["sweep", "--controllers", "computed-torque", "--seeds", "2", "--duration",
                 "0.1", "--workers", "1", "--no-bare", "--out", str(out), *flags]) == 0
    return out


def test_sweep_at_perturbation_0_identical_only_where_nothing_random_differs(tmp_path, capsys):
    quiet = _sweep(tmp_path, "quiet", "--robot", "two_link_planar", "--perturb", "0,0.3")
    summary = json.loads((quiet / "sweep.json").read_text())["summary"]
    assert [e["identical"] for e in summary] == [True, False]
    runs = list(csv.DictReader((quiet / "runs.csv").open()))
    assert runs[0]["iae [rad·s]"] == runs[1]["iae [rad·s]"] != runs[2]["iae [rad·s]"]
    text = capsys.readouterr().out
    assert "(identical)" in text and "1 of 2 groups: every seed gave the same run" in text
    # noise seeded by the run's seed: at perturbation 0 the runs differ, a real sample
    noisy = _sweep(tmp_path, "noisy", "--robot", "two_link_planar", "--perturb", "0",
                   "--disturbance", "noise")
    (entry,) = json.loads((noisy / "sweep.json").read_text())["summary"]
    assert not entry["identical"] and entry["iae_std"] > 0
    assert "(identical)" not in capsys.readouterr().out


def test_sweep_of_a_mixed_robot_is_per_unit(tmp_path, capsys, axis_labels):
    out = _sweep(tmp_path, "gantry", "--robot", GANTRY, "--perturb", "0.2")
    text = capsys.readouterr().out
    assert "iae_prismatic [m·s] mean ± std (worst)" in text
    assert "iae_revolute [rad·s] mean ± std (worst)" in text
    assert not re.search(r"\| iae \[", text) and "amplitude [N or N·m]" in text
    data = json.loads((out / "sweep.json").read_text())
    assert data["units"]["max_torque_prismatic"] == "N"
    assert data["units"]["isv_revolute"] == "N²m²s"
    assert "iae" not in data["runs"][0] and "iae_prismatic" in data["runs"][0]
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert "rms_error_prismatic [m]" in header and "rms_error_revolute [rad]" in header
    assert not any(h.startswith("rms_error ") for h in header)
    assert "amplitude [N or N·m]" in header and "diverged_at [s]" in header
    # every metric column and statistic carries its unit, as sweep.json's units say
    summary = next(csv.reader((out / "summary.csv").open()))
    for column, unit in data["units"].items():
        assert f"{column} [{unit}]" in header
        assert all(f"{column}_{stat} [{unit}]" in summary for stat in ("mean", "std", "worst"))
    assert [h for h in summary if h.endswith("_mean") or h.endswith("_worst")] == []
    values = list(csv.DictReader((out / "runs.csv").open()))
    assert float(values[0]["rms_error_prismatic [m]"]) == pytest.approx(
        data["runs"][0]["rms_error_prismatic"])
    labels = axis_labels["robustness.png"]
    assert "RMS error of the prismatic joints after the settling window [m]" in labels
    assert "IAE, summed over the revolute joints [rad·s]" in labels


def test_settling_line_gives_its_bands_in_the_joints_units():
    from ftnn.analysis.tables import settling_line

    report = {"bound_s": 0.3, "tol_e": 1e-3, "tol_z": 3e-3, "settling_e_s": [0.1, float("inf")],
              "settling_z_s": [0.2, 0.4]}
    mixed = settling_line(report, JointUnits(position=("m", "rad")))
    assert "e within 0.001 m (prismatic joints), 0.001 rad (revolute joints) after 0.1 s, never" in mixed
    assert "z within 0.003 m/s (prismatic joints), 0.003 rad/s (revolute joints) after 0.2 s, 0.4 s" in mixed
    assert "e within 0.001 rad after" in settling_line(report)
    assert "e within 0.001 m after" in settling_line(report, JointUnits(position=("m", "m")))
    by_unit = {**report, "tol_e_by_unit": {"rad": 2e-3, "m": 5e-4}, "tol_z_by_unit": {"rad": 1e-2, "m": 4e-3}}
    line = settling_line(by_unit, JointUnits(position=("m", "rad")))
    assert "e within 0.002 rad (revolute joints), 0.0005 m (prismatic joints) after" in line
    assert "z within 0.01 rad/s (revolute joints), 0.004 m/s (prismatic joints) after" in line


def test_settling_bands_are_per_unit_on_the_gantry():
    """Each joint settles into its own unit's band: the rail and the quill in m, the shoulder
    and the wrist in rad; a band for one unit only is refused, naming the joints left out."""
    result = run(Scenario(robot=GANTRY, controller="nnftc", duration=0.4, initial_offset=0.02))
    units = JointUnits.of_result(result)
    np.testing.assert_array_equal(metrics.bands({"m": 1e-4, "rad": 1e-2}, units), [1e-4, 1e-2, 1e-4, 1e-2])
    tight_rail = metrics.summary(result, settle=0.2, tol={"m": 1e-6, "rad": 1e-2})["settling_time"]
    loose = metrics.summary(result, settle=0.2, tol={"m": 1e-2, "rad": 1e-2})["settling_time"]
    for i, band in enumerate((1e-6, 1e-2, 1e-6, 1e-2)):  # by hand: the last sample outside
        outside = np.flatnonzero(np.abs(result.error[:, i]) > band)
        expected = result.t[0] if outside.size == 0 else (
            np.inf if outside[-1] == len(result.t) - 1 else result.t[outside[-1] + 1])
        assert tight_rail[i] == expected
    assert tight_rail[1] == loose[1] and tight_rail[3] == loose[3]  # revolute: same band
    assert tight_rail[0] > loose[0]  # the rail must come 1e4 times closer
    c = build(Scenario(robot=GANTRY, controller="nnftc")).controller
    report = metrics.settling_report(result, c.k1, c.k2, c.alpha)
    assert report["tol_e_by_unit"] == {"m": 1e-3, "rad": 1e-3} and "tol_e" not in report
    assert report["tol_z_by_unit"] == {"m": 3e-3, "rad": 3e-3}
    with pytest.raises(ParameterError, match=re.escape(
            "settling band: no value for the prismatic joints (unit m); got bands for ['rad']")):
        metrics.summary(result, settle=0.2, tol={"rad": 1e-3})
    with pytest.raises(ParameterError, match=re.escape(
            "settling band of the prismatic joints must be a number ≥ 0 [m], got -0.001")):
        metrics.bands({"rad": 1e-3, "m": -1e-3}, units)


def test_sensor_description_gives_the_joints_units():
    from ftnn.plants.sensors import SensorModel

    sensors = SensorModel(encoder_resolution=1e-5, position_noise=1e-4)
    assert sensors.describe().startswith("encoder 1e-05 rad, noise σ 0.0001 rad")
    assert sensors.describe(("m", "rad", "m")).startswith("encoder 1e-05 m or rad, noise σ 0.0001 m or rad")

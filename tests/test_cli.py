import json

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.simulation import ARRAYS


def test_run_json_on_panda(capsys, tmp_path):
    out_file = tmp_path / "r.npz"
    code = main(["run", "--robot", "panda", "--controller", "computed-torque", "--duration", "0.3",
                 "--perturb", "0.2", "--json", "--save", str(out_file)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "panda" and out["controller"] == "computed-torque"
    assert out["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert out["steps"] == 300 and out["sim_wall_s"] > 0
    for key in ("iae", "itae", "isv", "rms_error", "max_error"):
        assert len(out["metrics"][key]) == 7 and all(np.isfinite(out["metrics"][key]))
    data = np.load(out_file)
    assert set(ARRAYS) <= set(data.files)


def test_run_table_and_params(capsys):
    assert main(["run", "--robot", "two_link_planar", "--duration", "0.2", "--param", "kp=50",
                 "--coulomb", "0.1", "--disturbance", "sine"]) == 0
    out = capsys.readouterr().out
    assert "joint1" in out and "IAE" in out


def test_robots_and_controllers_listing(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "two_link_planar" in out and "panda" in out
    assert main(["controllers"]) == 0
    assert "computed-torque" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "--controller", "nope"], "unknown controller 'nope'; valid:"),
        (["run", "--robot", "nope_robot"], "unknown robot 'nope_robot'"),
        (["run", "--control-dt", "0.0025", "--physics-dt", "0.001"], "integer multiple"),
        (["run", "--duration", "-1"], "duration must be finite and > 0"),
        (["run", "--param", "bogus=1"], "unknown parameter(s) ['bogus']"),
    ],
)
def test_errors_are_one_line_and_exit_2(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ftnn: error: ") and words in err and "Traceback" not in err


def test_run_reports_eq23_bound_next_to_measured_settling(capsys):
    assert main(["run", "--robot", "two_link_planar", "--controller", "ftc", "--friction", "none",
                 "--duration", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ft = out["finite_time"]
    assert ft["bound_s"] > 0 and len(ft["settling_e_s"]) == 2
    assert all(t < ft["bound_s"] for t in ft["settling_e_s"])  # exact model: the theorem applies


def test_compare_table_all_controllers(capsys):
    assert main(["compare", "--robot", "two_link_planar", "--duration", "0.3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = [r["controller"] for r in out["controllers"]]
    assert names == ["nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li"]
    assert all(r["status"] == "ok" for r in out["controllers"])

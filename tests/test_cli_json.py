"""``--json`` prints one JSON object on stdout in every outcome: ok, diverged (exit 3, with the
divergence's message, time and joint) and bad input (exit 2, with the error class and message),
while stderr keeps its one-line messages."""

import json

import pytest

from ftnn.cli import main

TWO_LINK = ["--robot", "two_link_planar", "--friction", "none"]
#: A gain so large that the first torque is beyond any physical value: diverges at t = 0.
AT_ONCE = ["--controller", "pd-gravity", "--param", "kp=1e30"]
#: The paper's FIDC gains at a 2 ms control period: diverges after a few steps.
LATER = ["--nominal", "two_link_planar_estimated", "--controller", "fidc", "--control-dt",
         "0.002", "--param", "kp=1000", "--param", "kd=500"]


def one_object(text):
    """The single JSON object of ``text`` (json.loads refuses anything after it)."""
    obj = json.loads(text)
    assert isinstance(obj, dict)
    return obj


@pytest.mark.parametrize("flags, steps", [(AT_ONCE, 0), (LATER, None)], ids=["at-t0", "later"])
def test_run_json_on_a_diverged_run(capsys, flags, steps):
    assert main(["run", *TWO_LINK, "--duration", "1", *flags, "--json"]) == 3
    cap = capsys.readouterr()
    out = one_object(cap.out)
    assert out["status"] == "diverged" and out["controller"] in {"pd-gravity", "fidc"}
    fail = out["failure"]
    assert fail["error"] == "SimulationDiverged"
    assert fail["joint"] in {"joint1", "joint2"} and fail["joint"] in fail["message"]
    assert 0 <= fail["time"] < 1 and f"t = {fail['time']:.4f} s" in fail["message"]
    assert f"ftnn: {fail['message']}" in cap.err  # stderr still says it in one line
    if steps is not None:
        assert out["steps"] == steps
    else:  # the partial result's metrics are there, up to the last finite sample
        assert 0 < out["steps"] < 500 and len(out["metrics"]["iae"]) == 2


def test_compare_json_with_one_diverged_controller(capsys):
    argv = ["compare", *TWO_LINK, "--duration", "0.1", "--controllers",
            "pd-gravity,computed-torque", "--blend", "0",  # a step at t = 0
            "--param", "pd-gravity.kp=1e30", "--json"]
    assert main(argv) == 3
    out = one_object(capsys.readouterr().out)
    assert out["status"] == "diverged"
    rows = {r["controller"]: r for r in out["controllers"]}
    assert rows["computed-torque"]["status"] == "ok" and "failure" not in rows["computed-torque"]
    bad = rows["pd-gravity"]
    assert bad["status"].startswith("diverged at t = ") and bad["metrics"] == {}
    assert bad["failure"]["joint"] == "joint1" and bad["failure"]["time"] == 0.0


def test_compare_text_with_a_run_diverged_at_t0_is_a_table(capsys):
    argv = ["compare", *TWO_LINK, "--duration", "0.1", "--controllers",
            "pd-gravity,computed-torque", "--blend", "0",  # a step at t = 0
            "--param", "pd-gravity.kp=1e30"]
    assert main(argv) == 3
    out = capsys.readouterr().out
    assert "| pd-gravity | diverged at t = 0.000 s |" in out and "| computed-torque | ok |" in out


@pytest.mark.parametrize("argv, error, words", [
    (["run", "--robot", "nope_robot", "--json"], "UnknownRobotError", "unknown robot 'nope_robot'"),
    (["run", "--json", "--duration", "-1"], "ParameterError", "duration must be finite"),
    (["run", "--json", "--bogus"], "UsageError", "unrecognized argument(s) ['--bogus']"),
    (["compare", "--controllers", "nope", "--json"], "UnknownNameError", "unknown controller"),
    (["inspect", "nope_robot", "--json"], "UnknownRobotError", "unknown robot 'nope_robot'"),
    (["bench", "--quick", "--nodes", "x", "--json"], "ParameterError", "--nodes takes"),
    (["sweep", "--json", "--seed", "3"], "ParameterError", "use --seeds N, not --seed"),
    (["sweep", "--json", "--perturb", "a"], "UsageError", "--perturb expects"),
])
def test_json_on_bad_input_is_one_object_and_exit_2(capsys, argv, error, words):
    assert main(argv) == 2
    cap = capsys.readouterr()
    out = one_object(cap.out)
    assert out == {"status": "error", "failure": {"error": error, "message": out["failure"]["message"]}}
    assert words in out["failure"]["message"]
    assert cap.err == f"ftnn: error: {out['failure']['message']}\n"


def test_without_json_bad_input_leaves_stdout_empty(capsys):
    assert main(["run", "--robot", "nope_robot"]) == 2
    assert capsys.readouterr().out == ""


def test_a_command_without_json_does_not_take_it(capsys):
    assert main(["robots", "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and "unrecognized argument(s) ['--json']" in cap.err


@pytest.mark.parametrize("argv", [
    ["inspect", "two_link_planar", "--json"],
    ["compare", *TWO_LINK, "--duration", "0.05", "--controllers", "pd-gravity", "--json"],
    ["run", *TWO_LINK, "--duration", "0.05", "--json"],
])
def test_json_of_a_success_says_ok(capsys, argv):
    assert main(argv) == 0
    assert one_object(capsys.readouterr().out)["status"] == "ok"

"""Absurd numbers in flags, scenario keys and parameters: each is one ftnn error line (exit 2),
never a traceback, a run that never ends, or nonsense accepted (issue 29, "Tracebacks on
absurd numbers" and "Nonsense accepted").

The cases of the issue are listed one by one; a seeded fuzzer then puts hostile values into
every number flag and every numeric scenario key (``FTNN_FUZZ_SEED`` draws another sequence).
"""

from __future__ import annotations

import io
import math
import os
import random
import time
import zipfile

import numpy as np
import pytest

from ftnn.cli.main import main, parser
from ftnn.cli.parsing import UsageError, scenario
from ftnn.errors import FtnnError, ParameterError
from ftnn.scenario import Scenario
from ftnn.validation import (
    MAX_STEPS,
    MAX_SUBSTEPS,
    check_steps,
    control_steps,
    integer,
    numeric,
    per_joint,
    positive,
    real,
)

TWO = ["--robot", "two_link_planar"]
SHORT = [*TWO, "--duration", "0.05"]
TWENTY_THREE = "1" * 23


def one_line(capsys, argv, status=2):
    """The one ``ftnn: error:`` line of ``main(argv)``, which must return ``status``."""
    assert main(argv) == status
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("ftnn: warning:")]
    assert len(lines) == 1 and lines[0].startswith("ftnn: error: "), err
    assert "Traceback" not in err and len(lines[0]) < 2100
    return lines[0]


# -------------------------------------------------------------------- the cases

CLI_CASES = {
    "duration 1e308": (["run", *TWO, "--duration", "1e308"],
                       "duration (1e+308 s) is beyond 1e+308 control periods of 0.001 s, more "
                       "than the 1e+09 a run may count"),
    "control-dt 1e-308": (["run", *SHORT, "--control-dt", "1e-308"],
                          "duration (0.05 s) is 5e+306 control periods of 1e-308 s"),
    "bandwidth 1e308": (["run", *SHORT, "--bandwidth", "1e308"],
                        "bandwidth must be at most 3141.59 rad/s, π/control_dt (the Nyquist rate "
                        "of the 0.001 s control period), got 1e+308"),
    "physics-dt 5e-324": (["run", *SHORT, "--physics-dt", "5e-324"],
                          "physics_dt (4.94066e-324 s) gives beyond 1e+308 physics steps per "
                          "control period (0.001 s), more than the 1,000,000 allowed"),
    "physics-dt 1e-308": (["run", *SHORT, "--physics-dt", "1e-308"],
                          "physics_dt (1e-308 s) gives 1e+305 physics steps per control period"),
    "blend 1e308": (["run", *SHORT, "--blend", "1e308"],
                    "blend (1e+308 s) must be at most the duration (0.05 s)"),
    "sweep seeds 23 digits": (["sweep", *SHORT, "--seeds", TWENTY_THREE],
                              f"argument --seeds: must be an integer from 1 to 1,000,000,000, got "
                              f"{TWENTY_THREE}"),
    "sweep workers 23 digits": (["sweep", *SHORT, "--workers", TWENTY_THREE],
                                "argument --workers: must be an integer from 1 to 1,024"),
    "sweep duration 1e9": (["sweep", *TWO, "--duration", "1e9", "--seeds", "1"],
                           "duration (1e+09 s) is 1e+12 control periods of 0.001 s, more than "
                           "the 1e+09 a run may count"),
    "sweep duration 1e23": (["sweep", *TWO, "--duration", "1e23", "--seeds", "1"],
                            "duration (1e+23 s) is 1e+26 control periods"),
    "delay-steps 23 digits": (["run", *SHORT, "--delay-steps", TWENTY_THREE],
                              f"sensors: delay_steps ({TWENTY_THREE}) must be fewer than the "
                              "run's 50 control periods (no torque would ever be applied)"),
    "fps 1e-308": (["run", *SHORT, "--html", "x.html", "--fps", "1e-308"],
                   "argument --fps: must be ≥ 0.1, got 1e-308"),
    "encoder-resolution 1e308": (["run", *SHORT, "--encoder-resolution", "1e308"],
                                 "encoder_resolution must be at most 1 rad (m on a prismatic "
                                 "joint): a coarser encoder measures no motion, got 1e+308"),
    "sweep max-hours nan": (["sweep", *SHORT, "--max-hours", "nan"],
                            "argument --max-hours: must be finite, got nan"),
    "compare controllers ''": (["compare", *SHORT, "--controllers", ""],
                               "--controllers names no controller: ''"),
    "param kp=true": (["run", *SHORT, "--controller", "pd-gravity", "--param", "kp=true"],
                      "kp must be a number, one per joint or a (2, 2) matrix, got True "
                      "(true/false is not a number)"),
    "param kp='5'": (["run", *SHORT, "--controller", "pd-gravity", "--param", 'kp="5"'],
                     "kp must be a number, one per joint or a (2, 2) matrix, got '5'"),
    "param nested 5000 deep": (["run", *SHORT, "--param", "leakage=" + "[" * 5000 + "]" * 5000],
                               "--param leakage: the value is nested too deeply to read"),
    "run negative amplitude": (["run", *SHORT, "--disturbance", "sine",
                                "--disturbance-amplitude=-1"],
                               "argument --disturbance-amplitude: must be ≥ 0, got -1.0"),
    "sweep negative amplitude": (["sweep", *SHORT, "--seeds", "1", "--disturbance", "sine",
                                  "--disturbance-amplitude=-1"],
                                 "disturbance amplitude must be finite and ≥ 0, got -1.0"),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_an_absurd_flag_is_one_line(case, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # sweep's default --out, run's --html
    argv, words = CLI_CASES[case]
    if argv[0] == "sweep":
        argv = [*argv, "--out", str(tmp_path / "sweep"), "--no-bare"]
    start = time.perf_counter()
    line = one_line(capsys, argv)
    assert words in line
    assert time.perf_counter() - start < 20  # --physics-dt 1e-308 never returned
    assert not (tmp_path / "sweep" / "rows.jsonl").exists()  # refused before any run


TOML_CASES = {
    "duration = \"5\"": ('duration = "5"', "duration must be a number, got the text '5' (write it "
                                          "without quotes)"),
    "duration = true": ("duration = true", "duration must be a number, got True (true/false is "
                                           "not a number)"),
    "duration = 1e308": ("duration = 1e308", "duration (1e+308 s) is beyond 1e+308 control "
                                             "periods"),
    "control_dt = 1e-300": ("control_dt = 1e-300", "duration (5 s) is 5e+300 control periods "
                                                   "of 1e-300 s"),
    "perturb = 1e308": ("perturb = 1e308", "perturbation level must lie in [0, 1), got 1e+308"),
    "seed = true": ("seed = true", "seed must be an integer ≥ 0, got True"),
    "arrays 20,000 deep": ("initial_offset = " + "[" * 20000 + "]" * 20000,
                           "arrays or tables nested too deeply to read"),
    "amplitude = true": ('disturbance = {type = "sine", amplitude = true}',
                         "disturbance 'sine': amplitude must be a finite number or one per joint, "
                         "got True"),
}


@pytest.mark.parametrize("case", list(TOML_CASES))
def test_an_absurd_scenario_key_is_one_line(case, capsys, tmp_path):
    text, words = TOML_CASES[case]
    path = tmp_path / "s.toml"
    path.write_text(f'robot = "two_link_planar"\n{text}\n')
    line = one_line(capsys, ["run", "--scenario", str(path)])
    assert line.startswith(f"ftnn: error: {path}: ") and words in line


def test_a_reference_file_declaring_a_trillion_rows_is_refused_from_its_header(capsys, tmp_path):
    def header(shape):
        buf = io.BytesIO()
        np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                                   "shape": shape})
        return buf.getvalue()

    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("t.npy", header((10**12,)) + bytes(64))
        z.writestr("q.npy", header((10**12, 2)) + bytes(64))
    start = time.perf_counter()
    line = one_line(capsys, ["run", *SHORT, "--reference", "file", "--reference-param",
                             f"path={path}"])
    assert f"{path}: declares 2.24e+04 GiB of arrays, more than the" in line
    assert time.perf_counter() - start < 20


def test_a_mesh_file_name_longer_than_a_file_system_takes_is_one_line(capsys, tmp_path):
    urdf = (tmp_path / "arm.urdf")
    text = (_two_link_text().replace('<link name="link2">', '<link name="link2"><visual><geometry>'
                                      f'<mesh filename="{"m" * 300}.stl"/></geometry></visual>', 1))
    urdf.write_text(text)
    line = one_line(capsys, ["inspect", str(urdf)])
    assert "link 'link2': <mesh filename='mmmm" in line
    assert "gives a file name of 304 bytes (at most 255); no file system holds it" in line


def _two_link_text():
    from ftnn.robot import bundled_robots

    return bundled_robots()["two_link_planar"].read_text()


def test_the_step_counts_are_bounded_where_they_are_computed():
    assert control_steps(MAX_STEPS * 1e-3, 1e-3) == MAX_STEPS
    with pytest.raises(ParameterError, match="more than the 1e\\+09 a run may count"):
        control_steps(MAX_STEPS * 1e-3 * 1.01, 1e-3)
    assert check_steps(1e-3, 1e-3 / MAX_SUBSTEPS) == MAX_SUBSTEPS
    with pytest.raises(ParameterError, match="more than the 1,000,000 allowed: take "
                                             "physics_dt ≥ 1e-09 s"):
        check_steps(1e-3, 1e-3 / (2 * MAX_SUBSTEPS))


def test_a_bool_or_a_text_is_not_a_number_anywhere():
    for check in (lambda v: positive("x", v), lambda v: real("x", v),
                  lambda v: per_joint("x", v, 2), lambda v: numeric("x", v)):
        for value in (True, np.bool_(False), "5", b"5", [1.0, True], None, [[1.0], [2.0, 3.0]]):
            with pytest.raises(ParameterError, match=r"^x must be "):
                check(value)
    with pytest.raises(ParameterError, match=r"^x must be an integer ≥ 1, got True$"):
        integer("x", True)
    with pytest.raises(ParameterError, match=r"^x must be an integer from 1 to 9, got 10$"):
        integer("x", 10, maximum=9)
    assert positive("x", np.float32(2.5)) == 2.5 and real("x", 10**400 // 10**399) == 10.0


def test_a_huge_value_is_shown_cut_short():
    with pytest.raises(ParameterError) as info:
        positive("x", "9" * 1_000_000)
    assert len(str(info.value)) < 200 and "(1,000,002 characters)" in str(info.value)


# ---------------------------------------------------------------------------- the fuzzer

SEED = int(os.environ.get("FTNN_FUZZ_SEED", "29"))

#: Values a careless user or an attacker types for a number.
HOSTILE = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "5e-324", "-0", "0", "-1",
           TWENTY_THREE, "9" * 400, "1e23", "true", "false", "", " ", "0x10", "1_000", "５",
           "1e400", "-1e-400", "[1, 2]", "abc", "1,5", "0.5"]

#: The number flags of run (argparse dests are found from the parser) and the TOML values of
#: the numeric scenario keys.
TOML_HOSTILE = ["nan", "inf", "-inf", "1e308", "1e-308", "5e-324", "-0.0", "0", "-1",
                TWENTY_THREE, "1e23", "true", '"5"', '"nan"', "[]", "[[1.0]]", "[1, true]",
                "{}", "[" * 300 + "]" * 300, "0.5", "3"]
NUMERIC_KEYS = ["duration", "control_dt", "physics_dt", "perturb", "seed", "bandwidth", "blend",
                "initial_offset", "initial_velocity", "viscous", "coulomb"]


def _run_flags():
    sub = next(a for a in parser()._actions if a.dest == "command")
    run = sub.choices["run"]
    return sorted(a.option_strings[0] for a in run._actions
                  if a.option_strings and a.type not in (None, str) and a.nargs is None)


def test_fuzz_number_flags_give_a_scenario_or_one_error(capsys):
    """Every number flag of run with hostile values: parsing and building the scenario either
    succeed with finite values or raise one ftnn/usage error of one line; no run is started.
    """
    rng = random.Random(SEED)
    flags = _run_flags()
    assert {"--duration", "--control-dt", "--physics-dt", "--bandwidth", "--fps",
            "--delay-steps", "--encoder-resolution", "--blend"} <= set(flags)
    outcomes = {"ok": 0, "refused": 0}
    for _ in range(300):
        picked = rng.sample(flags, rng.randint(1, 3))
        argv = ["run", *TWO]
        for flag in picked:
            argv += [f"{flag}={rng.choice(HOSTILE)}"]
        try:
            args = parser().parse_args(argv)
            s = scenario(args)
        except (UsageError, FtnnError) as exc:
            text = str(exc)
            assert "\n" not in text and len(text) < 2000, (argv, text)
            outcomes["refused"] += 1
            continue
        for value in (s.duration, s.control_dt, s.physics_dt or s.control_dt, s.perturb):
            assert math.isfinite(value) and value >= 0, argv
        assert s.duration / s.control_dt <= MAX_STEPS, argv
        outcomes["ok"] += 1
    assert outcomes["refused"] > 100 and outcomes["ok"] > 5  # both kinds were drawn
    capsys.readouterr()


def test_fuzz_numeric_scenario_keys_give_a_scenario_or_one_error():
    rng = random.Random(SEED + 1)
    import tomllib

    refused = 0
    for _ in range(300):
        data = {"robot": "two_link_planar"}
        for key in rng.sample(NUMERIC_KEYS, rng.randint(1, 3)):
            data[key] = tomllib.loads(f"v = {rng.choice(TOML_HOSTILE)}")["v"]
        if "viscous" in data or "coulomb" in data:
            data["friction"] = "explicit"
        try:
            s = Scenario.from_dict(data)
        except FtnnError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 2000, (data, str(exc))
            refused += 1
            continue
        assert math.isfinite(s.duration) and s.duration / s.control_dt <= MAX_STEPS, data
        assert not isinstance(s.duration, bool) and not isinstance(s.control_dt, bool), data
    assert refused > 100

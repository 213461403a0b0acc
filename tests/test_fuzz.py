"""A seeded fuzzer of ftnn's inputs: mutated URDFs and scenario files.

Every mutant must give either one ftnn error (an ``FtnnError`` with a one-line message) or a
clean load (and, for some, a short run) of a physical model whose joints and masses are those
the mutated XML says, read here independently; never another exception, a complaint left on
stderr, or a mutant slower than :data:`BOUND_S`. The mutants are drawn from a fixed seed, so a
failure names a reproducible mutant (kind and index); ``FTNN_FUZZ=N`` runs N per kind instead,
``FTNN_FUZZ_SEED`` draws another sequence.
"""

from __future__ import annotations

import collections
import os
import random
import re
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ftnn.errors import FtnnError
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, run

HERE = Path(__file__).parent
SOURCES = [HERE.parent / "robots" / "two_link_planar.urdf",
           *(HERE / "fixtures" / f"{n}.urdf" for n in ("light_chain5", "heavy_chain3",
                                                       "scara_friction", "massless_flange",
                                                       "mimic_gripper", "all_repairs"))]
SEED = int(os.environ.get("FTNN_FUZZ_SEED", "23"))
PER_KIND = int(os.environ.get("FTNN_FUZZ", "12"))
BOUND_S = 30  # per mutant (a shared CI machine compiling numba kernels is slow)

HOSTILE_NUMBERS = [" 0.5", "0.5 ", "0_5", "０.５", "٠.٥", "nan", "inf", "-inf", "1e308", "1e400",
                   "-1", "0", "-0", "1e-400", "", "abc", "1,5", "0x10", "+.5e-3", "5.", "1e-12",
                   "9" * 400, "1e5", "-1e5", "0.5e", "&#x35;", "&#9;1"]
HOSTILE_NAMES = ["", " ", "a b", "ünï", "&amp;x", "x" * 5000, "joint1", "link1", "base_link",
                 "&lt;", "j\u200bk", "universe"]
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "hinge", ""]

NUMBER_ATTR = re.compile(r'(\b(?:value|ixx|ixy|ixz|iyy|iyz|izz|lower|upper|effort|velocity|'
                         r'damping|friction|multiplier|offset)=")([^"]*)(")')
VECTOR_ATTR = re.compile(r'(\b(?:xyz|rpy)=")([^"]*)(")')
NAME_ATTR = re.compile(r'(\b(?:name|link|joint)=")([^"]*)(")')


def _sub_one(pattern, text, rng, replace):
    """``text`` with one random match of ``pattern`` (3 groups) given a new middle group."""
    hits = list(pattern.finditer(text))
    if not hits:
        return text
    m = rng.choice(hits)
    return text[:m.start(2)] + replace(m.group(2)) + text[m.end(2):]


def m_number(text, rng):
    return _sub_one(NUMBER_ATTR, text, rng, lambda _: rng.choice(HOSTILE_NUMBERS))


def m_scale(text, rng):
    def scale(v):
        try:
            return repr(float(v) * rng.choice([1e6, -1.0, 0.0, 1e-9, 1e200]))
        except ValueError:
            return v
    return _sub_one(NUMBER_ATTR, text, rng, scale)


def m_vector(text, rng):
    def change(v):
        parts = v.split()
        how = rng.randrange(4)
        if how == 0:
            return " ".join(parts[:-1])
        if how == 1:
            return " ".join([*parts, "0"])
        if how == 2:
            return "\t".join(parts)
        return " ".join(rng.choice(HOSTILE_NUMBERS[:12]) if rng.random() < 0.5 else p
                        for p in parts)
    return _sub_one(VECTOR_ATTR, text, rng, change)


def m_axis(text, rng):
    axes = ["0 0 0", "1e308 1e308 0", "1e-200 0 0", "nan 0 1", "0 0 1e-13", "3 4 0", "1 1 1",
            "0 0 -1", "1e-7 0 0"]
    hits = list(re.finditer(r'<axis xyz="([^"]*)"', text))
    if not hits:
        return text
    m = rng.choice(hits)
    return text[:m.start(1)] + rng.choice(axes) + text[m.end(1):]


def m_name(text, rng):
    return _sub_one(NAME_ATTR, text, rng, lambda _: rng.choice(HOSTILE_NAMES))


def m_swap_names(text, rng):
    """Two link references exchanged (a loop, a second root or a child of two joints)."""
    refs = list(re.finditer(r'link="([^"]*)"', text))
    if len(refs) < 2:
        return text
    a, b = sorted(rng.sample(refs, 2), key=lambda m: m.start())
    return (text[:a.start(1)] + b.group(1) + text[a.end(1):b.start(1)] + a.group(1)
            + text[b.end(1):])


def _tree_mutation(text, rng, change):
    root = ET.fromstring(text)
    elements = [(parent, el) for parent in root.iter() for el in parent]
    parent, el = rng.choice(elements)
    change(root, parent, el)
    return ET.tostring(root, encoding="unicode")


def m_delete(text, rng):
    return _tree_mutation(text, rng, lambda root, parent, el: parent.remove(el))


def m_duplicate(text, rng):
    def dup(root, parent, el):
        parent.append(ET.fromstring(ET.tostring(el)))
    return _tree_mutation(text, rng, dup)


def m_attribute_delete(text, rng):
    def drop(root, parent, el):
        if el.attrib:
            del el.attrib[rng.choice(sorted(el.attrib))]
    return _tree_mutation(text, rng, drop)


def m_joint_type(text, rng):
    return _sub_one(re.compile(r'(type=")([^"]*)(")'), text, rng,
                    lambda _: rng.choice(JOINT_TYPES))


def m_truncate(text, rng):
    return text[:rng.randrange(len(text))]


def m_encoding(text, rng):
    how = rng.randrange(5)
    named = text.replace('name="link1"', 'name="lïnk1"').replace('link="link1"', 'link="lïnk1"')
    if how == 0:
        return named.replace('<?xml version="1.0"?>',
                             '<?xml version="1.0" encoding="ISO-8859-1"?>').encode("latin-1")
    if how == 1:
        return named.encode("utf-16")
    if how == 2:
        data = bytearray(text.encode())
        data[rng.randrange(len(data))] = 0xFF
        return bytes(data)
    if how == 3:
        return b"\xef\xbb\xbf" + named.encode()
    return named.encode("latin-1", "replace")


def m_entity(text, rng):
    decl = '<!DOCTYPE robot [<!ENTITY e "joint9">]>\n'
    body = text.replace('<?xml version="1.0"?>', "")
    return '<?xml version="1.0"?>\n' + decl + NAME_ATTR.sub(
        lambda m: m.group(1) + ("&e;" if rng.random() < 0.3 else m.group(2)) + m.group(3), body)


def m_size(text, rng):
    how = rng.randrange(3)
    if how == 0:  # a huge attribute value
        return _sub_one(NUMBER_ATTR, text, rng, lambda v: "1" + "0" * 200_000)
    if how == 1:  # many copies of one link (duplicates)
        return text.replace("</robot>", '<link name="extra"/>' * 2000 + "</robot>")
    # a long chain hung from the last link
    links = re.findall(r'<link name="([^"]*)"', text)
    tail, parts = links[-1], []
    for i in range(rng.choice([50, 400, 3000])):
        parts.append(f'<link name="x{i}"><inertial><mass value="0.1"/><inertia ixx="1e-4" '
                     'ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
                     f'<joint name="xj{i}" type="continuous"><parent link="{tail}"/>'
                     f'<child link="x{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/></joint>')
        tail = f"x{i}"
    return text.replace("</robot>", "".join(parts) + "</robot>")


def m_inertia(text, rng):
    def breach(_):
        return rng.choice(["10", "-1e-3", "1e-30", "0", "1e30"])
    return _sub_one(re.compile(r'(\bi(?:xx|yy|zz|xy)=")([^"]*)(")'), text, rng, breach)


def m_whitespace(text, rng):
    return _sub_one(NUMBER_ATTR, text, rng,
                    lambda v: rng.choice(["\t", "\n", "\r", "&#10;"]).join([v, ""]))


URDF_KINDS = {f.__name__[2:]: f for f in (
    m_number, m_scale, m_vector, m_axis, m_name, m_swap_names, m_delete, m_duplicate,
    m_attribute_delete, m_joint_type, m_truncate, m_encoding, m_entity, m_size, m_inertia,
    m_whitespace)}


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang


def bounded(call):
    """``call()`` with :data:`BOUND_S` seconds at most (a hang is a failure of the mutant)."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(BOUND_S)
    try:
        return call()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


GRAMMAR = re.compile(r" *[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


def xml_facts(path):
    """What the mutated file says, read here on its own: the moving joints and the masses."""
    root = ET.parse(path).getroot()
    moving = sorted(j.get("name") for j in root.findall("joint")
                    if j.get("type") in ("revolute", "continuous", "prismatic"))
    masses = [m.get("value") for m in root.findall("link/inertial/mass")]
    return moving, masses


def check_loaded(path, robot):
    moving, masses = xml_facts(path)
    full = robot.full_model
    assert sorted(list(full.names)[1:]) == moving, "the model's joints are not the file's"
    assert all(GRAMMAR.fullmatch(m) for m in masses), f"a mass {masses} loaded silently"
    total = sum(float(m) for m in masses)
    built = sum(i.mass for i in full.inertias)
    assert np.isclose(built, total, rtol=1e-9, atol=1e-12), f"mass {built} != file's {total}"
    assert all(np.isfinite(i.mass) and i.mass >= 0 for i in full.inertias)


def outcome(call, path):
    """'error:<class>' or 'ok'; asserts the error is one line and nothing else escaped."""
    try:
        value = bounded(call)
    except FtnnError as exc:
        message = str(exc)
        assert message and "\n" not in message, f"{path}: multi-line error {message!r}"
        return f"error:{type(exc).__name__}", None
    except Hang:
        pytest.fail(f"{path}: no answer within {BOUND_S} s")
    return "ok", value


def urdf_mutants(tmp_path):
    rng = random.Random(SEED)
    texts = [p.read_text() for p in SOURCES]
    for kind, mutate in URDF_KINDS.items():
        for i in range(PER_KIND):
            mutant = mutate(rng.choice(texts), rng)
            path = tmp_path / f"{kind}_{i}.urdf"
            if isinstance(mutant, bytes):
                path.write_bytes(mutant)
            else:
                path.write_text(mutant, encoding="utf-8")
            yield kind, path


@pytest.mark.filterwarnings("ignore::ftnn.errors.FtnnWarning")
def test_fuzz_urdf(tmp_path, capfd):
    tally: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    runs = 0
    for kind, path in urdf_mutants(tmp_path):
        result, robot = outcome(lambda p=path: load_robot(p), path)
        assert capfd.readouterr().err == "", f"{path}: something was left on stderr"
        if robot is not None:
            check_loaded(path, robot)
            if runs < 12 and robot.nv <= 8:  # a short run of some of the loaded ones
                runs += 1
                result, _ = outcome(lambda p=path: run(Scenario(
                    robot=str(p), controller="computed-torque", duration=0.02)), path)
                result = "ran" if result == "ok" else f"run-{result}"
                capfd.readouterr()  # a run may warn (effort limits): not a parser complaint
        tally[kind][result] += 1
    report(tally, "URDF")
    loaded = sum(c["ok"] + c["ran"] for c in tally.values())
    assert sum(sum(c.values()) for c in tally.values()) == len(URDF_KINDS) * PER_KIND
    assert loaded > 10 and runs > 0  # the fuzzer does reach models that load, not only errors


BASE_TOML = """\
robot = "two_link_planar"
controller = "nnftc"
duration = 0.03
control_dt = 0.001
seed = 3
perturb = 0.1
initial_offset = 0.1
saturate = false

[controller_params]
k1 = 5.0

[disturbance]
type = "sine"
amplitude = 0.1

[sensors]
encoder_resolution = 1e-5
"""

TOML_VALUES = ['-1', '0', 'nan', 'inf', '-inf', '1e308', '"fast"', '[]', '[1, 2, 3]', '{}',
               'true', '"panda"', '"nope"', '1.5', '99999999999999999999', '"../x.urdf"',
               '{ type = "noise" }', '[nan]', '"computed-torque"', '1e-9', '0.5']


def t_value(text, rng):
    lines = text.splitlines()
    idx = [i for i, line in enumerate(lines) if "=" in line]
    i = rng.choice(idx)
    key = lines[i].split("=")[0]
    lines[i] = f"{key}= {rng.choice(TOML_VALUES)}"
    return "\n".join(lines) + "\n"


def t_key(text, rng):
    lines = text.splitlines()
    idx = [i for i, line in enumerate(lines) if "=" in line]
    i = rng.choice(idx)
    how = rng.randrange(3)
    if how == 0:
        lines[i] = "x" + lines[i]
    elif how == 1:
        del lines[i]
    else:
        lines.insert(i, lines[i])  # a duplicate key
    return "\n".join(lines) + "\n"


def t_structure(text, rng):
    how = rng.randrange(4)
    if how == 0:
        return text[:rng.randrange(len(text))]
    if how == 1:
        return text.replace("[sensors]", "[sensors.deep]")
    if how == 2:
        return text.replace("[disturbance]", "disturbance = 3\n[other]")
    return text.encode("utf-16").decode("latin-1")


def t_bytes(text, rng):
    data = bytearray(text.encode())
    data[rng.randrange(len(data))] = rng.choice([0x00, 0xFF, 0xC3])
    return bytes(data)


TOML_KINDS = {f.__name__[2:]: f for f in (t_value, t_key, t_structure, t_bytes)}


@pytest.mark.filterwarnings("ignore::ftnn.errors.FtnnWarning")
def test_fuzz_scenarios(tmp_path, capfd):
    rng = random.Random(SEED + 1)
    tally: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for kind, mutate in TOML_KINDS.items():
        for i in range(PER_KIND * 2):
            mutant = mutate(BASE_TOML, rng)
            path = tmp_path / f"{kind}_{i}.toml"
            if isinstance(mutant, bytes):
                path.write_bytes(mutant)
            else:
                path.write_text(mutant, encoding="utf-8")
            result, scenario = outcome(lambda p=path: Scenario.from_toml(p), path)
            if scenario is not None:
                steps = scenario.duration / scenario.control_dt
                if steps > 200:  # the fuzzer checks that it runs, not how long for
                    scenario = scenario.replace(duration=200 * scenario.control_dt)
                result, _ = outcome(lambda s=scenario: run(s), path)
                result = "ran" if result == "ok" else f"run-{result}"
            capfd.readouterr()
            tally[kind][result] += 1
    report(tally, "scenario")
    assert sum(c["ran"] for c in tally.values()) > 5


def report(tally, what):
    """Print the figures (``pytest -s`` shows them; the closing note of issue 23 quotes them)."""
    total = collections.Counter()
    for counts in tally.values():
        total.update(counts)
    lines = [f"{what} fuzz: {sum(total.values())} mutants, seed {SEED}: {dict(sorted(total.items()))}"]
    lines += [f"  {kind:16s} {dict(sorted(c.items()))}" for kind, c in sorted(tally.items())]
    print("\n".join(lines), file=sys.__stdout__)


CLI_CASES = [
    ("inspect", lambda t: t.replace('<mass value="1.0"/>', '<mass value=" 1.5 "/>')),
    ("inspect", lambda t: t.replace('name="joint2"', 'name="&jn;"').replace(
        "<robot ", '<!DOCTYPE robot [<!ENTITY jn "j">]>\n<robot ')),
    ("inspect", lambda t: t.replace('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="1e308 1e308 0"/>', 1)),
    ("inspect", lambda t: t[: len(t) // 2]),
]


@pytest.mark.parametrize("case", range(len(CLI_CASES)))
def test_fuzz_through_the_cli(tmp_path, case):
    command, mutate = CLI_CASES[case]
    path = tmp_path / "m.urdf"
    path.write_text(mutate(SOURCES[0].read_text()))
    proc = subprocess.run([sys.executable, "-m", "ftnn", command, str(path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("ftnn: error: "), proc.stderr
    assert "Traceback" not in proc.stderr and str(path) in proc.stderr

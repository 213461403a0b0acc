"""The small faults of issue 23: negative seeds, a damaged kernel cache, SIGTERM during a save."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.errors import ParameterError
from ftnn.model.uncertainty import perturb
from ftnn.plants.sensors import SensorModel
from ftnn.scenario import Scenario

# --------------------------------------------------------------------------- negative seeds


@pytest.mark.parametrize("make", [
    lambda: Scenario(seed=-1),
    lambda: Scenario.from_dict({"seed": -1}),
    lambda: SensorModel(seed=-1),
    lambda: Scenario(seed=1.5),
])
def test_negative_or_fractional_seeds_are_refused_by_name(make):
    with pytest.raises(ParameterError, match=r"seed must be an integer ≥ 0, got (-1|1\.5)$"):
        make()


def test_perturb_refuses_a_negative_seed(two_link):
    with pytest.raises(ParameterError, match=r"^seed must be an integer ≥ 0, got -1$"):
        perturb(two_link.model, 0.1, seed=-1)
    a, b = perturb(two_link.model, 0.1, seed=7), perturb(two_link.model, 0.1, seed=7)
    assert a.inertias[1].mass == b.inertias[1].mass != two_link.model.inertias[1].mass


def test_cli_negative_seed_is_one_line(capsys, tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('robot = "two_link_planar"\nseed = -3\nduration = 0.05\n')
    assert main(["run", "--robot", "two_link_planar", "--seed", "-1", "--duration", "0.05"]) == 2
    assert capsys.readouterr().err == "ftnn: error: seed must be an integer ≥ 0, got -1\n"
    assert main(["run", "--scenario", str(toml)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seed must be an integer ≥ 0, got -3" in err


# --------------------------------------------------------------------------- kernel cache

KERNEL_MODULE = """
from ftnn.kernels import kernel

@kernel
def double(x):
    return 2.0 * x

print(double(1.5))
"""


def run_kernel(folder, cache, *, file_limit=None):
    """Run a module with one ftnn kernel in a fresh process using the cache folder ``cache``."""

    def limit():
        if file_limit is not None:  # a full disk: writes past this size fail with EFBIG
            import resource

            resource.setrlimit(resource.RLIMIT_FSIZE, (file_limit, file_limit))

    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([sys.executable, str(folder / "mod.py")], env=env, capture_output=True,
                          text=True, timeout=120, preexec_fn=limit)


def cache_files(cache, suffix):
    return sorted(p for p in cache.rglob(f"*{suffix}"))


def truncate(path):
    path.write_bytes(path.read_bytes()[:40])


def flip(path):
    data = bytearray(path.read_bytes())
    data[-5] ^= 0x10  # inside the pickle, past the checksum
    path.write_bytes(bytes(data))


def garbage(path):
    path.write_bytes(b"\x80\x04not a pickle at all")


@pytest.mark.parametrize(("suffix", "damage"), [
    (".nbc", truncate), (".nbc", flip), (".nbc", garbage), (".nbi", truncate), (".nbi", flip),
])
def test_a_damaged_kernel_cache_is_rebuilt_with_a_warning(tmp_path, suffix, damage):
    (tmp_path / "mod.py").write_text(textwrap.dedent(KERNEL_MODULE))
    cache = tmp_path / "cache"
    first = run_kernel(tmp_path, cache)
    assert first.returncode == 0 and first.stdout == "3.0\n", first.stderr
    assert "Warning" not in first.stderr
    files = cache_files(cache, suffix)
    assert files, list(cache.rglob("*"))
    damage(files[0])
    hurt = run_kernel(tmp_path, cache)
    assert hurt.returncode == 0 and hurt.stdout == "3.0\n", hurt.stderr
    assert "Traceback" not in hurt.stderr
    assert "CacheWarning" in hurt.stderr and "was damaged" in hurt.stderr, hurt.stderr
    assert hurt.stderr.count("CacheWarning") == 1
    healed = run_kernel(tmp_path, cache)  # re-saved: the next process loads it quietly
    assert healed.returncode == 0 and healed.stdout == "3.0\n" and healed.stderr == ""


def test_a_full_disk_costs_a_compile_and_one_warning(tmp_path):
    (tmp_path / "mod.py").write_text(textwrap.dedent(KERNEL_MODULE))
    cache = tmp_path / "cache"
    full = run_kernel(tmp_path, cache, file_limit=64)
    assert full.returncode == 0 and full.stdout == "3.0\n", full.stderr
    assert "could not be cached" in full.stderr and "Traceback" not in full.stderr
    assert full.stderr.count("CacheWarning") == 1
    assert not [p for p in cache.rglob("*") if p.is_file() and ".tmp" in p.name]
    again = run_kernel(tmp_path, cache)  # space again: cached as usual
    assert again.returncode == 0 and again.stdout == "3.0\n" and "Warning" not in again.stderr
    assert cache_files(cache, ".nbc")


# --------------------------------------------------------------------------- SIGTERM in a save

SLOW_SAVE = """
import sys
import numpy as np
from ftnn.io.files import atomic_write

big = np.random.default_rng(0).random(4_000_000)  # random data: compressing it takes a while

def write(f):
    print("writing", flush=True)
    for _ in range(100):
        np.savez_compressed(f, big=big)

atomic_write(sys.argv[1], write)
"""


def test_sigterm_during_a_save_leaves_no_temporary_file(tmp_path):
    script = tmp_path / "slow.py"
    script.write_text(textwrap.dedent(SLOW_SAVE))
    out = tmp_path / "out" / "run.npz"
    proc = subprocess.Popen([sys.executable, str(script), str(out)], stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline() == "writing\n"
        deadline = time.monotonic() + 30
        while not list(out.parent.glob(".run.npz.*.tmp")) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert list(out.parent.glob(".run.npz.*.tmp")), "the temporary file never appeared"
        time.sleep(0.2)  # well inside the write
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == -signal.SIGTERM  # ended by the signal, as it would be
    finally:
        proc.kill()
        proc.wait()
    assert list(out.parent.iterdir()) == []  # neither a temporary nor a half file


def test_atomic_write_restores_the_default_sigterm_action(tmp_path):
    from ftnn.io.files import write_text

    write_text(tmp_path / "a.txt", "x")
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    np.testing.assert_equal((tmp_path / "a.txt").read_text(), "x")

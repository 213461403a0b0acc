"""The README's Python example runs as written (so the front page stays true)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "'iae'" in out and "'rms_error'" in out


def test_readme_starts_with_the_two_commands():
    lines = README.read_text().splitlines()
    fence = lines.index("```bash")
    assert lines[fence + 1].endswith("ftnn paper")
    assert lines[fence + 2].endswith(".venv/bin/pytest")


def test_what_is_where_names_existing_paths():
    """Every path in the first column of README's "What is where" table exists (later names in
    a cell are relative to the first one's folder)."""
    root = README.parent
    section = README.read_text().split("## What is where", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    assert rows, "no What is where table"
    for row in rows:
        names = re.findall(r"`([^`]+)`", row.split("|")[1])
        first = root / names[0]
        assert first.exists(), f"README What is where: {names[0]} does not exist"
        for name in names[1:]:
            assert (first.parent / name).exists(), f"README What is where: {name} does not exist"

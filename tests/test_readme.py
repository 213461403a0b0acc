"""The README's Python example runs as written (so the front page stays true)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    from ftnn.errors import EffortLimitWarning

    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    with pytest.warns(EffortLimitWarning) as caught:  # the README says it warns
        for code in blocks:
            exec(compile(code, str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "iae [rad·s]" in out and "rms_error [rad]" in out  # metrics.Summary's table
    assert len(caught) == 1
    said = re.search(r"panda_joint1 ([\d.]+) N·m \(limit 87", README.read_text())
    assert said and f"panda_joint1 {said[1]} N·m (limit 87" in str(caught[0].message)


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


def test_ci_runs_the_readmes_test_command_then_the_linters():
    readme = README.read_text().splitlines()
    test_command = readme[readme.index("```bash") + 2]
    ci = (README.parent / ".ci" / "run").read_text().splitlines()
    browser = "if [ ! -x /usr/bin/chromium ]; then apt-get update && apt-get install -y chromium; fi"
    assert browser in ci  # for tests/test_viewer.py's real-browser test
    commands = [line for line in ci
                if line and line != browser and not line.startswith(("#", "set ", "cd ", "rm "))]
    assert commands == [test_command, ".venv/bin/ruff check src tests examples tools",
                        ".venv/bin/mypy"]


#: Files that still cite a document outside the repository, to be fixed where they live (the
#: controllers are being reworked: they should cite docs/equations.md). Remove entries when fixed.
STILL_CITING_OUTSIDE: set[str] = set()


def test_the_repository_stands_alone():
    """Nothing cites the paper transcription kept outside the repository, or a path outside it;
    the equations are in docs/equations.md."""
    root = README.parent
    assert (root / "docs" / "equations.md").is_file()
    outside = ("EQUATIONS" + ".md", "/work/" + "shared")  # split: this file must not match
    citing = set()
    for folder in ("src", "docs", "examples", "tests", "tools"):
        for path in (root / folder).rglob("*"):
            if path.suffix in (".py", ".md", ".toml", ".txt") and path.is_file():
                text = path.read_text(encoding="utf-8")
                if any(word in text for word in outside):
                    citing.add(str(path.relative_to(root)))
    citing |= {"README.md"} if any(w in README.read_text() for w in outside) else set()
    assert citing == STILL_CITING_OUTSIDE, (
        f"cite docs/equations.md instead in: {sorted(citing - STILL_CITING_OUTSIDE)}; "
        f"fixed, remove from STILL_CITING_OUTSIDE: {sorted(STILL_CITING_OUTSIDE - citing)}")


def _resolve(dotted: str) -> object:
    """``ftnn.a.b``: attributes from the package, importing submodules where needed."""
    import importlib

    import ftnn

    obj: object = ftnn
    parts = dotted.split(".")[1:]
    for k, part in enumerate(parts):
        if not hasattr(obj, part):
            importlib.import_module(".".join(["ftnn", *parts[: k + 1]]))
        obj = getattr(obj, part)
    return obj


def test_every_ftnn_name_the_readme_uses_exists():
    """Each ``ftnn.X[.Y]`` of the README resolves, and each registry it names (`NAME` registry)
    is exported from ``ftnn`` (a user reads the README, then types ``ftnn.NAME``)."""
    import ftnn

    text = README.read_text()
    dotted = set(re.findall(r"\bftnn(?:\.[A-Za-z_]\w*)+", text))
    assert {"ftnn.load_robot", "ftnn.simulate"} <= dotted  # the pattern finds the example's names
    for name in sorted(dotted):
        try:
            _resolve(name)
        except (AttributeError, ImportError) as exc:
            raise AssertionError(f"README names {name}, which does not exist: {exc}") from exc
    registries = set(re.findall(r"`([A-Z][A-Z_]+)` registry", text))
    assert registries, "the README names no registry: update this test"
    missing = sorted(r for r in registries if r not in ftnn.__all__)
    assert not missing, f"README names registries that ftnn does not export: {missing}"


def _prose_paragraphs(text: str) -> list[str]:
    """The README's prose: paragraphs and list items outside code fences, tables and headings."""
    paragraphs: list[str] = []
    current: list[str] = []
    fence = False
    for line in [*text.splitlines(), ""]:
        if line.startswith("```"):
            fence = not fence
            continue
        starts_item = line.startswith(("- ", "> ")) and not fence
        if fence or not line.strip() or line.startswith(("|", "#", "![")) or starts_item:
            if current:
                paragraphs.append(" ".join(current))
            current = []
        if not fence and line.strip() and not line.startswith(("|", "#", "![")):
            current.append(line.lstrip("-> "))
    return paragraphs


def test_readme_is_short_enough_to_read_in_five_minutes():
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    paragraphs = _prose_paragraphs(text)
    assert len(paragraphs) > 5  # the splitter found the prose
    longest = max(paragraphs, key=lambda p: len(p.split()))
    assert len(longest.split()) <= 80, f"a README paragraph of {len(longest.split())} words: {longest}"


def test_the_paragraph_splitter_counts_items_apart():
    text = "one two\nthree\n\n- four five\n- six\n\n```\nseven eight\n```\n| nine |\n"
    assert _prose_paragraphs(text) == ["one two three", "four five", "six"]


def test_every_readme_link_resolves():
    """Each relative link and image of the README names a file of the checkout."""
    links = re.findall(r"\]\(([^)\s]+)\)", README.read_text())
    local = [link.split("#")[0] for link in links if "://" not in link]
    assert len(local) >= 10  # the feature table's links at least
    missing = sorted({link for link in local if not (README.parent / link).exists()})
    assert not missing, f"README links to files that do not exist: {missing}"

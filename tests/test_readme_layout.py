"""README's layout table is true to the tree: every package under src/ has its row, every row names a path
that exists, and what a package row names in backticks (modules, executables, functions) exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def layout_rows(readme: str) -> dict[str, str]:
    """path -> description of the README's `| path | what |` table."""
    rows: dict[str, str] = {}
    start = readme.index("| path | what |")
    for line in readme[start:].splitlines()[2:]:
        if not line.startswith("| `"):
            break
        m = re.match(r"\| `([^`]+)` \| (.*) \|$", line)
        assert m, f"README layout row not understood: {line!r}"
        rows[m.group(1).rstrip("/")] = m.group(2)
    return rows


def test_every_package_has_a_row_and_every_row_exists():
    rows = layout_rows((ROOT / "README.md").read_text())
    packages = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "src").glob("*/package.xml")}
    assert packages - set(rows) == set(), f"packages without a README row: {sorted(packages - set(rows))}"
    missing = [path for path in rows if not (ROOT / path).exists()]
    assert not missing, f"README rows for paths that do not exist: {missing}"


def _entry_points(package_dir: Path) -> set[str]:
    setup = package_dir / "setup.py"
    return set(re.findall(r"'([a-z_0-9]+) = ", setup.read_text())) if setup.exists() else set()


def test_the_names_a_package_row_gives_exist():
    """Each plain name in backticks in a package's row is one of its modules or subpackages, an executable
    (of any package: a row may name another's), a function of the package, or a launch file; `ros2` is the
    fallback CLI's name."""
    rows = layout_rows((ROOT / "README.md").read_text())
    executables = set().union(*(_entry_points(p.parent) for p in (ROOT / "src").glob("*/package.xml")))
    launch_files = {p.name.split(".")[0] for p in (ROOT / "src" / "corhda_bringup" / "launch").glob("*.launch.py")}
    wrong = []
    for path, what in rows.items():
        pkg = ROOT / path / Path(path).name
        if not path.startswith("src/") or not pkg.is_dir():
            continue
        sources = list(pkg.glob("*.py"))
        modules = {p.stem for p in sources} | {d.name for d in pkg.iterdir() if (d / "__init__.py").is_file()}
        functions = set().union(*(set(re.findall(r"^def ([a-z_0-9]+)\(", p.read_text(), re.M)) for p in sources))
        for name in re.findall(r"`([a-z_0-9]+)`", what):
            if not ({name} & (modules | executables | functions | launch_files | {"ros2"})):
                wrong.append(f"{path}: {name}")
    assert not wrong, f"README's layout table names what the package does not have: {wrong}"

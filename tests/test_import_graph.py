"""Import hygiene of the first-party Python packages under src/, read with ast (nothing is imported):

- production code imports no test helper: no module outside the test directories imports
  corhda_testing (the package of what tests share) or another package's ``testing`` module
  (corhda_bag.testing); the test helpers themselves may;
- inside each package the import graph has no cycle. Imports inside functions count: a lazy import
  only hides a circle (launcher.py <-> ros2_fallback.py was one, issue 26).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
TEST_DIRS = {"test", "tests"}
HELPER_PACKAGE = "corhda_testing"      # what tests share: a test_depend, never imported by production code

# circles seen and left to their owners: (package, modules) -> why it is allowed for now. An entry
# that is no longer a circle fails test_known_cycles_are_still_there: delete it then.
KNOWN_CYCLES: dict[tuple[str, frozenset[str]], str] = {
}


def python_packages(src: Path = SRC) -> dict[str, Path]:
    """Import name -> directory of every first-party package (src/<pkg>/<pkg>/__init__.py)."""
    return {d.name: d for d in sorted(src.glob("*/*")) if d.is_dir() and d.name == d.parent.name
            and (d / "__init__.py").is_file()}


def module_name(path: Path, src: Path = SRC) -> str | None:
    """Dotted name of a file inside a package (src/pkg/pkg/mod.py -> pkg.mod), else None."""
    rel = path.relative_to(src).parts[1:]          # drop the ament package directory
    if not rel or not (src / path.relative_to(src).parts[0] / rel[0] / "__init__.py").is_file():
        return None
    parts = [*rel[:-1], Path(rel[-1]).stem]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(path: Path, src: Path = SRC) -> set[str]:
    """Every dotted name an import of ``path`` refers to (``from a import b``: a and a.b), relative
    imports resolved against the file's package; anywhere in the file, functions included."""
    me = module_name(path, src)
    is_pkg_init = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if me is None:
                    continue
                base_parts = me.split(".") if is_pkg_init else me.split(".")[:-1]
                base_parts = base_parts[:len(base_parts) - (node.level - 1)]
                base = ".".join([*base_parts, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names if a.name != "*")
    return out


def production_files(src: Path = SRC) -> list[Path]:
    """Every .py under src/*/ outside test directories (library, launch files, setup.py)."""
    return sorted(p for p in src.glob("*/**/*.py") if not TEST_DIRS & set(p.relative_to(src).parts))


def helper_imports(src: Path = SRC) -> list[str]:
    """'file: module' for each production file importing a test helper: a package's testing module,
    or any module of the test-helper package corhda_testing."""
    helpers = {f"{pkg}.testing" for pkg in python_packages(src)} | {HELPER_PACKAGE}
    bad = []
    for path in production_files(src):
        mod = module_name(path, src) or ""
        if mod in helpers or mod.startswith(HELPER_PACKAGE + "."):
            continue                                 # a test helper may build on another
        for name in sorted(imported_names(path, src)):
            if any(name == h or name.startswith(h + ".") for h in helpers):
                bad.append(f"{path.relative_to(src)}: {name}")
    return bad


def import_graph(pkg_dir: Path, src: Path = SRC) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports (the package's __init__ left out)."""
    return _graph({module_name(p, src): p for p in sorted(pkg_dir.rglob("*.py"))
                   if not TEST_DIRS & set(p.relative_to(pkg_dir).parts)}, src)


def workspace_graph(src: Path = SRC) -> dict[str, set[str]]:
    """Module -> the first-party modules it imports, of any package (each package's __init__ left out)."""
    return _graph({module_name(p, src): p for d in python_packages(src).values() for p in sorted(d.rglob("*.py"))
                   if not TEST_DIRS & set(p.relative_to(d).parts)}, src)


def _graph(files: dict[str | None, Path], src: Path) -> dict[str, set[str]]:
    mods = {m for m in files if m and "." in m}
    graph: dict[str, set[str]] = {}
    for mod in mods:
        deps = set()
        for name in imported_names(files[mod], src):
            parts = name.split(".")
            # the longest prefix that is a module of this package (from pkg.mod import X -> pkg.mod)
            hit = next((".".join(parts[:i]) for i in range(len(parts), 1, -1) if ".".join(parts[:i]) in mods), None)
            if hit and hit != mod:
                deps.add(hit)
        graph[mod] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def describe(graph: dict[str, set[str]], comp: frozenset[str]) -> str:
    """Each import edge inside a circle: 'a -> b, b -> a'."""
    return ", ".join(f"{a} -> {b}" for a in sorted(comp) for b in sorted(graph[a] & comp))


def test_production_code_imports_no_test_helper() -> None:
    bad = helper_imports()
    assert not bad, ("production code imports a test helper (move what it needs into a production module, "
                     "e.g. corhda_launch.launch_env):\n" + "\n".join(bad))


@pytest.mark.parametrize("pkg", sorted(python_packages()))
def test_no_import_cycle_inside_a_package(pkg: str) -> None:
    graph = import_graph(python_packages()[pkg])
    found = [c for c in cycles(graph) if (pkg, c) not in KNOWN_CYCLES]
    assert not found, f"{pkg}: import circle(s): " + "; ".join(describe(graph, c) for c in found)


def test_launcher_and_ros2_fallback_import_neither_way() -> None:
    """The launcher and the ros2 fallback share ament_lookup / scenario; neither imports the other."""
    graph = workspace_graph()
    assert "corhda_ros2cli.ros2_fallback" not in graph["corhda_launch.launcher"]
    assert "corhda_launch.launcher" not in graph["corhda_ros2cli.ros2_fallback"]
    for shared in ("corhda_launch.ament_lookup", "corhda_launch.scenario", "corhda_launch.launch_env"):
        assert not graph[shared] & {"corhda_launch.launcher", "corhda_ros2cli.ros2_fallback", "corhda_testing.helpers"}


def test_no_import_cycle_between_packages() -> None:
    """The packages import each other along a DAG: no package reaches itself through another's modules
    (package.xml declares each import, and colcon refuses a circle there; this names the modules)."""
    graph = workspace_graph()
    pkg_graph: dict[str, set[str]] = {}
    for mod, deps in graph.items():
        pkg_graph.setdefault(mod.split(".")[0], set()).update(d.split(".")[0] for d in deps)
    for pkg, deps in pkg_graph.items():
        deps.discard(pkg)
    found = cycles(pkg_graph)
    assert not found, "package import circle(s): " + "; ".join(describe(pkg_graph, c) for c in found)


def test_known_cycles_are_still_there() -> None:
    packages = python_packages()
    for (pkg, comp), why in KNOWN_CYCLES.items():
        assert comp in cycles(import_graph(packages[pkg])), f"{pkg}: {sorted(comp)} is no longer a circle " \
            f"({why}): delete its KNOWN_CYCLES entry"


def test_the_checks_see_a_circle_and_a_helper_import(tmp_path: Path) -> None:
    src = tmp_path / "src"
    pkg = src / "pkg_x" / "pkg_x"
    (pkg.parent / "test").mkdir(parents=True)
    (pkg.parent / "launch").mkdir()
    pkg.mkdir()
    files = {
        "pkg_x/__init__.py": "",
        "pkg_x/a.py": "from pkg_x.b import thing\n",
        "pkg_x/b.py": "def f():\n    from . import a\n",          # lazy: still a circle
        "pkg_x/c.py": "from .a import thing\nfrom pkg_x import testing\n",
        "pkg_x/d.py": "import pkg_x.testing.sub\n",
        "pkg_x/testing.py": "from pkg_x.a import thing\n",               # a helper may import production code
        "test/test_a.py": "from pkg_x.testing import thing\n",          # tests may import helpers
        "launch/x.launch.py": "from pkg_x.testing import thing\n",
        "pkg_x/e.py": "def f():\n    from corhda_testing.helpers import stop_process\n",
    }
    for rel, text in files.items():
        (src / "pkg_x" / rel).write_text(text)
    helper_pkg = src / HELPER_PACKAGE / HELPER_PACKAGE                 # the helper package may import itself
    helper_pkg.mkdir(parents=True)
    (helper_pkg / "__init__.py").write_text("")
    (helper_pkg / "helpers.py").write_text("def stop_process():\n    pass\n")
    (helper_pkg / "more.py").write_text(f"from {HELPER_PACKAGE}.helpers import stop_process\n")
    assert module_name(pkg / "__init__.py", src) == "pkg_x" and module_name(pkg / "a.py", src) == "pkg_x.a"
    assert imported_names(pkg / "b.py", src) == {"pkg_x", "pkg_x.a"}
    assert helper_imports(src) == ["pkg_x/launch/x.launch.py: pkg_x.testing",
                                        "pkg_x/launch/x.launch.py: pkg_x.testing.thing",
                                        "pkg_x/pkg_x/c.py: pkg_x.testing",
                                        "pkg_x/pkg_x/d.py: pkg_x.testing.sub",
                                        "pkg_x/pkg_x/e.py: corhda_testing.helpers",
                                        "pkg_x/pkg_x/e.py: corhda_testing.helpers.stop_process"]
    graph = import_graph(pkg, src)
    assert graph["pkg_x.c"] == {"pkg_x.a", "pkg_x.testing"}
    assert cycles(graph) == [frozenset({"pkg_x.a", "pkg_x.b"})]
    assert describe(graph, cycles(graph)[0]) == "pkg_x.a -> pkg_x.b, pkg_x.b -> pkg_x.a"

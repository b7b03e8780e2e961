"""package.xml against the code: every import of a package (library, launch files and tests) is a
declared dependency, nothing declared is unused, and every key resolves with rosdep (a workspace
package, a key ros/rosdistro defines, or one of rosdep/corhda.yaml).

Static (ast): no import is executed, so this checks packages whose dependencies are not installed.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

# import (longest dotted prefix wins) -> rosdep key; None: no dependency (stdlib of a newer Python,
# with a declared fallback)
IMPORT_KEYS: dict[str, str | None] = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "numba": "python3-numba",
    "pytest": "python3-pytest",
    "psutil": "python3-psutil",
    "qpsolvers": "python3-qpsolvers-pip",
    "rosbags": "python3-rosbags-pip",
    "ruamel.yaml": "python3-ruamel.yaml",
    "dask.distributed": "python3-distributed-pip",   # distributed pulls dask
    "compression": None,                     # compression.zstd: stdlib from Python 3.14
    "backports.zstd": "python3-backports-zstd-pip",
    "urdf_parser_py": "urdfdom_py",          # ros/urdf_parser_py's package name
    "pyads": "python3-pyads-pip",            # Beckhoff's ADS library with pyads (rosdistro: pip)
    "foxglove": "python3-foxglove-sdk-pip",  # PyPI foxglove-sdk (rosdistro releases only its C++ bridge)
    "websockets": "python3-websockets",
}

# declared keys no import shows, with the reason
RUNTIME_ONLY: dict[tuple[str, str], str] = {
    ("corhda_fd", "python3-daqp-pip"): "qpsolvers backend, chosen by name (solver='daqp')",
    ("corhda_fd", "python3-quadprog-pip"): "qpsolvers backend, chosen by name (solver='quadprog')",
    ("corhda_tools", "corhda_trajectory"): "the demo starts its trajectory_node",
    ("corhda_tools", "corhda_hw_sim"): "the demo starts its hw_sim",
    ("corhda_tools", "corhda_vision"): "the demo starts its pick_pose_publisher",
    ("corhda_bag", "corhda_msgs"): "the typestore registers its .msg files (share/corhda_msgs/msg)",
    ("corhda_bringup", "corhda_hw_sim"): "launch files start hw_sim",
    ("corhda_bringup", "corhda_control"): "launch files start hybrid_controller",
    ("corhda_bringup", "corhda_fd"): "launch files start force_distribution_node",
    ("corhda_bringup", "corhda_trajectory"): "launch files start trajectory_node",
    ("corhda_bringup", "corhda_viz"): "launch files start the TF and marker publishers",
    ("corhda_bringup", "corhda_vision"): "launch files start the pick pose publisher",
    ("corhda_viz", "urdfdom"): "test_urdf.py runs urdfdom's check_urdf on the URDFs",
    ("corhda_ros2cli", "corhda_viz"): "its discovery test starts the TF and marker publishers",
    ("corhda_ros2cli", "corhda_vision"): "its discovery test starts the pick pose publisher",
    ("corhda_ros2cli", "corhda_trajectory"): "its discovery test starts trajectory_node",
    ("corhda_ros2cli", "corhda_fd"): "its discovery test starts force_distribution_node",
}

EXEC_TAGS = ("depend", "exec_depend")
TEST_TAGS = ("depend", "exec_depend", "test_depend")
ALL_TAGS = ("depend", "exec_depend", "test_depend", "build_depend", "buildtool_depend", "build_export_depend")


def _packages() -> dict[str, Path]:
    out = {}
    for xml in sorted(SRC.glob("*/package.xml")):
        out[ET.parse(xml).getroot().findtext("name")] = xml.parent
    return out


PACKAGES = _packages()


def _python_packages() -> list[str]:
    return [n for n, d in PACKAGES.items()
            if ET.parse(d / "package.xml").getroot().findtext("export/build_type") == "ament_python"]


def _declared(pkg: str, tags: tuple[str, ...]) -> set[str]:
    root = ET.parse(PACKAGES[pkg] / "package.xml").getroot()
    return {e.text.strip() for t in tags for e in root.findall(t)}


def _imports(path: Path) -> list[tuple[str, ...]]:
    """Absolute imports of one file, each as the dotted names it may mean, most specific first
    (`from dask import distributed`: the module dask.distributed, else the name in dask)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.extend((a.name,) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.extend((f"{node.module}.{a.name}", node.module) for a in node.names)
    return out


def _key_of(module: str) -> str | None:
    """rosdep key of an imported module; '' for the standard library. KeyError: unknown import."""
    top = module.split(".")[0]
    if top in sys.stdlib_module_names or top == "__future__":
        return ""
    parts = module.split(".")
    for i in range(len(parts), 0, -1):
        prefix = ".".join(parts[:i])
        if prefix in IMPORT_KEYS:
            return IMPORT_KEYS[prefix]
    # ROS packages and the workspace's own: the import name is the package name
    return top if top in PACKAGES or top in _rosdistro()["jazzy_packages"] else _unknown(module)


def _unknown(module: str) -> str:
    raise KeyError(module)


def _rosdistro() -> dict:
    return yaml.safe_load((ROOT / "tests" / "data" / "rosdistro_keys.yaml").read_text())


def _project_keys() -> set[str]:
    return set(yaml.safe_load((ROOT / "rosdep" / "corhda.yaml").read_text()))


def _used(pkg: str) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(library keys, test keys) -> the files that need them; setup.py is ament's, not the package's."""
    lib: dict[str, set[str]] = {}
    test: dict[str, set[str]] = {}
    unknown = []
    for f in sorted(PACKAGES[pkg].rglob("*.py")):
        rel = f.relative_to(PACKAGES[pkg])
        if rel.name == "setup.py":
            continue
        into = test if rel.parts[0] == "test" else lib
        for meanings in _imports(f):
            key = _resolve(meanings)
            if key is None:
                unknown.append(f"{rel}: {meanings[-1]}")
            elif key and key != pkg:
                into.setdefault(key, set()).add(str(rel))
    assert not unknown, f"{pkg}: imports with no rosdep key in IMPORT_KEYS: {unknown}"
    return lib, test


def _resolve(meanings: tuple[str, ...]) -> str | None:
    """Key of the first meaning that has one ('' for stdlib and no-dependency imports); None: unknown."""
    for m in meanings:
        try:
            return _key_of(m) or ""
        except KeyError:
            continue
    return None


@pytest.mark.parametrize("pkg", _python_packages())
def test_every_import_is_declared(pkg):
    lib, test = _used(pkg)
    exec_deps, test_deps = _declared(pkg, EXEC_TAGS), _declared(pkg, TEST_TAGS)
    missing = {k: sorted(v) for k, v in lib.items() if k not in exec_deps}
    assert not missing, f"{pkg}/package.xml lacks exec_depend for {missing}"
    missing = {k: sorted(v) for k, v in test.items() if k not in test_deps}
    assert not missing, f"{pkg}/package.xml lacks test_depend for {missing}"


@pytest.mark.parametrize("pkg", _python_packages())
def test_nothing_declared_is_unused(pkg):
    lib, test = _used(pkg)
    unused = sorted(k for k in _declared(pkg, EXEC_TAGS) if k not in lib and (pkg, k) not in RUNTIME_ONLY)
    assert not unused, f"{pkg}/package.xml declares exec dependencies no import needs: {unused}"
    unused = sorted(k for k in _declared(pkg, ("test_depend",))
                    if k not in test and k not in lib and (pkg, k) not in RUNTIME_ONLY)
    assert not unused, f"{pkg}/package.xml declares test dependencies no test needs: {unused}"


def test_every_key_resolves_with_rosdep():
    known = _rosdistro()
    rosdistro = set(known["system_keys"]) | set(known["jazzy_packages"])
    project = _project_keys()
    assert not project & rosdistro, f"rosdep/corhda.yaml redefines rosdistro keys: {sorted(project & rosdistro)}"
    bad = sorted(f"{pkg}: {k}" for pkg in PACKAGES for k in _declared(pkg, ALL_TAGS)
                 if k not in PACKAGES and k not in rosdistro and k not in project)
    assert not bad, f"keys neither in the workspace, ros/rosdistro nor rosdep/corhda.yaml: {bad}"
    used = {k for pkg in PACKAGES for k in _declared(pkg, ALL_TAGS)}
    assert project <= used, f"rosdep/corhda.yaml defines keys no package declares: {sorted(project - used)}"
    assert all(k in IMPORT_KEYS.values() or any(k == p[1] for p in RUNTIME_ONLY) for k in project)


def test_project_rosdep_yaml_is_pip_for_each_platform():
    rules = yaml.safe_load((ROOT / "rosdep" / "corhda.yaml").read_text())
    for key, per_os in rules.items():
        assert key.endswith("-pip"), key
        for os_name in ("debian", "ubuntu"):
            packages = per_os[os_name]["pip"]["packages"]
            assert isinstance(packages, list) and packages, (key, os_name)


def test_the_checker_sees_a_missing_and_an_unused_dependency(tmp_path, monkeypatch):
    """The checks above can fail: a package importing scipy without declaring it, declaring yaml unused."""
    pkg = tmp_path / "corhda_fake"
    (pkg / "corhda_fake").mkdir(parents=True)
    (pkg / "corhda_fake" / "a.py").write_text("import numpy\nfrom scipy import linalg\n")
    (pkg / "package.xml").write_text(
        "<package format='3'><name>corhda_fake</name><exec_depend>python3-numpy</exec_depend>"
        "<exec_depend>python3-yaml</exec_depend><export><build_type>ament_python</build_type></export></package>")
    monkeypatch.setitem(PACKAGES, "corhda_fake", pkg)
    with pytest.raises(AssertionError, match="lacks exec_depend for .*python3-scipy"):
        test_every_import_is_declared("corhda_fake")
    with pytest.raises(AssertionError, match=r"no import needs: \['python3-yaml'\]"):
        test_nothing_declared_is_unused("corhda_fake")
    (pkg / "corhda_fake" / "b.py").write_text("import somethingunknown\n")
    with pytest.raises(AssertionError, match="no rosdep key"):
        _used("corhda_fake")


# --------------------------------------------------------------------------- rosdep resolution

INSTALLERS = {"apt", "pip", "source"}
PLATFORMS = (("ubuntu", "noble"), ("debian", "bookworm"))


def _overrides() -> dict:
    return yaml.safe_load((ROOT / "rosdep" / "corhda-overrides.yaml").read_text())


def _rosdistro_rules() -> dict:
    return yaml.safe_load((ROOT / "tests" / "data" / "rosdistro_rules.yaml").read_text())


def _view(sources: list[dict]) -> dict:
    """rosdep's merge of its sources in sources.list order: a key's rules for an OS come from the
    first source that has that OS; later sources only add other OSes (RosdepDefinition.reverse_merge)."""
    view: dict[str, dict] = {}
    for data in sources:
        for key, rules in data.items():
            merged = view.setdefault(key, {})
            for os_name, rule in rules.items():
                merged.setdefault(os_name, rule)
    return view


def _rosdep_resolve(view: dict, key: str, os_name: str, version: str) -> tuple[str, list[str]]:
    """(installer, packages) of ``key`` on os_name:version, as rosdep's get_rule_for_platform picks it
    (per-version rules by codename or '*', then the installer; a plain list is the OS's default, apt);
    LookupError where rosdep says 'No definition of [key] for OS version'."""
    if key in _rosdistro()["jazzy_packages"]:          # a released ROS package: jazzy's apt package
        return "apt", [f"ros-jazzy-{key.replace('_', '-')}"]
    if key not in view:
        raise LookupError(f"cannot locate rosdep definition for [{key}]")
    rule = view[key].get(os_name)
    if isinstance(rule, dict) and not set(rule) & INSTALLERS:
        rule = rule.get(version, rule.get("*"))
    if rule is None:
        raise LookupError(f"no definition of [{key}] for OS version [{os_name}:{version}]")
    if isinstance(rule, dict):
        (installer,) = set(rule) & INSTALLERS
        rule = rule[installer]
        return installer, list(rule["packages"] if isinstance(rule, dict) else rule)
    return "apt", list(rule)


def _declared_keys() -> set[str]:
    return {k for pkg in PACKAGES for k in _declared(pkg, ALL_TAGS) if k not in PACKAGES}


def test_every_key_resolves_for_ubuntu_noble_and_debian_bookworm():
    """The sources as README lists them (10-corhda.list, rosdistro's 20-default.list, 50-corhda.list):
    every key any package declares resolves on both platforms, with no --skip-keys."""
    view = _view([_overrides(), _rosdistro_rules(), yaml.safe_load((ROOT / "rosdep" / "corhda.yaml").read_text())])
    failed = []
    for os_name, version in PLATFORMS:
        for key in sorted(_declared_keys()):
            try:
                _installer, packages = _rosdep_resolve(view, key, os_name, version)
                assert packages, (key, os_name)
            except LookupError as exc:
                failed.append(str(exc))
    assert not failed, failed
    assert _rosdep_resolve(view, "python3-ruamel.yaml", "debian", "bookworm") == ("apt", ["python3-ruamel.yaml"])
    assert _rosdep_resolve(view, "python3-ruamel.yaml", "ubuntu", "noble") == ("apt", ["python3-ruamel.yaml"])
    # without our overrides, bookworm is what rosdep said (the key only: everything else resolves)
    bare = _view([_rosdistro_rules(), yaml.safe_load((ROOT / "rosdep" / "corhda.yaml").read_text())])
    with pytest.raises(LookupError, match=r"python3-ruamel.yaml\] for OS version \[debian:bookworm"):
        _rosdep_resolve(bare, "python3-ruamel.yaml", "debian", "bookworm")
    # listed after rosdistro, the overrides would be ignored for debian (first source per OS wins)
    late = _view([_rosdistro_rules(), _overrides()])
    with pytest.raises(LookupError):
        _rosdep_resolve(late, "python3-ruamel.yaml", "debian", "bookworm")


def test_overrides_keep_rosdistro_rules_and_are_listed_before_it():
    rules, distro = _overrides(), _rosdistro_rules()
    assert set(rules) <= set(_rosdistro()["system_keys"]) and set(rules) <= _declared_keys(), set(rules)
    for key, per_os in rules.items():
        for os_name, rule in per_os.items():
            old = distro[key].get(os_name)
            if isinstance(old, dict):        # per version: rosdistro's versions kept, the same packages
                assert all(rule.get(v) == r for v, r in old.items()), (key, os_name)
            else:
                assert old is None, (key, os_name, "rosdistro's rule for every version would be replaced")
    # README's source lists: the overrides before rosdistro's 20-default.list, corhda.yaml after it
    readme = (ROOT / "README.md").read_text()
    import re

    lists = dict((f, n) for f, n in re.findall(r"rosdep/([\w.-]+\.yaml).*?sources\.list\.d/([\w.-]+\.list)", readme))
    assert lists.get("corhda-overrides.yaml", "~") < "20-default.list" < lists.get("corhda.yaml", ""), lists
    assert "--skip-keys" not in readme


def test_vendored_tf2_msgs_builds_nothing_where_one_is_installed(tmp_path):
    """src/tf2_msgs's CMakeLists with a prefix holding tf2_msgs in its ament index on AMENT_PREFIX_PATH
    (a stock install): configure says so and install puts nothing in place (the real one is found)."""
    import os
    import shutil
    import subprocess

    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake not on PATH")
    stock = tmp_path / "opt_ros_jazzy"
    (stock / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (stock / "share/ament_index/resource_index/packages/tf2_msgs").write_text("")
    env = {**os.environ, "AMENT_PREFIX_PATH": f"{stock}:{os.environ.get('AMENT_PREFIX_PATH', '')}"}
    out = subprocess.run([cmake, "-S", str(SRC / "tf2_msgs"), "-B", str(tmp_path / "build"),
                          f"-DCMAKE_INSTALL_PREFIX={tmp_path / 'install'}"], env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"tf2_msgs is provided by {stock.resolve()}: this fallback builds nothing" in out.stdout, out.stdout
    inst = subprocess.run([cmake, "--install", str(tmp_path / "build")], capture_output=True, text=True, timeout=120)
    assert inst.returncode == 0, inst.stderr
    assert not (tmp_path / "install").exists() or not any((tmp_path / "install").rglob("*"))
    # tools/build.sh leaves the package out of colcon's build the same way
    build_sh = (ROOT / "tools" / "build.sh").read_text()
    assert "resource_index/packages/tf2_msgs" in build_sh and "--packages-skip tf2_msgs" in build_sh

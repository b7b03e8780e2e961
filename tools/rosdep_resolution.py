#!/usr/bin/env python3
"""Regenerate docs/rosdep_resolution.md: the real rosdep (PyPI's) on ros/rosdistro's rules, offline.

    python3 tools/rosdep_resolution.py --rosdistro GIT_DIR [--commit SHA] [--rosdep EXE] [--out FILE]

GIT_DIR is a clone of ros/rosdistro (a bare one will do); SHA defaults to the commit of
tests/data/rosdistro_keys.yaml, so the document and test_package_deps.py read the same rules. From
that commit the script takes rosdep/*.yaml, index-v4.yaml and jazzy/distribution.yaml into a
scratch directory and writes a sources.list.d of file:// URLs only, in README's order:
10-corhda.list (rosdep/corhda-overrides.yaml), rosdistro's own 20-default.list (its URLs pointed
at the copy; its one gbpdistro line, fuerte, left out) and 50-corhda.list (rosdep/corhda.yaml).
ROSDEP_SOURCE_PATH, ROSDISTRO_INDEX_URL (the copy's index-v4.yaml) and ROS_HOME point rosdep at
them; rosdep reads a distribution's distribution.yaml through the index (never its
distribution_cache URL), so nothing is fetched. Without --rosdep, rosdep is pip-installed into a
throwaway venv. Then, for ubuntu:noble and debian:bookworm: rosdep keys / resolve / install
--simulate --reinstall (every command, whatever this machine has installed), the stock-install
variant (src/tf2_msgs with COLCON_IGNORE, README: the key tf2_msgs then resolves to the distro's
package) and, to show what the overrides are for, bookworm without them.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import venv
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OSES = ("ubuntu:noble", "debian:bookworm")
DISTRO = "jazzy"
RAW = "https://raw.githubusercontent.com/ros/rosdistro/master/"


def dependents(key: str) -> list[str]:
    """The workspace packages whose package.xml declares ``key`` (any dependency tag)."""
    out = []
    for xml in sorted((ROOT / "src").glob("*/package.xml")):
        root = ET.parse(xml).getroot()
        if any((e.text or "").strip() == key for e in root if e.tag.endswith("depend")):
            out.append(root.findtext("name"))
    return out


def default_commit() -> str:
    text = (ROOT / "tests" / "data" / "rosdistro_keys.yaml").read_text()
    m = re.search(r"^rosdistro_commit:\s*([0-9a-f]{40})", text, flags=re.M)
    if not m:
        raise SystemExit("tools/rosdep_resolution.py: tests/data/rosdistro_keys.yaml names no rosdistro_commit")
    return m.group(1)


class Rosdep:
    """One rosdep executable with the scratch sources; every run recorded for the document."""

    def __init__(self, exe: str, work: Path, sources: Path) -> None:
        self.exe, self.work = exe, work
        self.env = {**os.environ, "ROSDEP_SOURCE_PATH": str(sources), "ROS_HOME": str(work / "ros_home"),
                    "HOME": str(work / "home"), "ROSDISTRO_INDEX_URL": f"file://{work}/rosdistro/index-v4.yaml",
                    "ROS_DISTRO": DISTRO, "PYTHONHASHSEED": "0"}
        self.env.pop("ROS_PYTHON_VERSION", None)

    def run(self, *args: str, cwd: Path = ROOT) -> tuple[int, str]:
        p = subprocess.run([self.exe, *args], cwd=cwd, env=self.env, capture_output=True, text=True, timeout=600)
        return p.returncode, (p.stdout + p.stderr).rstrip()

    def shown(self, text: str) -> str:
        """Output with the scratch and repository paths named, not spelled."""
        return text.replace(str(self.work), "$WORK").replace(str(ROOT), "$REPO")


def resolve_table(text: str) -> dict[str, tuple[str, str]]:
    """`rosdep resolve` output -> key: (installer, packages)."""
    out: dict[str, tuple[str, str]] = {}
    for block in re.split(r"^#ROSDEP\[", text, flags=re.M)[1:]:
        key, _, rest = block.partition("]\n")
        lines = [ln for ln in rest.splitlines() if ln.strip()]
        installer = lines[0].lstrip("#") if lines and lines[0].startswith("#") else "?"
        out[key] = (installer, " ".join(ln.strip() for ln in lines[1:]))
    return out


def sources(work: Path, overrides: bool) -> Path:
    d = work / ("sources.list.d" if overrides else "sources.no-overrides.d")
    d.mkdir()
    if overrides:
        (d / "10-corhda.list").write_text(f"yaml file://{ROOT}/rosdep/corhda-overrides.yaml\n")
    default = (work / "rosdistro" / "rosdep" / "sources.list.d" / "20-default.list").read_text()
    lines = [ln.replace(RAW, f"file://{work}/rosdistro/") for ln in default.splitlines()
             if not ln.startswith("gbpdistro")]
    (d / "20-default.list").write_text("\n".join(lines) + "\n")
    (d / "50-corhda.list").write_text(f"yaml file://{ROOT}/rosdep/corhda.yaml\n")
    return d


def stock_src(work: Path) -> Path:
    """The workspace's package.xml files, with src/tf2_msgs ignored as on a stock install (README)."""
    dst = work / "stock_ws" / "src"
    for pkg in sorted((ROOT / "src").glob("*/package.xml")):
        (dst / pkg.parent.name).mkdir(parents=True)
        shutil.copy(pkg, dst / pkg.parent.name / "package.xml")
    (dst / "tf2_msgs" / "COLCON_IGNORE").touch()
    return dst


def block(cmd: str, code: int, text: str) -> str:
    return f"```console\n$ {cmd}\n{text}\n```\nexit code {code}\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    p.add_argument("--rosdistro", required=True, help="git directory of ros/rosdistro")
    p.add_argument("--commit", default=None, help="rosdistro commit (default: tests/data/rosdistro_keys.yaml's)")
    p.add_argument("--rosdep", default=None, help="rosdep executable (default: pip install rosdep in a scratch venv)")
    p.add_argument("--out", default=str(ROOT / "docs" / "rosdep_resolution.md"))
    args = p.parse_args(argv)
    commit = args.commit or default_commit()
    with tempfile.TemporaryDirectory(prefix="corhda-rosdep-") as tmp:
        work = Path(tmp)
        (work / "rosdistro").mkdir()
        archive = subprocess.run(["git", "-C", args.rosdistro, "archive", commit, "rosdep", "index-v4.yaml",
                                  f"{DISTRO}/distribution.yaml"], capture_output=True, check=False)
        if archive.returncode:
            print(f"tools/rosdep_resolution.py: git archive {commit} of {args.rosdistro}: "
                  f"{archive.stderr.decode().strip()}", file=sys.stderr)
            return 1
        subprocess.run(["tar", "-x", "-C", str(work / "rosdistro")], input=archive.stdout, check=True)
        date = subprocess.run(["git", "-C", args.rosdistro, "show", "-s", "--format=%cI", commit],
                              capture_output=True, text=True, check=True).stdout.strip()
        exe = args.rosdep
        if exe is None:
            venv.create(work / "venv", with_pip=True)
            subprocess.run([str(work / "venv" / "bin" / "pip"), "install", "-q", "rosdep"], check=True)
            exe = str(work / "venv" / "bin" / "rosdep")
        rd = Rosdep(exe, work, sources(work, overrides=True))
        doc = ["# rosdep resolution of the workspace (generated by tools/rosdep_resolution.py)\n",
               f"The real rosdep on ros/rosdistro at commit `{commit}` ({date}), the commit of "
               "tests/data/rosdistro_keys.yaml, with this repository's `rosdep/corhda-overrides.yaml` "
               "and `rosdep/corhda.yaml`, offline: every source is a `file://` URL (the script's docstring "
               "says how; `$WORK` is its scratch directory, `$REPO` the repository). Regenerate with "
               "`python3 tools/rosdep_resolution.py --rosdistro <a clone of ros/rosdistro>`.\n"]
        _code, version = rd.run("--version")
        pip_list = subprocess.run([str(Path(exe).parent / "pip"), "list", "--format=freeze"], capture_output=True,
                                  text=True).stdout if (Path(exe).parent / "pip").exists() else ""
        libs = ", ".join(ln for ln in pip_list.split() if re.match(r"(rosdep|rosdistro|rospkg|catkin-pkg)==", ln))
        doc.append(f"rosdep {version}{f' ({libs})' if libs else ''}.\n")
        doc.append("## Sources\n")
        for f in sorted((work / "sources.list.d").iterdir()):
            doc.append(f"`{f.name}`:\n```\n{rd.shown(f.read_text()).rstrip()}\n```\n")
        failures = 0
        code, out = rd.run("update", "--rosdistro", DISTRO)
        failures += code != 0
        doc += ["## rosdep update\n", block(f"rosdep update --rosdistro {DISTRO}", code, rd.shown(out))]
        code, keys_out = rd.run("keys", "--from-paths", "src", "--ignore-src")
        failures += code != 0
        keys = sorted(set(keys_out.split()))
        doc += ["## Keys of the workspace\n",
                f"`rosdep keys --from-paths src --ignore-src` (exit code {code}): {len(keys)} keys, "
                f"{', '.join(f'`{k}`' for k in keys)}.\n"]
        tables = {}
        for os_name in OSES:
            code, out = rd.run("resolve", *keys, f"--os={os_name}", "--rosdistro", DISTRO)
            failures += code != 0
            tables[os_name] = resolve_table(out) if code == 0 else {}
            if code:
                doc.append(block(f"rosdep resolve ... --os={os_name}", code, rd.shown(out)))
        doc += ["## Every key, resolved\n", "`rosdep resolve KEY... --os=OS --rosdistro jazzy` (rosdep names the "
                "packages; whether an apt repository of the target has each `ros-jazzy-*` package is not "
                "checked here):\n",
                "| key | " + " | ".join(OSES) + " |", "|---|" + "---|" * len(OSES)]
        for k in keys:
            cells = [f"{tables[o][k][0]}: `{tables[o][k][1]}`" if k in tables[o] else "**unresolved**" for o in OSES]
            doc.append(f"| `{k}` | " + " | ".join(cells) + " |")
        doc.append("")
        doc.append("## rosdep install, simulated\n")
        doc.append("`--reinstall` lists every command whatever this machine has installed (rosdep would "
                   "otherwise leave out what its apt and pip report as present); run as root, rosdep "
                   "prints no `sudo`.\n")
        for os_name in OSES:
            cmd = ["install", "--from-paths", "src", "--ignore-src", "--simulate", "--reinstall",
                   f"--os={os_name}", "--rosdistro", DISTRO]
            code, out = rd.run(*cmd)
            failures += code != 0
            doc += [f"### {os_name}\n", block("rosdep " + " ".join(cmd), code, rd.shown(out))]
        doc.append("## A stock install: src/tf2_msgs ignored\n")
        doc.append("README's recipe for a stock Jazzy install puts `COLCON_IGNORE` in `src/tf2_msgs`; "
                   "rosdep (catkin_pkg) then skips the fallback package, and `tf2_msgs`, a dependency of "
                   f"{' and '.join(dependents('tf2_msgs'))}, becomes a key it installs (here on a copy of the "
                   "package.xml files):\n")
        stock = stock_src(work)
        code, keys2 = rd.run("keys", "--from-paths", str(stock), "--ignore-src")
        failures += code != 0
        extra = sorted(set(keys2.split()) - set(keys))
        doc.append(f"keys beyond the list above: {', '.join(f'`{k}`' for k in extra) or 'none'} "
                   f"(exit code {code}).\n")
        for os_name in OSES:
            code, out = rd.run("install", "--from-paths", str(stock), "--ignore-src", "--simulate", "--reinstall",
                               f"--os={os_name}", "--rosdistro", DISTRO)
            failures += code != 0
            tf2 = [ln.strip() for ln in out.splitlines() if "tf2" in ln]
            doc.append(f"- {os_name}: exit code {code}; {', '.join(f'`{ln}`' for ln in tf2) or 'no tf2 line'}")
        doc.append("")
        doc.append("## Debian bookworm without the overrides\n")
        doc.append("What `rosdep/corhda-overrides.yaml` is for: the same sources without `10-corhda.list`.\n")
        bare = Rosdep(exe, work, sources(work, overrides=False))
        bare.env["ROS_HOME"] = str(work / "ros_home_bare")
        code, out = bare.run("update", "--rosdistro", DISTRO)
        failures += code != 0
        cmd = ["install", "--from-paths", "src", "--ignore-src", "--simulate", "--reinstall", "--os=debian:bookworm",
               "--rosdistro", DISTRO]
        code, out = bare.run(*cmd)
        failures += code == 0            # expected to fail: rosdistro has no bookworm rule for ruamel.yaml
        doc.append(block("rosdep " + " ".join(cmd), code, bare.shown(out)))
        Path(args.out).write_text("\n".join(doc).rstrip() + "\n")
    print(f"tools/rosdep_resolution.py: wrote {args.out} ({failures} unexpected exit codes)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

"""A minimal stand-in for ros2cli on platforms without it (ROS 2 from PyPI wheels).

Implements the verbs this project needs:
  ros2 run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]
  ros2 bag record|play|info|reindex ...   (delegates to corhda_tools.bag)
  ros2 pkg prefix <package>

Where the real ros2cli is installed it shadows this (tools/setup.sh only writes the
`ros2` wrapper when `import ros2cli` fails).
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

USAGE = """usage: ros2 <verb> ...
  run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]
  bag {record,play,info,reindex} ...
  pkg prefix <package>
(CORHDA fallback for ros2cli: only these verbs exist here)"""


class Ros2FallbackError(RuntimeError):
    pass


def package_prefix(package: str) -> Path:
    """Install prefix of a package through the ament index (AMENT_PREFIX_PATH)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise Ros2FallbackError(
            f"package '{package}' not found in the ament index (AMENT_PREFIX_PATH="
            f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}); did you build and source the workspace?"
        ) from exc


def resolve_executable(package: str, executable: str) -> Path:
    prefix = package_prefix(package)
    libdir = prefix / "lib" / package
    exe = libdir / executable
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        have = sorted(p.name for p in libdir.iterdir() if os.access(p, os.X_OK)) if libdir.is_dir() else []
        raise Ros2FallbackError(
            f"no executable '{executable}' in package '{package}' ({libdir}); available: {', '.join(have) or 'none'}"
        )
    return exe


def cmd_run(argv: list[str]) -> int:
    prefix_cmd: list[str] = []
    if argv and argv[0].startswith("--prefix"):
        if "=" in argv[0]:
            prefix_cmd = shlex.split(argv[0].split("=", 1)[1])
            argv = argv[1:]
        elif len(argv) > 1:
            prefix_cmd = shlex.split(argv[1])
            argv = argv[2:]
    if len(argv) < 2:
        print("usage: ros2 run [--prefix PREFIX] <package> <executable> [args...] [--ros-args ...]",
              file=sys.stderr)
        return 2
    package, executable, rest = argv[0], argv[1], argv[2:]
    try:
        exe = resolve_executable(package, executable)
    except Ros2FallbackError as exc:
        print(f"ros2 run: {exc}", file=sys.stderr)
        return 1
    cmd = [*prefix_cmd, str(exe), *rest]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(cmd[0], cmd)
    return 0  # pragma: no cover


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if args else 2
    verb, rest = args[0], args[1:]
    if verb == "run":
        return cmd_run(rest)
    if verb == "bag":
        from corhda_tools.bag import ros2_bag_main

        return ros2_bag_main(rest)
    if verb == "pkg" and len(rest) == 2 and rest[0] == "prefix":
        try:
            print(package_prefix(rest[1]))
        except Ros2FallbackError as exc:
            print(f"ros2 pkg: {exc}", file=sys.stderr)
            return 1
        return 0
    print(f"ros2: verb '{verb}' is not available in the CORHDA fallback\n{USAGE}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())

"""Packages and executables through the ament index, as `ros2 run` finds them.

Shared by the launcher and the `ros2` fallback; imports neither (their dependency runs one way:
launcher -> ament_lookup <- ros2_fallback). No rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path


class PackageLookupError(RuntimeError):
    """A package or one of its executables is not in the ament index (one-line message)."""


def package_prefix(package: str) -> Path:
    """Install prefix of a package through the ament index (AMENT_PREFIX_PATH)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except (PackageNotFoundError, ValueError, LookupError) as exc:
        raise PackageLookupError(
            f"package '{package}' not found in the ament index (AMENT_PREFIX_PATH="
            f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}); did you build and source the workspace?"
        ) from exc


def resolve_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``; PackageLookupError naming the ones there are."""
    prefix = package_prefix(package)
    libdir = prefix / "lib" / package
    exe = libdir / executable
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        have = sorted(p.name for p in libdir.iterdir() if os.access(p, os.X_OK)) if libdir.is_dir() else []
        raise PackageLookupError(
            f"no executable '{executable}' in package '{package}' ({libdir}); available: {', '.join(have) or 'none'}"
        )
    return exe

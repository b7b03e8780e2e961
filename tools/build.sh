#!/usr/bin/env bash
# colcon build of the workspace (incremental: CMake rebuilds what changed; Python packages
# are symlink-installed, so source edits need no rebuild).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
. tools/env.sh
t0=$(date +%s)
# src/tf2_msgs is a fallback for ROS installs without tf2_msgs (the PyPI wheels): left out where an
# installed one is on AMENT_PREFIX_PATH (outside this workspace's install/; its CMakeLists checks the same)
skip=()
IFS=: read -ra _prefixes <<< "${AMENT_PREFIX_PATH:-}"
for p in "${_prefixes[@]}"; do
  case "$(realpath -m "$p")/" in "$ROOT/install/"*) continue ;; esac
  if [ -e "$p/share/ament_index/resource_index/packages/tf2_msgs" ]; then
    skip=(--packages-skip tf2_msgs)
    echo "[build] tf2_msgs is installed in $p: src/tf2_msgs (the fallback) is not built"
    break
  fi
done
colcon --log-base log/colcon build --symlink-install --base-paths src "${skip[@]}" \
  --event-handlers console_cohesion- summary+ status- \
  --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$ROOT/.venv/bin/python3" "$@"
echo "[build] done in $(( $(date +%s) - t0 )) s"

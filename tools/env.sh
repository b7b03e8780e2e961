# Source me: the CORHDA development environment (venv + workspace overlay + safe ROS defaults).
# Safe to source from scripts with `set -u`.
_corhda_nounset=0; case $- in *u*) _corhda_nounset=1; set +u;; esac
CORHDA_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export CORHDA_ROOT
if [ -f "$CORHDA_ROOT/.venv/bin/activate" ]; then
  VIRTUAL_ENV_DISABLE_PROMPT=1 . "$CORHDA_ROOT/.venv/bin/activate"
fi
case ":${AMENT_PREFIX_PATH:-}:" in *":$CORHDA_ROOT/.venv:"*) ;; *)
  export AMENT_PREFIX_PATH="$CORHDA_ROOT/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
if [ -f "$CORHDA_ROOT/install/setup.bash" ]; then
  COLCON_TRACE= . "$CORHDA_ROOT/install/setup.bash"
fi
# Never SUBNET discovery here; rclpy needs a writable log dir.
if [ "${CORHDA_ALLOW_SUBNET:-0}" != 1 ]; then
  case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" in LOCALHOST|OFF) ;; *) export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST;; esac
fi
export ROS_LOG_DIR="${ROS_LOG_DIR:-$CORHDA_ROOT/log/ros}"
# Fast DDS: user data over UDPv4, never through shared-memory ports (src/corhda_ros/corhda_ros/transport.py)
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$CORHDA_ROOT/src/corhda_ros/config/fastdds_user_data_udp.xml}"
mkdir -p "$ROS_LOG_DIR"
export MPLBACKEND="${MPLBACKEND:-Agg}"
[ "$_corhda_nounset" = 1 ] && set -u
unset _corhda_nounset

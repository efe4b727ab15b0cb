# Source this file (bash) to use the pip-only ROS 2 Jazzy environment in .venv.
# Every ROS process started from here discovers peers on this machine only and uses its own
# domain; override ROS_DOMAIN_ID / ROS_AUTOMATIC_DISCOVERY_RANGE for a real multi-host setup.
_oval_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export OVAL_VENV="${OVAL_VENV:-$_oval_root/.venv}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-37}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_oval_root/.ros_log}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Shared memory big enough for a frame of images, fast heartbeats, big socket buffers; UDP on
# the loopback only unless discovery was set to reach the subnet before sourcing this file
# (config/dds/*.xml say why; Fast DDS 2.x reads FASTRTPS_...).
if [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = "LOCALHOST" ]; then _oval_dds=localhost; else _oval_dds=subnet; fi
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_oval_root/config/dds/fastdds_$_oval_dds.xml}"
export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$FASTRTPS_DEFAULT_PROFILES_FILE}"
export AMENT_PREFIX_PATH="$OVAL_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$OVAL_VENV/bin:$PATH"
unset _oval_root _oval_dds

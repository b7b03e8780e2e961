"""The graph's DDS transport: user data over UDPv4, never through Fast DDS's shared-memory ports.

Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps (Jazzy) gives every participant a
shared-memory and a UDPv4 transport. A writer that sends to a reader's shared-memory port for the
first time, or again after the port's owner died, checks the port's listeners and sleeps
(``SharedMemGlobal::Port::healthy_check``: a third of a second and more) when a listener has not
answered since the last check, on the publishing thread: in rclpy with the GIL held, so the whole
process stops (docs/realtime.md). The profile below makes every reader announce one UDPv4 unicast
locator for user data, so no writer of the graph sends user data through a shared-memory port;
discovery traffic (Fast DDS's own threads) is unchanged. It is a Fast DDS default participant
profile (``FASTRTPS_DEFAULT_PROFILES_FILE``); other RMWs ignore it.
"""

from __future__ import annotations

import ipaddress
from collections.abc import MutableMapping
from pathlib import Path

PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
DEFAULT_ADDRESS = "127.0.0.1"
PROFILE_NAME = "fastdds_user_data_udp.xml"
CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"


def profile_xml(address: str = DEFAULT_ADDRESS) -> str:
    """The Fast DDS profile: user data of every reader on UDPv4 ``address`` (this host's
    loopback by default; a host's own interface address where the graph spans hosts)."""
    try:
        ip = ipaddress.IPv4Address(address)
    except ValueError as exc:
        raise ValueError(f"address: expected an IPv4 address, got {address!r}") from exc
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- CORHDA: user data over UDPv4, never through shared-memory ports (corhda_ros/transport.py) -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="corhda_user_data_udp" is_default_profile="true">
      <rtps>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>{ip}</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def default_profile_path() -> Path:
    """The packaged profile (source tree, or ``share/corhda_ros/config`` of an install)."""
    path = CONFIG_DIR / PROFILE_NAME
    if path.is_file():
        return path
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("corhda_ros")) / "config" / PROFILE_NAME


def with_transport_profile(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """``env`` with the packaged profile, unless it names a Fast DDS profile file already."""
    if not env.get(PROFILES_ENV):
        env[PROFILES_ENV] = str(default_profile_path())
    return env

"""The graph's Fast DDS profile: user data over UDPv4 (corhda_ros/transport.py)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from corhda_ros.transport import PROFILES_ENV, default_profile_path, profile_xml, with_transport_profile

NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def test_the_packaged_profile_is_the_generated_one_for_loopback():
    assert default_profile_path().read_text() == profile_xml("127.0.0.1")


def test_the_profile_is_a_default_participant_profile_with_one_udp_user_locator():
    root = ET.fromstring(profile_xml("10.213.7.2"))
    participant = root.find(f"{NS}profiles/{NS}participant")
    assert participant.get("is_default_profile") == "true"
    locators = participant.findall(f"{NS}rtps/{NS}defaultUnicastLocatorList/{NS}locator")
    assert [loc.find(f"{NS}udpv4/{NS}address").text for loc in locators] == ["10.213.7.2"]
    assert not participant.findall(f".//{NS}shm")


@pytest.mark.parametrize("bad", ["localhost", "10.0.0", "::1", "10.0.0.1; rm"])
def test_a_bad_address_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="address: expected an IPv4 address"):
        profile_xml(bad)


def test_an_environment_keeps_a_profile_file_it_names():
    assert with_transport_profile({})[PROFILES_ENV] == str(default_profile_path())
    assert with_transport_profile({PROFILES_ENV: ""})[PROFILES_ENV] == str(default_profile_path())
    assert with_transport_profile({PROFILES_ENV: "/site/profiles.xml"})[PROFILES_ENV] == "/site/profiles.xml"

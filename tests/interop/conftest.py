"""Fixtures shared by the interop tests. Every rclpy participant of a test uses the Fast
DDS profile of fastdds_profile.xml and the discovery range of support.DISCOVERY_RANGE
(inside the private network namespace of tests/netns.sh); see support.py."""

import json
import os
import subprocess

import pytest

from support import DISCOVERY_RANGE, FASTDDS_PROFILE, ROOT, rust_binary

# Read by Fast DDS when rclpy creates its first participant.
os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DISCOVERY_RANGE


@pytest.fixture(scope="session")
def fixture_bag(tmp_path_factory):
    """(bag path, expected JSON) written by the Rust fixture writer."""
    out = tmp_path_factory.mktemp("bag")
    bag, expected = out / "fixture.mcap", out / "fixture.json"
    cmd = [os.environ.get("HCAS_BAG_FIXTURE") or str(rust_binary("bag_fixture", example=True))]
    try:
        result = subprocess.run(
            [*cmd, str(bag), str(expected)], cwd=ROOT, capture_output=True, text=True, timeout=1800
        )
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"{' '.join(cmd)} did not finish in {e.timeout} s:\n{e.stderr}")
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stderr}"
    return bag, json.loads(expected.read_text())

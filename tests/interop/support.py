"""Helpers shared by the interop tests (imported by them and by conftest.py).

- `plain` and `differences`: any reader's decoded message as JSON-like data, and the
  exact field-by-field comparison of two such values;
- `rust_binary`: a binary or example of the workspace, built by cargo if missing;
- `msg_class`, `from_plain`: the rclpy class of `pkg/msg/Type`, and a message of it
  built from JSON-like data (the inverse of `plain`);
- `require_private_netns`, `ros_env`: the tests that open DDS participants run only
  inside `tests/netns.sh`, with the Fast DDS profile of `fastdds_profile.xml` and
  discovery over the namespace's private loopback (`DISCOVERY_RANGE`).
"""

import dataclasses
import importlib
import json
import os
import re
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
FASTDDS_PROFILE = Path(__file__).parent / "fastdds_profile.xml"
# Fast DDS's discovery range in the DDS tests. Not LOCALHOST: with it Fast DDS discovers
# over unicast only, probing a few participant ids, and a launch's 27 RustDDS
# participants are more than that (rclpy missed every topic of one or two nodes in 5 of
# 6 runs; with SUBNET 0 of 4). The tests run inside tests/netns.sh, whose only
# interface is a private loopback: the subnet is this namespace, nothing leaves it.
DISCOVERY_RANGE = "SUBNET"


def plain(value):
    """A decoded message (any reader's classes, numpy arrays, bytes) as JSON-like data."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return list(bytes(value))
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "get_fields_and_field_types"):
        # rclpy's generated classes: the .msg field names (their slots are `_name`).
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if type(value).__name__ == "array":  # array.array of an rclpy numeric sequence
        return [plain(v) for v in value.tolist()]
    if dataclasses.is_dataclass(value):
        # rosbags' classes list the .msg constants (UPPER_CASE) and __msgtype__ as fields
        # too; ROS 2 field names are lower case.
        return {
            f.name: plain(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name == f.name.lower() and not f.name.startswith("__")
        }
    slots = getattr(type(value), "__slots__", None)
    if slots:
        return {name: plain(getattr(value, name)) for name in slots}
    raise TypeError(f"cannot compare a {type(value).__name__}")


def differences(actual, expected, path):
    """'path: actual != expected' for every leaf that differs (exact comparison)."""
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            return [f"{path}: {actual!r} is not a message"]
        out = []
        for key in sorted(set(expected) | set(actual)):
            if key not in expected:
                out.append(f"{path}.{key}: decoded but not published")
            elif key not in actual:
                out.append(f"{path}.{key}: missing")
            else:
                out += differences(actual[key], expected[key], f"{path}.{key}")
        return out
    if isinstance(expected, list):
        if not isinstance(actual, list) or len(actual) != len(expected):
            return [f"{path}: {actual!r} != {expected!r}"]
        return [d for i, (a, e) in enumerate(zip(actual, expected)) for d in differences(a, e, f"{path}[{i}]")]
    if type(expected) is bool and type(actual) is not bool:
        return [f"{path}: {actual!r} is not a bool"]
    return [] if actual == expected else [f"{path}: {actual!r} != {expected!r}"]


@lru_cache(maxsize=None)
def _target_dir():
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout
    return Path(json.loads(out)["target_directory"])


def rust_binary(name, example=False):
    """target/debug/<name> (or examples/<name>): what `cargo test --workspace` builds,
    which tests/run-all.sh runs first; built the same way (so nothing is rebuilt with
    other features) when missing."""
    path = _target_dir() / "debug" / ("examples" if example else "") / name
    if not path.exists():
        result = subprocess.run(
            ["cargo", "test", "--workspace", "--no-run", "--offline", "--quiet"],
            cwd=ROOT, capture_output=True, text=True, timeout=1800,
        )
        assert result.returncode == 0, f"cargo test --no-run failed:\n{result.stderr}"
    assert path.exists(), f"{path} was not built by `cargo test --workspace --no-run`"
    return path


def require_private_netns():
    """Fails (never skips) outside tests/netns.sh: these tests open DDS participants."""
    if os.environ.get("HCAS_NETNS") != "1":
        pytest.fail(
            "this test opens DDS participants: run it inside the private network namespace, "
            "`bash tests/netns.sh .venv/bin/python -m pytest tests/interop`"
        )


def ros_env(domain_id):
    """The environment of a node process of a test on `domain_id`."""
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE=DISCOVERY_RANGE,
        FASTDDS_DEFAULT_PROFILES_FILE=str(FASTDDS_PROFILE),
        RUST_BACKTRACE="1",
    )
    return env


def msg_class(type_name):
    """The rclpy class of `pkg/msg/Type` (or `pkg/Type`)."""
    parts = type_name.split("/")
    package, name = parts[0], parts[-1]
    return getattr(importlib.import_module(f"{package}.msg"), name)


_FIELD = re.compile(r"(?:sequence<([^,>]+)(?:, \d+)?>|([^\[]+)\[\d*\]|(.+))")


def from_plain(cls, value):
    """A message of rclpy class `cls` holding the JSON-like `value` (field names of the
    .msg; nested messages as objects, arrays as lists)."""
    msg = cls()
    for name, field_type in cls.get_fields_and_field_types().items():
        v = value[name]
        seq, arr, single = _FIELD.fullmatch(field_type).groups()
        base = seq or arr or single
        if "/" in base:
            nested = msg_class(base)
            v = [from_plain(nested, e) for e in v] if (seq or arr) else from_plain(nested, v)
        elif base == "octet":
            v = [bytes([e]) for e in v] if (seq or arr) else bytes([v])
        setattr(msg, name, v)
    return msg

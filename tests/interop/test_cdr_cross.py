"""CDR both ways, for every hcas_msgs type (and rosgraph_msgs/Clock,
visualization_msgs/MarkerArray): rclpy 9.1.2 against the Rust crate.

The values are those of the fixture bag (nodes/bag/examples/bag_fixture.rs: every
type, non-trivial values, and a JSON of exactly what it wrote, with the Rust crate's
CDR bytes in the bag). For each message:
- rclpy builds it from the JSON and `serialize_message` gives the Rust bytes (except
  alignment padding, which Rust writes as zeros and Fast CDR may leave unset, and the
  up to 3 bytes Fast CDR appends to make the length a multiple of 4);
- rclpy's `deserialize_message` of the Rust bytes gives the JSON values;
- the Rust crate decodes rclpy's bytes to the JSON values and encodes them back to its
  own bytes (msgs/examples/cdr_cross.rs).

No DDS participant is opened.
"""

import json
import subprocess

import pytest
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message

from support import differences, from_plain, msg_class, plain, rust_binary

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")


def byte_differences(python, rust):
    """Offsets where the bytes differ, except where Rust wrote a zero (padding); Fast CDR
    also pads the whole message to a multiple of 4 bytes, Rust does not."""
    if len(python) % 4 == 0 and 0 < len(python) - len(rust) < 4:
        python = python[: len(rust)]
    if len(python) != len(rust):
        return [f"length {len(python)} (rclpy) != {len(rust)} (Rust)"]
    return [f"@{i}: rclpy {p:02x} != Rust {r:02x}" for i, (p, r) in enumerate(zip(python, rust)) if p != r and r != 0]


def test_every_type_crosses_both_ways(fixture_bag):
    bag, expected = fixture_bag
    rust_bytes = {}
    with open(bag, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            rust_bytes[(channel.topic, message.log_time)] = message.data
    cases = [(m["type"], m["value"], rust_bytes[(m["topic"], m["log_time_ns"])]) for m in expected["messages"]]
    types = {t for t, _, _ in cases}
    assert {
        "hcas_msgs/msg/" + n
        for n in [
            "Conflict", "ConflictStatus", "HeadingRateCommand", "Intent", "Obstacle",
            "ObstacleArray", "ReferencePath", "ReferenceRevision", "State2D", "UavState",
        ]
    } <= types, sorted(types)

    problems, python_bytes = [], []
    for type_name, value, rust in cases:
        cls = msg_class(type_name)
        msg = from_plain(cls, value)
        py = serialize_message(msg)
        python_bytes.append(py)
        problems += [f"{type_name} bytes {d}" for d in byte_differences(py, rust)[:5]]
        problems += differences(plain(deserialize_message(rust, cls)), value, f"{type_name} (rclpy reads Rust)")

    lines = "".join(f"{t} {py.hex()}\n" for (t, _, _), py in zip(cases, python_bytes))
    result = subprocess.run(
        [str(rust_binary("cdr_cross", example=True))], input=lines, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    replies = [json.loads(r) for r in result.stdout.splitlines()]
    assert len(replies) == len(cases)
    for (type_name, value, rust), reply in zip(cases, replies):
        if "error" in reply:
            problems.append(f"{type_name}: Rust cannot read rclpy's bytes: {reply['error']}")
            continue
        problems += differences(reply["value"], value, f"{type_name} (Rust reads rclpy)")
        if bytes.fromhex(reply["cdr"]) != rust:
            problems.append(f"{type_name}: Rust re-encodes rclpy's message to other bytes")
    assert not problems, "\n".join(problems[:40])

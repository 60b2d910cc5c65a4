"""An hcas bag as the ecosystem's MCAP readers see it.

Run after tests/interop/setup.sh:
    source build/interop-env.sh && .venv/bin/python -m pytest tests/interop/test_bag_readers.py -q

The fixture writer (nodes/bag/examples/bag_fixture.rs, through hcas_bag's BagWriter)
writes a bag with one or more messages of every hcas_msgs type, rosgraph_msgs/Clock and
visualization_msgs/MarkerArray, and a JSON file of exactly what it wrote. Each reader
must decode every message, and every field must equal the JSON:
- mcap (1.6.0) + mcap-ros2-support (0.6.0): the Python reader and ROS 2 decoder Foxglove
  publishes; the bag's profile, schemas, encodings, QoS metadata, statistics and the
  hcas_run metadata record are checked too;
- rosbags (0.11.9) AnyReader on the bare .mcap, with the types registered from the bag's
  ros2msg schemas (get_types_from_msg);
- Foxglove's npm libraries (@mcap/core indexed reader, @foxglove/rosmsg,
  @foxglove/rosmsg2-serialization), through tests/interop/foxglove/check_bag.mjs.

The fixture writer is the example `bag_fixture` that `cargo test --workspace` builds
(conftest.py), unless HCAS_BAG_FIXTURE names another binary.
"""

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from support import ROOT, differences, plain, rust_binary

FOXGLOVE = Path(__file__).parent / "foxglove"


def by_key(expected):
    return {(m["topic"], m["log_time_ns"]): m for m in expected["messages"]}


def typestore_of(bag):
    """A rosbags typestore with the types of `bag`'s own ros2msg schemas, as a tool
    without hcas_msgs installed would get them."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    typestore = get_typestore(Stores.EMPTY)
    types = {}
    with open(bag, "rb") as f:
        for schema in make_reader(f).get_summary().schemas.values():
            types.update(get_types_from_msg(schema.data.decode(), schema.name))
    typestore.register(types)
    return typestore


def test_mcap_ros2_support_decodes_every_message(fixture_bag):
    bag, expected = fixture_bag
    want = by_key(expected)
    problems, last = [], -1
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(expected["messages"])
        assert len(summary.chunk_indexes) > 1
        assert summary.statistics.chunk_count == len(summary.chunk_indexes)
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg", schema.name
            assert schema.name.count("/") == 2 and "/msg/" in schema.name, schema.name
        names = sorted(s.name for s in summary.schemas.values())
        assert len(names) == len(set(names)), "one schema per type"
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr", channel.topic
            profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert isinstance(profiles, list) and len(profiles) == 1, channel.topic
            assert set(profiles[0]) == {
                "history", "depth", "reliability", "durability", "deadline", "lifespan",
                "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
            }
            assert all(isinstance(profiles[0][k], int) for k in ("history", "reliability", "durability", "liveliness"))
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            key = (channel.topic, message.log_time)
            assert message.log_time >= last, "log-time order"
            last = message.log_time
            m = want.pop(key, None)
            if m is None:
                problems.append(f"{key}: not published")
                continue
            assert schema.name == m["type"], key
            assert message.publish_time == m["publish_time_ns"], key
            problems += differences(plain(decoded), m["value"], f"{channel.topic}@{message.log_time}")
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    problems += [f"{k}: published but not read" for k in want]
    assert not problems, "\n".join(problems)
    assert metadata == expected["metadata"]


def test_rosbags_anyreader_decodes_every_message(fixture_bag):
    from rosbags.highlevel import AnyReader

    bag, expected = fixture_bag
    typestore = typestore_of(bag)

    want = by_key(expected)
    problems, last = [], -1
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert {c.topic for c in reader.connections} == {m["topic"] for m in expected["messages"]}
        for connection, timestamp, raw in reader.messages():
            assert timestamp >= last, "log-time order"
            last = timestamp
            key = (connection.topic, timestamp)
            m = want.pop(key, None)
            if m is None:
                problems.append(f"{key}: not published")
                continue
            assert connection.msgtype == m["type"], key
            decoded = reader.deserialize(raw, connection.msgtype)
            problems += differences(plain(decoded), m["value"], f"{connection.topic}@{timestamp}")
    problems += [f"{k}: published but not read" for k in want]
    assert not problems, "\n".join(problems)


def test_foxglove_npm_libraries_decode_every_message(fixture_bag):
    bag, _ = fixture_bag
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Foxglove npm check needs Node.js >= 20 and npm")
    # tests/interop/setup.sh installs them (the tests run without network access).
    assert (FOXGLOVE / "node_modules").is_dir(), "tests/interop/foxglove is not installed: run tests/interop/setup.sh"
    expected_json = bag.with_suffix(".json")
    result = subprocess.run(
        ["node", "check_bag.mjs", str(bag), str(expected_json)],
        cwd=FOXGLOVE,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, f"check_bag.mjs:\n{result.stdout}\n{result.stderr}"
    assert "messages on" in result.stdout, result.stdout


SAMPLE = ROOT / "bags" / "paper-sample.mcap"


def test_foxglove_npm_libraries_decode_the_sample_launch_bag(tmp_path):
    """The committed sample (a lockstep `hcas launch`) through Foxglove's readers: every
    message equals what mcap-ros2-support decodes (written as check_bag.mjs's JSON)."""
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the Foxglove npm check needs Node.js >= 20 and npm")
    assert (FOXGLOVE / "node_modules").is_dir(), "tests/interop/foxglove is not installed: run tests/interop/setup.sh"
    messages = []
    with open(SAMPLE, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            messages.append(
                {
                    "topic": channel.topic,
                    "type": schema.name,
                    # Strings: wall-clock ns exceed what a JSON number carries into JS.
                    "log_time_ns": str(message.log_time),
                    "publish_time_ns": str(message.publish_time),
                    "value": plain(decoded),
                }
            )
    expected_json = tmp_path / "sample.json"
    expected_json.write_text(json.dumps({"metadata": metadata, "messages": messages}))
    result = subprocess.run(
        ["node", "check_bag.mjs", str(SAMPLE), str(expected_json)],
        cwd=FOXGLOVE, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, f"check_bag.mjs:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    assert f"{len(messages)} messages" in result.stdout or "messages on" in result.stdout, result.stdout


def test_sample_bag_decodes_fully_and_both_readers_agree():
    """The committed sample (a lockstep `hcas launch` of the paper scenario): every
    message decodes with mcap-ros2-support and with rosbags (types from the bag's own
    schemas); the two readers give the same values for every message; and /uav<i>/state
    holds steps 0..=steps (the hcas_run record's), each once or as identical resends."""
    from rosbags.highlevel import AnyReader

    assert SAMPLE.exists(), f"{SAMPLE} is missing (see docs: the sample bag)"
    assert SAMPLE.stat().st_size < 2 * 1024 * 1024
    via_mcap = {}
    with open(SAMPLE, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        run = {m.name: dict(m.metadata) for m in reader.iter_metadata()}["hcas_run"]
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            via_mcap.setdefault(channel.topic, []).append((message.log_time, plain(decoded)))
        assert summary.statistics.message_count == sum(len(v) for v in via_mcap.values())
    typestore = typestore_of(SAMPLE)
    via_rosbags = {}
    with AnyReader([SAMPLE], default_typestore=typestore) as reader:
        for connection, timestamp, raw in reader.messages():
            decoded = reader.deserialize(raw, connection.msgtype)
            via_rosbags.setdefault(connection.topic, []).append((timestamp, plain(decoded)))
    assert set(via_mcap) == set(via_rosbags)
    problems = []
    for topic, msgs in via_mcap.items():
        other = sorted(via_rosbags[topic], key=lambda m: m[0])
        mine = sorted(msgs, key=lambda m: m[0])
        if len(mine) != len(other):
            problems.append(f"{topic}: {len(mine)} messages via mcap, {len(other)} via rosbags")
            continue
        for (t1, a), (t2, b) in zip(mine, other):
            if t1 != t2:
                problems.append(f"{topic}: log time {t1} != {t2}")
            problems += differences(a, b, f"{topic}@{t1}")
    assert not problems, "\n".join(problems[:50])

    steps = int(run["steps"])
    uav_ids = [int(i) for i in yaml.safe_load(run["uav_ids"])] if run["uav_ids"].startswith("[") else [
        int(i) for i in run["uav_ids"].split(",")
    ]
    for uav in uav_ids:
        states = via_mcap[f"/uav{uav}/state"]
        by_step = {}
        for _, s in states:
            if s["step"] in by_step:
                assert by_step[s["step"]] == s, f"/uav{uav}/state step {s['step']}: a resend that differs"
            by_step[s["step"]] = s
        assert sorted(by_step) == list(range(steps + 1)), f"/uav{uav}/state steps"
        for k, s in by_step.items():
            assert s["uav_id"] == uav
            stamp = s["header"]["stamp"]
            assert stamp["sec"] * 10**9 + stamp["nanosec"] == round(k * float(run["period_s"]) * 1e9)
            assert s["speed"] > 0
    truth_steps = sorted({m["step"] for _, m in via_mcap["/world/truth"]})
    assert truth_steps == list(range(steps + 1))


def test_a_killed_recording_recovered_by_hcas_reads_in_mcap_and_rosbags(tmp_path):
    """`hcas bag recover` of the sample bag cut at 60 %: a finished bag (summary,
    statistics, chunk indexes) that mcap and rosbags read whole, holding exactly the
    sample's messages of the complete chunks (same topics, times and bytes)."""
    from rosbags.highlevel import AnyReader

    data = SAMPLE.read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    fixed = tmp_path / "fixed.mcap"
    result = subprocess.run(
        [str(rust_binary("hcas")), "bag", "recover", str(cut), "-o", str(fixed)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]

    with open(SAMPLE, "rb") as f:
        original = {(c.topic, m.log_time): m.data for _, c, m in make_reader(f).iter_messages()}
    with open(fixed, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "a finished, indexed bag"
        got = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            got[(channel.topic, message.log_time)] = message.data
        assert summary.statistics.message_count == len(got)
    assert 0 < len(got) < len(original)
    assert all(original.get(k) == v for k, v in got.items()), "the sample's own messages"

    with AnyReader([fixed], default_typestore=typestore_of(fixed)) as reader:
        count = 0
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    assert count == len(got)

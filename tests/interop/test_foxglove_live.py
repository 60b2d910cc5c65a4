"""The run live in Foxglove: `hcas simulate --foxglove` and `hcas launch --foxglove` read
by a client of the Foxglove WebSocket protocol (foxglove_client.py: websockets, and
mcap-ros2-support decoding each message with the schema the server advertised, as the
Foxglove app does). The launch test opens DDS participants, so the suite runs inside
tests/netns.sh; the server listens on the namespace's loopback only.

- every topic of the fleet is advertised with its ROS 2 type, ros2msg schema and cdr
  encoding; the server has the `time` capability and its clock is the run's sim time;
- `/uav1/state` and `/viz` decode, stamped with their step's sim time (the log time);
- a client that subscribes late still gets each UAV's reference path (latched);
- over DDS, every `/uav1/state` served live equals the bag's message of that step.
"""

import asyncio
import re
import subprocess
import threading

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from foxglove_client import listen
from support import ROOT, plain, require_private_netns, ros_env, rust_binary
from test_live_launch import SCENARIO, UAVS, all_topics, launch

# params/paper.yaml: vehicle.period_s.
PERIOD_NS = 100_000_000
URL = re.compile(r"Foxglove WebSocket server on (ws://\S+)")


class Served:
    """An hcas command started with `--foxglove 127.0.0.1:0`: its URL from stderr, and
    its whole output once it ends."""

    def __init__(self, proc):
        self.proc = proc
        self.lines = []
        self.url = None
        self._found = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if not self._found.wait(120) or self.url is None:
            self.proc.kill()
            pytest.fail(f"no Foxglove server URL in the output:\n{self.output()}")

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)
            m = URL.search(line)
            if m and self.url is None:
                self.url = m.group(1)
                self._found.set()
        self._found.set()

    def output(self):
        return "".join(self.lines)[-6000:]

    def finish(self, timeout_s):
        try:
            code = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            pytest.fail(f"did not end in {timeout_s} s:\n{self.output()}")
        self._reader.join(10)
        assert code == 0, f"exit {code}:\n{self.output()}"


def check_channels(channels, expected):
    assert set(channels) == set(expected), (set(channels) ^ set(expected))
    for topic, type_name in expected.items():
        c = channels[topic]
        assert (c["schemaName"], c["encoding"], c["schemaEncoding"]) == (type_name, "cdr", "ros2msg"), c
        # The schema is the type's own definition first, then its dependencies.
        assert c["schema"].strip(), topic


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def check_states(states, uav_id):
    steps = [m.step for _, m in states]
    assert steps == sorted(set(steps)), "steps out of order or repeated"
    for log_time, m in states:
        assert m.uav_id == uav_id
        assert stamp_ns(m.header) == m.step * PERIOD_NS == log_time


def test_a_simulated_run_served_live_decodes_as_its_schemas_say():
    proc = subprocess.Popen(
        [str(rust_binary("hcas")), "simulate", "--scenario", str(SCENARIO), "--steps", "300", "--rate", "10",
         "--no-bag", "--foxglove=127.0.0.1:0"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    served = Served(proc)
    topics = ["/uav1/state", "/viz", "/uav1/reference_path", "/uav3/reference_path"]

    def done(got):
        return all(len(got.messages.get(t, [])) >= 20 for t in ["/uav1/state", "/viz"]) and all(
            got.messages.get(t) for t in topics[2:]
        )

    # Subscribed once the run is 2 s of sim time in: the reference paths were sent at
    # step 0, before this client asked for them.
    got = asyncio.run(listen(served.url, topics, done, 60, subscribe_when=lambda g: any(t > 2e9 for t in g.times)))
    served.finish(120)

    assert "time" in got.server_info["capabilities"], got.server_info
    check_channels(got.channels, all_topics())
    states = got.messages["/uav1/state"]
    check_states(states, 1)
    assert states[0][1].step > 20, "subscribed after 2 s of sim time"
    assert got.times == sorted(got.times) and got.times[-1] >= states[-1][0]
    for t in topics[2:]:
        log_time, path = got.messages[t][0]
        assert path.uav_id == int(t[4]) and path.step < states[0][1].step, (t, path.step)
        assert len(path.points) > 10 and path.spacing > 0
    _, viz = got.messages["/viz"][-1]
    arrows = {m.id for m in viz.markers if m.ns == "uav"}
    assert arrows == set(UAVS), arrows
    assert {m.header.frame_id for m in viz.markers} == {"world"}


def bag_messages(bag, topic):
    factory = DecoderFactory()
    out = {}
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[factory])
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=[topic]):
            out[decoded.step] = plain(decoded)
    return out


def test_a_launch_served_live_gives_the_bag_s_messages(tmp_path):
    require_private_netns()
    steps, domain = 60, 65
    bags = tmp_path / "bags"
    served = Served(launch(domain, tmp_path, "--steps", str(steps), "--bag-dir", str(bags),
                           "--foxglove=127.0.0.1:0"))
    topics = ["/uav1/state", "/viz"]

    def done(got):
        return any(m.step == steps for _, m in got.messages.get("/uav1/state", []))

    got = asyncio.run(listen(served.url, topics, done, 300))
    served.finish(300)

    check_channels(got.channels, {**all_topics(), "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"})
    states = got.messages["/uav1/state"]
    check_states(states, 1)
    (bag,) = bags.glob("*.mcap")
    recorded = bag_messages(bag, "/uav1/state")
    # The client subscribed before step 0: the recorder waits for every topic first.
    assert [m.step for _, m in states] == sorted(recorded) == list(range(steps + 1))
    for _, m in states:
        assert plain(m) == recorded[m.step], m.step
    # /viz is served though the default recording leaves it out.
    assert got.messages["/viz"]
    assert all(c.topic != "/viz" for c in make_reader(open(bag, "rb")).get_summary().channels.values())


def test_a_replayed_bag_served_live_gives_its_messages_at_their_log_times(tmp_path):
    require_private_netns()
    bag = ROOT / "bags" / "paper-sample.mcap"
    recorded = bag_messages(bag, "/uav1/state")
    # --delay: the publishers (and the server's channels) exist 3 s before the first
    # message, time for the client to subscribe.
    served = Served(subprocess.Popen(
        [str(rust_binary("hcas")), "replay", str(bag), "--rate", "2", "--delay", "3", "--foxglove=127.0.0.1:0"],
        cwd=ROOT, env=ros_env(66), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    ))

    def done(got):
        return len(got.messages.get("/uav1/state", [])) == len(recorded)

    got = asyncio.run(listen(served.url, ["/uav1/state"], done, 60))
    served.finish(60)
    # A subscription sent the moment its channel is advertised is accepted (the server
    # knows the channel before it advertises it: vendor/README.md, foxglove).
    assert got.statuses == [], got.statuses
    # Subscribed in the 3 s of --delay, before the first message and its time broadcast.
    assert got.subscribed_after_times == 0, (got.subscribed_after_times, served.output())
    assert "/uav1/state" in got.messages, (len(got.channels), served.output())
    states = got.messages["/uav1/state"]
    assert [m.step for _, m in states] == sorted(recorded)
    with open(bag, "rb") as f:
        log_times = [m.log_time for _, _, m in make_reader(f).iter_messages(topics=["/uav1/state"])]
    assert [t for t, _ in states] == log_times
    for _, m in states:
        assert plain(m) == recorded[m.step], m.step

"""Real rclpy 9.1.2 (Fast DDS) against running hcas nodes. Opens DDS participants, so it
runs only inside the private network namespace (tests/run-all.sh does that):

    bash tests/netns.sh .venv/bin/python -m pytest tests/interop/test_live_launch.py -q

- rclpy subscribes to every topic of a lockstep `hcas launch` of the paper scenario, and
  every message it decodes equals the one the launch's recorder wrote to the bag for the
  same topic and step (field by field), on a large share of the steps;
- an rclpy node is the inner layer: the arbiters' `cmd/reactive` is remapped to the topic
  it publishes, and every inner-layer command the fleet applied is its own;
- rclpy's graph lists all 26 nodes in their namespaces with their topics, and its
  parameter client lists, gets and sets a parameter of each node; a set the node's own
  parser refuses is refused;
- an rclpy `/clock` publisher drives a Rust node's sim time.

Each test uses its own DDS domain.
"""

import json
import shutil
import signal
import subprocess
import time
import warnings

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from mcap.reader import make_reader

from support import ROOT, differences, msg_class, plain, require_private_netns, ros_env, rust_binary

# rclpy imports lark, which still uses modules Python 3.11 deprecates.
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

SCENARIO = ROOT / "params" / "scenarios" / "paper.yaml"
UAVS = [1, 2, 3, 4, 5]
NODES_PER_UAV = ["path_planner", "conflict_detector", "dmpc_controller", "reactive_guard", "arbiter"]
# Every topic of the fleet and its type (DESIGN.md; nodes/ros_nodes/src/topics.rs).
PER_UAV_TOPICS = {
    "state": "hcas_msgs/msg/UavState",
    "detections": "hcas_msgs/msg/ObstacleArray",
    "reference_path": "hcas_msgs/msg/ReferencePath",
    "reference_revision": "hcas_msgs/msg/ReferenceRevision",
    "cmd/track": "hcas_msgs/msg/HeadingRateCommand",
    "conflicts": "hcas_msgs/msg/ConflictStatus",
    "cmd/dmpc": "hcas_msgs/msg/HeadingRateCommand",
    "cmd/reactive": "hcas_msgs/msg/HeadingRateCommand",
    "cmd": "hcas_msgs/msg/HeadingRateCommand",
}
GLOBAL_TOPICS = {
    "/fleet/intent": "hcas_msgs/msg/Intent",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/viz": "visualization_msgs/msg/MarkerArray",
    "/world/truth": "hcas_msgs/msg/ObstacleArray",
}
# params/paper.yaml: vehicle.max_heading_rate_rad_s.
MAX_HEADING_RATE = 0.6
# Deep enough for /fleet/intent (five messages a step) to hold 400 steps: a lockstep
# launch does not wait for an rclpy subscriber, which may fall behind while it decodes.
QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=2000,
)
# reference_path is published when it changes, transient-local (as ROS 2 paths and maps).
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)


def all_topics():
    topics = {f"/uav{i}/{name}": t for i in UAVS for name, t in PER_UAV_TOPICS.items()}
    topics.update(GLOBAL_TOPICS)
    return topics


class Rclpy:
    """rclpy initialised on one domain: a node and its executor."""

    def __init__(self, name, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until(self, done, timeout_s, what):
        end = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < end, f"{what} within {timeout_s} s"
            self.executor.spin_once(timeout_sec=0.02)

    def result(self, future, timeout_s, what):
        self.spin_until(future.done, timeout_s, what)
        return future.result()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def launch(domain_id, tmp_path, *args):
    """`hcas launch` of the paper scenario, started on `domain_id`."""
    cmd = [str(rust_binary("hcas")), "launch", "--scenario", str(SCENARIO), "--work-dir", str(tmp_path / "work"), *args]
    return subprocess.Popen(
        cmd, cwd=ROOT, env=ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def spin_while_running(ros, proc, timeout_s):
    """Spins rclpy until the launch ends; its exit status and output."""
    end = time.monotonic() + timeout_s
    while proc.poll() is None:
        if time.monotonic() > end:
            proc.kill()
            pytest.fail(f"the launch did not end within {timeout_s} s:\n{proc.stdout.read()[-6000:]}")
        ros.executor.spin_once(timeout_sec=0.02)
    output = proc.stdout.read()
    ros.spin_for(0.5)  # what is still in flight
    return proc.returncode, output


NODES = ("sensing_sim", *NODES_PER_UAV)


def node_errors(output):
    """The lines in which a node reported the error it exited with (`<node>: <error>`,
    see `hcas_ros_nodes::node_main`), which a backtrace can push out of the output's tail."""
    prefixes = tuple(f"{n}: " for n in NODES)
    lines = [line for line in output.splitlines() if line.startswith(prefixes)]
    return "".join(f"{line}\n" for line in lines) + ("...\n" if lines else "")


def run_launch(ros, domain_id, tmp_path, args, timeout_s, reset):
    """A lockstep launch to its end, with rclpy spinning. Once in the CI runs so far the
    fleet never finished discovery with an rclpy participant present (an input of step 0
    missing for 30 s, nothing to do with what is tested here): then `reset()` clears what
    the test collected and the launch runs once more, with a warning."""
    for attempt in (1, 2):
        code, output = spin_while_running(ros, launch(domain_id, tmp_path, *args), timeout_s)
        if code == 0:
            return output
        if attempt == 1 and "for step 0 within" in output:
            warnings.warn(f"discovery did not complete before step 0; launching again:\n{output[-2000:]}")
            reset()
            continue
        pytest.fail(f"hcas launch failed ({code}):\n{node_errors(output)}{output[-6000:]}")


def step_key(msg):
    """Which step (and UAV) a message is of: the key recorded and received messages
    are matched on. A reference path, published every step and recorded once per
    revision, is matched on its revision."""
    if hasattr(msg, "revision"):
        return (msg.uav_id, "revision", msg.revision)
    if hasattr(msg, "step"):
        return (getattr(msg, "uav_id", None), msg.step)
    if hasattr(msg, "clock"):
        return (msg.clock.sec, msg.clock.nanosec)
    stamp = msg.markers[0].header.stamp  # /viz: every marker carries the step's stamp
    return (stamp.sec, stamp.nanosec)


def test_rclpy_receives_every_topic_with_the_recorded_values(tmp_path):
    require_private_netns()
    steps, domain = 200, 61
    topics = all_topics()
    ros = Rclpy("hcas_interop_echo", domain)
    received = {topic: [] for topic in topics}
    try:
        for topic, type_name in topics.items():
            ros.node.create_subscription(
                msg_class(type_name),
                topic,
                lambda raw, t=topic: received[t].append(raw),
                LATCHED_QOS if topic.endswith("/reference_path") else QOS,
                raw=True,
            )

        def reset():
            for got in received.values():
                got.clear()
            shutil.rmtree(tmp_path / "bags", ignore_errors=True)

        # `-a`: /viz too.
        run_launch(ros, domain, tmp_path, ["--steps", str(steps), "--bag-dir", str(tmp_path / "bags"), "-a"], 600, reset)
    finally:
        ros.close()

    bags = list((tmp_path / "bags").glob("*.mcap"))
    assert len(bags) == 1, bags
    recorded = {topic: {} for topic in topics}
    with open(bags[0], "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic in recorded:
                msg = deserialize_message(message.data, msg_class(topics[channel.topic]))
                recorded[channel.topic].setdefault(step_key(msg), []).append(plain(msg))

    problems = []
    for topic, type_name in topics.items():
        cls = msg_class(type_name)
        got = [deserialize_message(raw, cls) for raw in received[topic]]
        # /viz keeps only the newest picture (depth 1), /clock is one per step,
        # reference_path one per revision; every other topic is one message per step
        # (and per UAV on /fleet/intent).
        per_step = 5 if topic == "/fleet/intent" else 1
        least = 10 if topic == "/viz" else 1 if topic.endswith("/reference_path") else steps * per_step // 2
        if len(got) < least:
            problems.append(f"{topic}: rclpy received {len(got)} messages, expected at least {least}")
        if topic.endswith("/reference_path") and len(got) > steps // 10:
            problems.append(f"{topic}: {len(got)} messages in {steps} steps: not published on change only")
        for msg in got:
            candidates = recorded[topic].get(step_key(msg), [])
            if not candidates:
                problems.append(f"{topic} {step_key(msg)}: received but not in the bag")
            elif all(differences(plain(msg), c, topic) for c in candidates):
                problems += differences(plain(msg), candidates[0], f"{topic} {step_key(msg)}")[:5]
            if topic.endswith("/cmd") and not abs(msg.heading_rate) <= MAX_HEADING_RATE + 1e-12:
                problems.append(f"{topic} step {msg.step}: |u| = {abs(msg.heading_rate)} > {MAX_HEADING_RATE}")
            if topic.startswith("/uav"):
                expected_uav = int(topic.split("/")[1][3:])
                if msg.uav_id != expected_uav:
                    problems.append(f"{topic}: uav_id {msg.uav_id}")
    assert not problems, "\n".join(problems[:40])


SWAPPED_RATE = 0.4321  # no layer of ours commands this


def test_an_rclpy_inner_layer_swapped_in_by_remapping_is_applied(tmp_path):
    require_private_netns()
    steps, domain = 600, 62
    ros = Rclpy("reactive_alt", domain)
    ConflictStatus = msg_class("hcas_msgs/msg/ConflictStatus")
    HeadingRateCommand = msg_class("hcas_msgs/msg/HeadingRateCommand")
    answered = []
    try:
        for i in UAVS:
            pub = ros.node.create_publisher(HeadingRateCommand, f"/uav{i}/cmd/reactive_alt", QOS)

            def answer(status, pub=pub):
                # An inner layer: a command for every step, valid only in inner conflicts.
                cmd = HeadingRateCommand(
                    header=status.header,
                    uav_id=status.uav_id,
                    step=status.step,
                    layer=HeadingRateCommand.REACTIVE,
                    heading_rate=SWAPPED_RATE,
                    valid=status.inner,
                )
                pub.publish(cmd)
                answered.append((status.uav_id, status.step, status.inner))

            ros.node.create_subscription(ConflictStatus, f"/uav{i}/conflicts", answer, QOS)
        summary_file = tmp_path / "summary.json"
        args = [
            "--steps", str(steps), "--no-bag", "--summary", str(summary_file),
            "--", "--ros-args", "-r", "arbiter:cmd/reactive:=cmd/reactive_alt",
        ]
        run_launch(ros, domain, tmp_path, args, 900, answered.clear)
    finally:
        ros.close()

    # Lockstep: every arbiter waited for the rclpy layer's answer at every step.
    assert len(answered) >= len(UAVS) * steps, len(answered)
    summary = json.loads(summary_file.read_text())
    applied = [
        u["heading_rate_rad_s"] for f in summary["frames"] for u in f["uavs"] if u["layer"] == "reactive"
    ]
    assert applied, f"no inner conflict in {steps} steps (inner answers: {sum(a[2] for a in answered)})"
    assert all(u == SWAPPED_RATE for u in applied), sorted(set(applied))


def expected_nodes():
    nodes = {("sensing_sim", "/")}
    nodes |= {(name, f"/uav{i}") for i in UAVS for name in NODES_PER_UAV}
    return nodes


# What each node publishes (relative names in its namespace), checked in rclpy's graph.
PUBLISHES = {
    "sensing_sim": {"/clock": "rosgraph_msgs/msg/Clock", "/viz": "visualization_msgs/msg/MarkerArray"},
    "path_planner": {
        "reference_path": "hcas_msgs/msg/ReferencePath",
        "reference_revision": "hcas_msgs/msg/ReferenceRevision",
        "cmd/track": "hcas_msgs/msg/HeadingRateCommand",
    },
    "conflict_detector": {"conflicts": "hcas_msgs/msg/ConflictStatus"},
    "dmpc_controller": {"cmd/dmpc": "hcas_msgs/msg/HeadingRateCommand"},
    "reactive_guard": {"cmd/reactive": "hcas_msgs/msg/HeadingRateCommand"},
    "arbiter": {"cmd": "hcas_msgs/msg/HeadingRateCommand", "/fleet/intent": "hcas_msgs/msg/Intent"},
}


def test_rclpy_graph_and_parameter_client_see_every_node(tmp_path):
    require_private_netns()
    domain = 63
    ros = Rclpy("hcas_interop_graph", domain)
    proc = launch(domain, tmp_path, "--steps", "1000000", "--no-bag")
    try:
        want = expected_nodes()
        ros.spin_until(
            lambda: want <= set(ros.node.get_node_names_and_namespaces()), 90, "all 26 nodes in rclpy's graph"
        )
        problems = []
        # /clock has one type on the graph (`ros2 topic echo` and `hz` refuse a topic of two): the
        # nodes' readers of it (their own and ros2-client's) and the simulator's writer.
        ros.spin_until(
            lambda: ros.node.count_subscribers("/clock") >= 2 * len(want) - 1 and ros.node.count_publishers("/clock"),
            60,
            "every node's /clock readers",
        )
        clock_types = dict(ros.node.get_topic_names_and_types()).get("/clock")
        if clock_types != ["rosgraph_msgs/msg/Clock"]:
            problems.append(f"/clock has the types {clock_types}")
        # reference_path is offered transient-local: a subscriber that joins the running
        # fleet late still gets the path in force (as `ros2 topic echo` does, which
        # adapts its QoS to the publishers').
        offered = [i.qos_profile.durability for i in ros.node.get_publishers_info_by_topic("/uav1/reference_path")]
        if offered != [DurabilityPolicy.TRANSIENT_LOCAL]:
            problems.append(f"/uav1/reference_path offered with durability {offered}")
        ReferencePath = msg_class("hcas_msgs/msg/ReferencePath")
        late = []
        ros.node.create_subscription(ReferencePath, "/uav1/reference_path", late.append, LATCHED_QOS)
        ros.spin_until(lambda: late, 30, "the reference path in force, subscribed late")
        if not (late[0].uav_id == 1 and len(late[0].points) > 10 and late[0].spacing > 0):
            problems.append(f"/uav1/reference_path, subscribed late: {late[0]}")
        for name, ns in sorted(want):
            pubs = dict(ros.node.get_publisher_names_and_types_by_node(name, ns))
            subs = dict(ros.node.get_subscriber_names_and_types_by_node(name, ns))
            for topic, type_name in PUBLISHES[name].items():
                full = topic if topic.startswith("/") else f"{ns.rstrip('/')}/{topic}"
                if type_name not in pubs.get(full, []):
                    problems.append(f"{ns}/{name}: publishes {full} [{type_name}]? graph has {pubs.get(full)}")
            if name == "arbiter" and "hcas_msgs/msg/ConflictStatus" not in subs.get(f"{ns}/conflicts", []):
                problems.append(f"{ns}/{name}: no subscription to {ns}/conflicts in {sorted(subs)}")

            fqn = f"{ns.rstrip('/')}/{name}"
            client = AsyncParameterClient(ros.node, fqn)
            assert client.wait_for_services(timeout_sec=30), f"{fqn}: parameter services"
            listed = ros.result(client.list_parameters(), 30, f"{fqn} list_parameters").result.names
            for key in ("use_sim_time", "stepping.timeout_s"):
                if key not in listed:
                    problems.append(f"{fqn}: {key} not listed ({len(listed)} listed)")
            got = ros.result(client.get_parameters(["stepping.timeout_s"]), 30, f"{fqn} get").values
            timeout_s = got[0].double_value
            if timeout_s != 30.0:  # params/paper.yaml
                problems.append(f"{fqn}: stepping.timeout_s = {got[0]}")
            ok = ros.result(
                client.set_parameters([Parameter("stepping.timeout_s", value=timeout_s + 5.0)]), 30, f"{fqn} set"
            ).results[0]
            if not ok.successful:
                problems.append(f"{fqn}: a valid set was refused: {ok.reason}")
            now = ros.result(client.get_parameters(["stepping.timeout_s"]), 30, f"{fqn} get").values
            if now[0].double_value != timeout_s + 5.0:
                problems.append(f"{fqn}: after the set, stepping.timeout_s = {now[0].double_value}")
            bad = ros.result(
                client.set_parameters([Parameter("stepping.timeout_s", value=-1.0)]), 30, f"{fqn} set"
            ).results[0]
            if bad.successful or "stepping.timeout_s" not in bad.reason:
                problems.append(f"{fqn}: stepping.timeout_s = -1 was not refused by name: {bad}")
        assert proc.poll() is None, f"the launch ended early:\n{proc.stdout.read()}"
        assert not problems, "\n".join(problems)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
        ros.close()


def test_an_rclpy_clock_drives_a_rust_nodes_sim_time():
    require_private_netns()
    domain = 64
    # hcas_ros's test node republishes `in` on `out` stamped with its node clock, which
    # follows /clock (use_sim_time is declared true).
    node = subprocess.Popen(
        [str(rust_binary("hcas_ros_test_node")), "--ros-args", "-p", "gain:=1.0", "-p", "count:=1", "-p", "mode:=echo"],
        env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    ros = Rclpy("hcas_interop_clock", domain)
    try:
        Clock = msg_class("rosgraph_msgs/msg/Clock")
        UavState = msg_class("hcas_msgs/msg/UavState")
        clock = ros.node.create_publisher(Clock, "/clock", QOS)
        into = ros.node.create_publisher(UavState, "/in", QOS)
        stamps = []
        ros.node.create_subscription(UavState, "/out", lambda m: stamps.append(m.header.stamp), QOS)
        for sec, nanosec in [(42, 500_000_000), (43, 250_000_000)]:
            t = Clock()
            t.clock.sec, t.clock.nanosec = sec, nanosec

            def follows():
                clock.publish(t)
                into.publish(UavState(uav_id=7, step=sec))
                return any((s.sec, s.nanosec) == (sec, nanosec) for s in stamps)

            ros.spin_until(follows, 30, f"the Rust node's sim time reaching {sec}.{nanosec:09d} s")
        assert node.poll() is None, node.stdout.read()
        # Before its first /clock the node's time read 0; it never ran ahead of /clock.
        assert all(s.sec in (0, 42, 43) for s in stamps), [(s.sec, s.nanosec) for s in stamps]
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
        ros.close()


def test_the_largest_messages_stay_well_under_the_fast_dds_limit():
    """Rust → rclpy messages over ~300 kB need bigger Fast DDS socket buffers
    (ros2-python-interop.md); the sample bag (a paper-scenario launch) says how big
    hcas messages get."""
    sizes = {}
    with open(ROOT / "bags" / "paper-sample.mcap", "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            sizes[channel.topic] = max(sizes.get(channel.topic, 0), len(message.data))
    largest = max(sizes, key=sizes.get)
    assert sizes[largest] < 150_000, (largest, sizes[largest])

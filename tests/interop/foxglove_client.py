"""A client of the Foxglove WebSocket protocol (`foxglove.sdk.v1`, the subprotocol of the
Foxglove SDK's server), written from the protocol's specification with `websockets`: it
reads the server's advertisements, subscribes to channels by topic and decodes each
message with its advertised ros2msg schema through mcap-ros2-support, as the Foxglove
app decodes a ROS 2 channel.

    python foxglove_client.py ws://127.0.0.1:8765 /uav1/state /viz

prints one line per decoded message.
"""

import asyncio
import json
import struct
import sys
from dataclasses import dataclass, field

import websockets
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

SUBPROTOCOL = "foxglove.sdk.v1"
# Binary opcodes of the server's messages.
MESSAGE_DATA = 1
TIME = 2


@dataclass
class Received:
    """What a client heard: the advertised channels by topic, each topic's decoded
    messages with their log times, the server's time broadcasts and its status
    messages (warnings and errors, such as a refused subscription)."""

    server_info: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    messages: dict = field(default_factory=dict)
    times: list = field(default_factory=list)
    statuses: list = field(default_factory=list)
    # How many time broadcasts had come when the client subscribed (None: never).
    subscribed_after_times: int | None = None


def _decoder(channel):
    schema = Schema(
        id=channel["id"],
        name=channel["schemaName"],
        encoding=channel["schemaEncoding"],
        data=channel["schema"].encode(),
    )
    decode = DecoderFactory().decoder_for(channel["encoding"], schema)
    if decode is None:
        raise AssertionError(f"no decoder for {channel['topic']}: {channel['encoding']} / {channel['schemaEncoding']}")
    return decode


async def listen(url, topics, done, timeout_s, subscribe_when=None):
    """Connects to `url`, subscribes to `topics` once all are advertised (and, if given,
    once `subscribe_when(received)` is true), and receives until `done(received)` or
    `timeout_s`. Returns the `Received`."""
    got = Received()
    decoders = {}
    subscriptions = {}
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        subscribed = False
        while not done(got):
            left = deadline - loop.time()
            if left <= 0:
                break
            try:
                frame = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            except websockets.ConnectionClosed:
                break
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    got.server_info = op
                elif op["op"] == "advertise":
                    for c in op["channels"]:
                        got.channels[c["topic"]] = c
                elif op["op"] == "status":
                    got.statuses.append(op)
                elif op["op"] == "unadvertise":
                    for cid in op["channelIds"]:
                        for t, c in list(got.channels.items()):
                            if c["id"] == cid:
                                del got.channels[t]
            else:
                if frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    topic = subscriptions[sub]
                    msg = decoders[topic](frame[13:])
                    got.messages.setdefault(topic, []).append((log_time, msg))
                elif frame[0] == TIME:
                    (t,) = struct.unpack_from("<Q", frame, 1)
                    got.times.append(t)
            ready = all(t in got.channels for t in topics)
            if not subscribed and ready and (subscribe_when is None or subscribe_when(got)):
                subs = []
                for i, t in enumerate(topics, start=1):
                    c = got.channels[t]
                    decoders[t] = _decoder(c)
                    subscriptions[i] = t
                    subs.append({"id": i, "channelId": c["id"]})
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                subscribed = True
                got.subscribed_after_times = len(got.times)
    return got


def main(argv):
    url, topics = argv[1], argv[2:]
    got = asyncio.run(listen(url, topics, lambda g: False, 10.0))
    for t in topics:
        for log_time, m in got.messages.get(t, []):
            print(t, log_time, m)


if __name__ == "__main__":
    main(sys.argv)

"""A Foxglove WebSocket client for the tests: advertised channels, subscriptions, decoding.

It speaks the subset of the Foxglove WebSocket protocol a viewer needs, as the Foxglove app
does: the server advertises its channels (JSON ``advertise``: topic, encoding, schema name and
schema), the client subscribes to some (``subscribe``), the server sends binary message
frames (opcode 1, subscription id, log time, payload). Payloads are decoded with the schema
the server advertised: ``protobuf`` through its FileDescriptorSet (the Foxglove SDK's
message types), ``json`` as JSON. The Foxglove SDK names the protocol ``foxglove.sdk.v1``
(the former ``foxglove.websocket.v1``, the same messages).
"""
from __future__ import annotations

import base64
import contextlib
from dataclasses import dataclass
import json
import struct
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')  # opcode, subscription id, log time (ns)
POLL_S = 0.05  # s, wall: longest wait for one frame in poll()


@dataclass(frozen=True)
class AdvertisedChannel:
    """One channel of the server's ``advertise``."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


@dataclass(frozen=True)
class Received:
    """One decoded message."""

    log_time_ns: int
    message: Any
    """A protobuf message (``protobuf`` channels) or the decoded JSON (``json`` channels)."""


def protobuf_type(schema_name: str, descriptor_set: bytes) -> type:
    """The message class of ``schema_name`` from a serialised FileDescriptorSet."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decode(channel: AdvertisedChannel, payload: bytes) -> Any:
    """Decode one payload of ``channel`` with its advertised schema."""
    if channel.encoding == 'json':
        return json.loads(payload)
    if channel.encoding == 'protobuf':
        return protobuf_type(channel.schema_name,
                             base64.b64decode(channel.schema)).FromString(payload)
    raise ValueError(f'{channel.topic}: encoding {channel.encoding!r} not supported here')


def decode_sdk(message: Any) -> Any:
    """A Foxglove SDK message object as protobuf (the SDK's objects expose no fields)."""
    schema = type(message).get_schema()
    return protobuf_type(schema.name, schema.data).FromString(message.encode())


class FoxgloveClient:
    """Connects to ``url``; :meth:`poll` takes one frame and records what it carries."""

    def __init__(self, url: str, open_timeout_s: float = 10.0) -> None:
        self._stack = contextlib.ExitStack()
        self.ws = self._stack.enter_context(connect(
            url, subprotocols=[SUBPROTOCOL], open_timeout=open_timeout_s, max_size=None))
        self.server_info: dict | None = None
        self.channels: dict[str, AdvertisedChannel] = {}
        self.received: dict[str, list[Received]] = {}
        self._subscriptions: dict[int, AdvertisedChannel] = {}

    def __enter__(self) -> 'FoxgloveClient':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self._stack.close()

    def subscribe(self, topics: list[str]) -> None:
        """Subscribe to advertised ``topics`` (``KeyError`` for one not advertised)."""
        subscriptions = []
        for topic in topics:
            channel = self.channels[topic]
            sub_id = len(self._subscriptions) + 1
            self._subscriptions[sub_id] = channel
            subscriptions.append({'id': sub_id, 'channelId': channel.id})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subscriptions}))

    def poll(self, timeout_s: float = POLL_S) -> None:
        """Receive at most one frame (waiting up to ``timeout_s``) and record it."""
        try:
            frame = self.ws.recv(timeout=timeout_s)
        except TimeoutError:
            return
        if isinstance(frame, str):
            self._on_text(json.loads(frame))
            return
        opcode, sub_id, log_time = _HEADER.unpack_from(frame)
        if opcode != MESSAGE_DATA or sub_id not in self._subscriptions:
            return
        channel = self._subscriptions[sub_id]
        self.received.setdefault(channel.topic, []).append(
            Received(log_time, decode(channel, frame[_HEADER.size:])))

    def _on_text(self, msg: dict) -> None:
        if msg.get('op') == 'serverInfo':
            self.server_info = msg
        elif msg.get('op') == 'advertise':
            for c in msg['channels']:
                self.channels[c['topic']] = AdvertisedChannel(
                    c['id'], c['topic'], c['encoding'], c['schemaName'],
                    c.get('schemaEncoding', ''), c['schema'])
        elif msg.get('op') == 'unadvertise':
            gone = set(msg['channelIds'])
            self.channels = {t: c for t, c in self.channels.items() if c.id not in gone}

    def latest(self, topic: str) -> Any:
        """The latest decoded message of ``topic``, or None."""
        got = self.received.get(topic)
        return got[-1].message if got else None

# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
A minimal Foxglove WebSocket client for the tests: RFC 6455 over a socket, 127.0.0.1 only.

It does what Foxglove does when it opens a live connection: the HTTP upgrade with the
SDK's subprotocol, then reads ``serverInfo`` and ``advertise`` (JSON text frames), sends
``subscribe`` and collects the binary ``message data`` frames (opcode 1, subscription id,
log time, payload). A reader thread fills ``advertised`` and ``messages``; tests poll them.
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
import socket
import struct
import threading
from typing import Any

SUBPROTOCOL = "foxglove.sdk.v1"  # foxglove-sdk 0.30's name of the foxglove.websocket.v1 protocol
MESSAGE_DATA = 0x01  # binary opcode of a server's message data


class FoxgloveClient:
    """Connect to ``127.0.0.1:port``; ``subscribe(topic)``, then read ``messages[topic]``."""

    def __init__(self, port: int, timeout: float = 5.0) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((
            f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
            f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n").encode())
        self._buf = b""
        while b"\r\n\r\n" not in self._buf:
            self._buf += self._recv()
        head, self._buf = self._buf.split(b"\r\n\r\n", 1)
        lines = head.decode("latin-1").split("\r\n")
        if " 101 " not in lines[0]:
            raise ConnectionError(f"upgrade refused: {head.decode('latin-1')!r}")
        fields = {k.strip().lower(): v.strip()
                  for k, _, v in (x.partition(":") for x in lines[1:])}
        accept = base64.b64encode(hashlib.sha1(
            (key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11").encode()).digest()).decode()
        if fields.get("sec-websocket-accept") != accept:
            raise ConnectionError("bad Sec-WebSocket-Accept")
        self.protocol = fields.get("sec-websocket-protocol", "")
        self.server_info: dict[str, Any] = {}
        self.advertised: dict[str, dict[str, Any]] = {}  # topic -> channel
        self.messages: dict[str, list[tuple[int, bytes]]] = {}  # topic -> (log time, payload)
        self._subscribed: dict[int, str] = {}  # subscription id -> topic
        self._lock = threading.Lock()
        self.closed = False
        self._thread = threading.Thread(target=self._read_loop, daemon=True)
        self._thread.start()

    def _recv(self) -> bytes:
        data = self.sock.recv(1 << 16)
        if not data:
            raise ConnectionError("server closed the connection")
        return data

    def _need(self, n: int) -> None:
        while len(self._buf) < n:
            self._buf += self._recv()

    def _frame(self) -> tuple[int, bytes]:
        self._need(2)
        first, second = self._buf[0], self._buf[1]
        size, offset = second & 0x7F, 2
        if size == 126:
            self._need(4)
            size, offset = struct.unpack(">H", self._buf[2:4])[0], 4
        elif size == 127:
            self._need(10)
            size, offset = struct.unpack(">Q", self._buf[2:10])[0], 10
        self._need(offset + size)  # server frames are never masked
        payload, self._buf = self._buf[offset:offset + size], self._buf[offset + size:]
        return first & 0x0F, payload

    def _read_loop(self) -> None:
        try:
            while True:
                opcode, payload = self._frame()
                if opcode == 0x1:
                    self._on_text(json.loads(payload))
                elif opcode == 0x2 and payload and payload[0] == MESSAGE_DATA:
                    sub_id, log_time = struct.unpack_from("<IQ", payload, 1)
                    with self._lock:
                        topic = self._subscribed.get(sub_id)
                        if topic is not None:
                            self.messages.setdefault(topic, []).append((log_time, payload[13:]))
                elif opcode == 0x8:
                    break
        except (OSError, ConnectionError, ValueError):
            pass
        self.closed = True

    def _on_text(self, msg: dict[str, Any]) -> None:
        with self._lock:
            if msg.get("op") == "serverInfo":
                self.server_info = msg
            elif msg.get("op") == "advertise":
                for channel in msg["channels"]:
                    self.advertised[channel["topic"]] = channel

    def send_json(self, msg: dict[str, Any]) -> None:
        """Send one masked text frame (clients must mask)."""
        data, mask = json.dumps(msg).encode(), os.urandom(4)
        size = len(data)
        head = bytes([0x81]) + (bytes([0x80 | size]) if size < 126
                                else bytes([0x80 | 126]) + struct.pack(">H", size))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def subscribe(self, topic: str) -> None:
        """Subscribe an advertised topic (KeyError if it was not advertised yet)."""
        with self._lock:
            channel = self.advertised[topic]
            sub_id = len(self._subscribed) + 1
            self._subscribed[sub_id] = topic
        self.send_json({"op": "subscribe",
                        "subscriptions": [{"id": sub_id, "channelId": channel["id"]}]})

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        """Return a copy of what arrived on ``topic`` so far."""
        with self._lock:
            return list(self.messages.get(topic, ()))

    def close(self) -> None:
        """Close the socket (the reader thread ends)."""
        try:
            self.sock.close()
        except OSError:
            pass
        self._thread.join(timeout=2.0)

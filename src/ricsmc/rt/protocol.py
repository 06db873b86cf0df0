"""The UDP twin protocol (``ricsmc twin-server``, backend ``udp://HOST:PORT``); standard library only.

Every datagram starts with the header ``<4sBBHIq``: magic ``b"RSMC"``, version (1), type, flags (0),
sequence number (uint32), timestamp (int64, the sender's ``CLOCK_REALTIME`` in ns at sampling or sending;
client and server share the machine: loopback only). Little-endian, no padding.

====== ============= ====================================================================================
type   direction     payload after the header
====== ============= ====================================================================================
HELLO  client→server ``<d`` the client's sample time [s]; the server starts a session (a fresh twin) and
                     streams to the sender's address
ACK    server→client ``<dB`` the server's sample time [s], the plant's state size nx
CMD    client→server ``<3dI`` inputs u1, u2, u3 [MU], sequence number of the measurement they answer;
                     header seq = the client's period
SAFE   any→server    none: inputs to 0 at once (the watchdog sends it); the server keeps them there
MEAS   server→client ``<2dBB12d`` measured angles psi, phi [rad], stop contact in the last period (0/1),
                     nx, the true state (first nx of 12; the twin's truth for logs, NaN when unknown);
                     header seq = the server's period since HELLO, timestamp = the sampling time
STATS  both          request: none; reply: UTF-8 JSON of the server's counters (packets sent, faults
                     injected, the last sequence number, when it applied a SAFE)
BYE    client→server none: the server sends the packets it still holds, then STATS, and ends the session
====== ============= ====================================================================================

The server samples, sends and then integrates on its own clock: it is a rig on the network, not a
request-response simulator. Fault injection (seeded) acts on MEAS only: loss, duplication, reordering (a
packet held until the next one has gone) and delay spikes (held for the spike's length and until a later one
has gone).
"""

from __future__ import annotations

import socket
import struct
import time
from typing import Any

__all__ = ["MAGIC", "VERSION", "HEADER", "HELLO", "ACK", "CMD", "SAFE", "MEAS", "STATS", "BYE", "MAX_NX",
           "CMD_FMT", "MEAS_FMT", "ACK_FMT", "HELLO_FMT", "header", "pack_safe", "SafeSender"]  # fmt: skip

MAGIC = b"RSMC"
VERSION = 1
HEADER = struct.Struct("<4sBBHIq")
HELLO, ACK, CMD, SAFE, MEAS, STATS, BYE = 1, 2, 3, 4, 5, 6, 7
MAX_NX = 12
HELLO_FMT = struct.Struct("<d")
ACK_FMT = struct.Struct("<dB")
CMD_FMT = struct.Struct("<3dI")
MEAS_FMT = struct.Struct(f"<2dBB{MAX_NX}d")


def header(kind: int, seq: int, t_ns: int) -> bytes:
    """A header of type ``kind``."""
    return HEADER.pack(MAGIC, VERSION, kind, 0, seq & 0xFFFFFFFF, t_ns)


def pack_safe(t_ns: int) -> bytes:
    """A SAFE datagram."""
    return header(SAFE, 0, t_ns)


class SafeSender:
    """The UDP backend's safe action in the watchdog process (:func:`ricsmc.rt.watchdog.action_spec`): three SAFE
    datagrams to the twin server on each trip. ``params``: ``host``, ``port``."""

    def __init__(self, params: dict[str, Any]):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.addr = (str(params["host"]), int(params["port"]))

    def apply(self) -> None:
        for _ in range(3):
            try:
                self.sock.sendto(pack_safe(time.time_ns()), self.addr)
            except OSError:
                pass

    def close(self) -> None:
        self.sock.close()

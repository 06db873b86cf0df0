"""``udp://HOST:PORT``: a twin server (``ricsmc twin-server``) as the plant, over loopback UDP.

Each read drains every datagram that arrived (non-blocking), classifies each MEAS by its sequence number and
its age (kernel receive timestamp minus the server's sampling time, both CLOCK_REALTIME on this machine) and
keeps the newest: a *duplicate* repeats a sequence number already received; a *reordered* one arrives after
a higher one; a *late* one is older than ``realtime.udp.late_after_s`` on arrival. When nothing new arrived
the last measurement is held (``held_periods``); after ``max_stale_s`` without one the read fails. *Lost*
are the sequence numbers up to the server's last one (from its closing STATS) never received.
"""

from __future__ import annotations

import socket
import struct
import time
from typing import Any

import numpy as np

from ..._config import ConfigError
from .. import protocol as P
from ..server import check_loopback
from ..watchdog import action_spec
from . import BackendClass, BackendError, BaseBackend

__all__ = ["UdpBackend", "BACKEND"]

_TS = struct.Struct("@qq")  # struct timespec (SO_TIMESTAMPNS)
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux value; Python 3.11 lacks the name


class UdpBackend(BaseBackend):
    """Client of a twin server at ``HOST:PORT`` (loopback only); reads ``[realtime.udp]``."""

    name = "udp"
    spec_syntax = "udp://HOST:PORT"
    config_key = "udp"
    applies_disturbances = True  # the server's twin integrates the scenario's disturbance torques

    @classmethod
    def parse_arg(cls, rest: str, spec: str) -> str | None:
        return rest[3:] if rest.startswith("://") else None

    def __init__(self, arg: str, cfg: Any):
        host, sep, port = arg.rpartition(":")
        if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(f"--backend udp://HOST:PORT needs a host and a port in 1..65535, got udp://{arg}")
        try:
            self.addr = (check_loopback(host, "udp backend host"), int(port))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        self.cfg = self.section(cfg)
        self.sock: socket.socket | None = None
        self.state: np.ndarray = np.zeros(0)
        self.hit = 0
        self.buf = bytearray(2048)
        self.cmd = bytearray(P.HEADER.size + P.CMD_FMT.size)
        self.c: dict[str, float] = {"received": 0, "duplicated": 0, "reordered": 0, "late": 0, "lost": 0,
                                    "held_periods": 0, "stale_max_s": 0.0}  # fmt: skip
        self.server_stats: dict[str, Any] = {}
        self.ages = np.zeros(200_000)
        self.n_ages = 0
        self.late_ages: list[float] = []  # ages of the late datagrams [s] (the first 1000)

    def describe(self) -> str:
        return f"udp://{self.addr[0]}:{self.addr[1]}"

    def open(self, run: Any, clock: Any) -> None:
        sc = run.scenario
        self.ts = float(sc.Ts)
        self.late_ns = int((self.cfg.late_after_s or 2.0 * self.ts) * 1e9)
        self.stale_ns = int(self.cfg.max_stale_s * 1e9)
        cap = run.n + int(round(sc.realtime.safe_ramp_s / sc.Ts)) + 100_000
        self.seen = bytearray(cap)
        self.max_seq = -1
        self.last_new = 0
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock = s
        self.view = memoryview(self.buf)
        nx = sc.profile.nx
        self.state = np.full(nx, np.nan)
        self.y = np.zeros(2)
        s.sendto(P.header(P.HELLO, 0, time.time_ns()) + P.HELLO_FMT.pack(self.ts), self.addr)
        s.settimeout(self.cfg.connect_timeout_s)
        try:
            t_end = time.monotonic() + self.cfg.connect_timeout_s
            got_ack = False
            while True:
                data = s.recv(2048)
                kind = P.HEADER.unpack_from(data)[2]
                if kind == P.ACK:
                    ts_srv, nx_srv = P.ACK_FMT.unpack_from(data, P.HEADER.size)
                    if abs(ts_srv - self.ts) > 1e-12 or nx_srv != nx:
                        raise BackendError(f"the server at {self.describe()} runs Ts = {ts_srv:g} s, nx = {nx_srv}; "
                                           f"this scenario has Ts = {self.ts:g} s, nx = {nx}")  # fmt: skip
                    got_ack = True
                elif kind == P.MEAS and got_ack:
                    self._take(data, time.time_ns(), len(data))
                    break
                if time.monotonic() > t_end:
                    raise TimeoutError
        except TimeoutError:
            s.close()
            raise BackendError(
                f"no answer from the twin server at {self.describe()} within "
                f"{self.cfg.connect_timeout_s:g} s (is `ricsmc twin-server` running?)"
            ) from None
        except OSError as exc:
            s.close()
            raise BackendError(f"twin server at {self.describe()}: {exc}") from None
        s.setblocking(False)
        self.last_new = time.monotonic_ns()

    def _take(self, data: Any, rx_ns: int, n: int) -> None:
        """Classify one MEAS datagram and keep it when it is the newest."""
        if n < P.HEADER.size + P.MEAS_FMT.size:
            return
        magic, _v, kind, _f, seq, t_ns = P.HEADER.unpack_from(data)
        if magic != P.MAGIC or kind != P.MEAS:
            return
        c = self.c
        c["received"] += 1
        if seq >= len(self.seen):
            return
        if self.seen[seq]:
            c["duplicated"] += 1
            return
        self.seen[seq] = 1
        age = rx_ns - t_ns
        if age > self.late_ns:
            c["late"] += 1
            if len(self.late_ages) < 1000:
                self.late_ages.append(round(age * 1e-9, 6))
        if self.n_ages < self.ages.size:  # preallocated: no list growth per datagram
            self.ages[self.n_ages] = age * 1e-9
            self.n_ages += 1
        if seq < self.max_seq:
            c["reordered"] += 1
            return
        self.max_seq = seq
        vals = P.MEAS_FMT.unpack_from(data, P.HEADER.size)
        self.y[0], self.y[1] = vals[0], vals[1]
        self.hit = vals[2]
        nx = vals[3]
        self.state[:] = vals[4 : 4 + nx]
        self.fresh = True

    def arm(self) -> None:
        """Take what arrived during the set-up, so the first period starts with a fresh measurement."""
        self.last_new = time.monotonic_ns()
        self.read(-1, np.zeros(2))
        self.last_new = time.monotonic_ns()

    def read(self, k: int, y: np.ndarray) -> None:
        s = self.sock
        assert s is not None
        self.fresh = False
        while True:
            try:
                n, anc, _flags, _addr = s.recvmsg_into([self.view], 64)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                raise BackendError(f"receive from {self.describe()}: {exc}") from None
            rx = time.time_ns()
            for level, typ, data in anc:
                if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS:
                    sec, nsec = _TS.unpack_from(data)
                    rx = sec * 1_000_000_000 + nsec
            self._take(self.buf, rx, n)
        now = time.monotonic_ns()
        if self.fresh:
            self.last_new = now
        else:
            self.c["held_periods"] += 1
            stale = now - self.last_new
            self.c["stale_max_s"] = max(self.c["stale_max_s"], stale * 1e-9)
            if self.stale_ns and stale > self.stale_ns:
                raise BackendError(f"no new measurement from {self.describe()} for {stale * 1e-9:.3f} s "
                                   f"(realtime.udp.max_stale_s = {self.cfg.max_stale_s:g})")  # fmt: skip
        y[0], y[1] = self.y[0], self.y[1]

    def write(self, k: int, u: np.ndarray) -> None:
        s = self.sock
        assert s is not None
        P.HEADER.pack_into(self.cmd, 0, P.MAGIC, P.VERSION, P.CMD, 0, k & 0xFFFFFFFF, time.time_ns())
        P.CMD_FMT.pack_into(self.cmd, P.HEADER.size, u[0], u[1], u[2], max(self.max_seq, 0))
        try:
            s.sendto(self.cmd, self.addr)
        except OSError as exc:
            raise BackendError(f"send to {self.describe()}: {exc}") from None

    def safe(self) -> None:
        if self.sock is None:
            return
        for _ in range(3):
            self.sock.sendto(P.pack_safe(time.time_ns()), self.addr)

    def close(self) -> None:
        s = self.sock
        if s is None:
            return
        try:
            self.safe()
            s.sendto(P.header(P.BYE, 0, time.time_ns()), self.addr)
            t_end = time.monotonic() + 3.0
            s.settimeout(0.05)
            big = bytearray(65536)  # STATS may be longer than a MEAS buffer
            self.buf, self.view = big, memoryview(big)
            while time.monotonic() < t_end:  # the held datagrams, then the server's counters
                try:
                    n, anc, _f, _a = s.recvmsg_into([self.view], 64)
                except TimeoutError:
                    continue
                kind = P.HEADER.unpack_from(self.buf)[2]
                if kind == P.STATS:
                    import json

                    self.server_stats = json.loads(bytes(self.buf[P.HEADER.size : n]).decode())
                    break
                rx = time.time_ns()
                for level, typ, data in anc:
                    if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS:
                        sec, nsec = _TS.unpack_from(data)
                        rx = sec * 1_000_000_000 + nsec
                self._take(self.buf, rx, n)
        finally:
            s.close()
            self.sock = None
        last = int(self.server_stats.get("last_seq", self.max_seq))
        self.c["lost"] = max(0, sum(1 for i in range(min(last + 1, len(self.seen))) if not self.seen[i]))

    def watchdog_action(self) -> dict[str, Any]:
        """SAFE datagrams to the server (:class:`ricsmc.rt.protocol.SafeSender`)."""
        return action_spec(P, "SafeSender", host=self.addr[0], port=self.addr[1])

    def counters(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.c)
        if self.n_ages:
            a = self.ages[: self.n_ages]
            out["age_p50_s"], out["age_p99_s"], out["age_max_s"] = (
                float(np.percentile(a, 50)),
                float(np.percentile(a, 99)),
                float(a.max()),
            )
        out["late_ages_s"] = list(self.late_ages)
        out["server"] = self.server_stats
        return out


BACKEND: BackendClass = UdpBackend

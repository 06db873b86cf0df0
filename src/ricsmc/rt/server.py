"""``ricsmc twin-server``: the compiled twin as a rig on the (loopback) network, with seeded fault injection.

The server waits for a HELLO (:mod:`ricsmc.rt.protocol`), then runs a fresh twin of its scenario on its own
absolute schedule: every sample time it integrates the last period with the newest command received
(zero-order hold, like a rig whose outputs are latched), samples the encoders and sends a MEAS datagram.
Between two sample times it takes datagrams as they arrive: a SAFE zeroes the inputs at once. Faults
act on the MEAS stream and are drawn from a seeded generator, so a test knows what was injected:

* ``loss``: the datagram is not sent;
* ``reorder``: it is held until the next datagram has gone, then sent (one swap);
* ``spike`` with ``spike_s``: it is held for ``spike_s`` and until a later datagram has gone;
* ``duplicate``: it is sent twice.

The counters (STATS) say what was injected: ``dropped``, ``duplicated``, ``reordered`` (held datagrams sent
after a later one: reorders and spikes), ``delayed`` (spikes), ``last_seq`` (the last sequence number
produced), ``held_ages_s`` (the age of each held datagram when it was sent: a client counts those older than
its threshold late), ``safe_at_ns`` (CLOCK_MONOTONIC time of the first SAFE received). Loopback addresses only.
"""

from __future__ import annotations

import ipaddress
import json
import math
import select
import socket
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import protocol as P
from .timing import WallClock
from .twin import TwinPlant

__all__ = ["Faults", "TwinServer", "check_loopback"]

#: payload bytes each client-sent type needs after the header (a reply type sent to the server is ignored)
PAYLOAD = {P.HELLO: 0, P.CMD: P.CMD_FMT.size, P.SAFE: 0, P.STATS: 0, P.BYE: 0, P.ACK: 0, P.MEAS: 0}
MAX_REJECT_LINES = 20
MAX_STATS_BYTES = 60_000  # below the 65,507-byte limit of a UDP datagram on IPv4


def check_loopback(host: str, what: str = "host") -> str:
    """``host`` as an IPv4 address, if it is a loopback one (127.0.0.0/8); ValueError otherwise."""
    try:
        addr = socket.gethostbyname(host)
    except OSError as exc:
        raise ValueError(f"{what} {host!r} cannot be resolved: {exc}") from None
    if not ipaddress.ip_address(addr).is_loopback:
        raise ValueError(f"{what} {host!r} ({addr}) is not a loopback address: the UDP twin is loopback only "
                         "(127.0.0.0/8)")  # fmt: skip
    return addr


@dataclass(frozen=True)
class Faults:
    """Fault rates per MEAS datagram (probabilities in [0, 1]) and the spike length [s]."""

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    spike: float = 0.0
    spike_s: float = 0.005
    seed: int = 0

    def check(self) -> None:
        for name in ("loss", "duplicate", "reorder", "spike"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"--{name} must be in [0, 1], got {v:g}")
        if self.loss + self.reorder + self.spike >= 1.0:
            raise ValueError(
                "--loss + --reorder + --spike must be below 1 (a held packet waits for a later one that "
                f"is sent), got {self.loss + self.reorder + self.spike:g}"
            )
        if not 0.0 <= self.spike_s <= 10.0:
            raise ValueError(f"--spike-ms must be in [0, 10000] ms, got {1e3 * self.spike_s:g}")


class TwinServer:
    """The twin of ``run`` (a prepared run: its true plant, noise, disturbances) served on ``host:port``."""

    def __init__(self, run: Any, host: str = "127.0.0.1", port: int = 0, faults: Faults | None = None):
        self.run = run
        self.faults = faults or Faults()
        self.faults.check()
        addr = check_loopback(host, "--host")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((addr, port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.ts = float(run.scenario.Ts)
        self.stopped = False
        self._reanchor = False
        self.counters: dict[str, Any] = {}
        self._session_reset()
        warm = TwinPlant(self.run)  # load the compiled pieces now, not in the first session's periods
        warm.sense(np.zeros(2))
        warm.advance(self.u.copy())
        self._session_reset()

    def _session_reset(self) -> None:
        from ..sim.simulator import prepare

        run = self.run
        self.run = prepare(run.scenario, run.ctrl, run.seed)  # fresh noise and reference streams per session
        self.plant = TwinPlant(self.run)
        self.u = self.run.u0.copy()
        self.client: tuple[str, int] | None = None
        self.k = 0
        self.held: list[list[Any]] = []  # [release_k, packet, overtaken, kind]
        self.rng = np.random.default_rng([self.faults.seed, 0xFA17])
        self.counters = {"sent": 0, "dropped": 0, "duplicated": 0, "reordered": 0, "delayed": 0, "last_seq": -1,
                         "commands": 0, "safe_received": 0, "safe_at_ns": 0, "sessions":
                         self.counters.get("sessions", 0), "scheduling": self.counters.get("scheduling", {}),
                         "max_tick_lag_ns": 0, "held_ages_s": [],
                         "rejected": self.counters.get("rejected", 0)}  # fmt: skip
        self.safe = False

    def _send(self, pkt: bytes) -> None:
        assert self.client is not None
        try:
            self.sock.sendto(pkt, self.client)
            self.counters["sent"] += 1
        except OSError:
            pass

    def _release(self, pkt: bytes) -> None:
        """Send a held datagram, recording its age (now - its sampling time)."""
        ages = self.counters["held_ages_s"]
        if len(ages) < 100_000:
            ages.append(round((time.time_ns() - P.HEADER.unpack_from(pkt)[5]) * 1e-9, 7))
        self._send(pkt)

    def _reject(self, addr: tuple[str, int], why: str) -> None:
        """Count a datagram the protocol does not allow and say so on stderr (the first 20); keep serving."""
        n = self.counters["rejected"] = self.counters.get("rejected", 0) + 1
        if n <= MAX_REJECT_LINES:
            tail = "; further ones are only counted (STATS 'rejected')" if n == MAX_REJECT_LINES else ""
            print(f"twin-server: ignored a datagram from {addr[0]}:{addr[1]}: {why}{tail}", file=sys.stderr,
                  flush=True)  # fmt: skip

    def _reply(self, pkt: bytes, addr: tuple[str, int]) -> None:
        """Send a reply; a send that fails (a peer gone, a datagram too large) is counted, never fatal."""
        try:
            self.sock.sendto(pkt, addr)
        except OSError as exc:
            self._reject(addr, f"the reply could not be sent ({exc.strerror or exc})")

    def _stats_payload(self) -> bytes:
        """The counters as JSON for one datagram: the newest ``held_ages_s`` entries that fit (the complete list
        is in the final line printed on exit), ``held_ages_total`` the number recorded."""
        c = dict(self.counters)
        ages = c.get("held_ages_s", [])
        c["held_ages_total"] = len(ages)
        keep = len(ages)
        while True:
            c["held_ages_s"] = ages[len(ages) - keep :] if keep else []
            raw = json.dumps(c).encode()
            if len(raw) <= MAX_STATS_BYTES or keep == 0:
                return raw
            keep //= 2

    def _handle(self, data: bytes, addr: tuple[str, int]) -> None:
        if len(data) < P.HEADER.size:
            self._reject(addr, f"{len(data)} bytes, shorter than the {P.HEADER.size}-byte header")
            return
        magic, version, kind, _flags, seq, _t = P.HEADER.unpack_from(data)
        if magic != P.MAGIC or version != P.VERSION:
            self._reject(addr, f"magic {magic!r} version {version}, expected {P.MAGIC!r} version {P.VERSION}")
            return
        need = P.HEADER.size + PAYLOAD.get(kind, 0)
        if kind not in PAYLOAD:
            self._reject(addr, f"unknown type {kind} (known: {', '.join(map(str, sorted(PAYLOAD)))})")
            return
        if len(data) < need:
            self._reject(addr, f"type {kind} of {len(data)} bytes, needs {need}")
            return
        if kind == P.HELLO:
            self._session_reset()
            self._reanchor = True  # the reset took a while: start the session's schedule now
            self.counters["sessions"] += 1
            self.client = addr
            nx = self.run.scenario.profile.nx
            self._reply(P.header(P.ACK, 0, time.time_ns()) + P.ACK_FMT.pack(self.ts, nx), addr)
        elif kind == P.CMD and addr == self.client and not self.safe:
            u1, u2, u3, _ack = P.CMD_FMT.unpack_from(data, P.HEADER.size)
            if not (math.isfinite(u1) and math.isfinite(u2) and math.isfinite(u3)):
                self._reject(addr, f"CMD with a non-finite input ({u1!r}, {u2!r}, {u3!r}); inputs held")
                return
            self.u[0], self.u[1], self.u[2] = u1, u2, u3
            self.counters["commands"] += 1
        elif kind == P.SAFE:
            self.safe = True
            self.u[:] = 0.0
            self.counters["safe_received"] += 1
            if not self.counters["safe_at_ns"]:
                self.counters["safe_at_ns"] = time.monotonic_ns()
        elif kind == P.STATS:
            self._reply(P.header(P.STATS, 0, time.time_ns()) + self._stats_payload(), addr)
        elif kind == P.BYE and addr == self.client:
            for item in self.held:  # what it still holds goes now, then the counters
                if item[2]:
                    self.counters["reordered"] += 1
                self._release(item[1])
            self.held = []
            self._reply(P.header(P.STATS, 0, time.time_ns()) + self._stats_payload(), addr)
            self.client = None
            self.u[:] = 0.0

    def _drain(self) -> None:
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            self._handle(data, addr)

    def _period(self, y: np.ndarray, x: np.ndarray) -> None:
        """Integrate the last period with the inputs held, sample, send (with faults)."""
        p = self.plant
        hit = 0
        if self.k > 0:
            hit = p.advance(self.u)
            if hit < 0:  # the twin left its bounds: hold the state, report NaN
                p.x[:] = np.nan
                hit = 0
        p.sense(y)
        nx = p.x.size
        x[:nx] = p.x
        pkt = P.header(P.MEAS, self.k, time.time_ns()) + P.MEAS_FMT.pack(y[0], y[1], hit, nx, *x)
        self.counters["last_seq"] = self.k
        f, draw = self.faults, self.rng.random(2)
        sent_now = False
        if draw[0] < f.loss:
            self.counters["dropped"] += 1
        elif draw[0] < f.loss + f.reorder:
            self.held.append([self.k + 1, pkt, False, "reorder"])
        elif draw[0] < f.loss + f.reorder + f.spike:
            self.held.append([self.k + max(1, math.ceil(f.spike_s / self.ts - 1e-9)), pkt, False, "spike"])
            self.counters["delayed"] += 1
        else:
            self._send(pkt)
            sent_now = True
            if draw[1] < f.duplicate:
                self._send(pkt)
                self.counters["duplicated"] += 1
        if sent_now:
            for item in self.held:
                item[2] = True
        keep = []
        for item in self.held:
            if item[0] <= self.k and item[2]:
                self.counters["reordered"] += 1
                self._release(item[1])
            else:
                keep.append(item)
        self.held = keep
        self.k += 1

    def serve(self, max_s: float | None = None, scheduling: str = "auto", priority: int = 70, cpu: int = 0,
              on_ready: Any = None) -> None:  # fmt: skip
        """Serve until :meth:`stop` (or ``max_s`` seconds); with ``scheduling`` auto, SCHED_FIFO at ``priority``
        pinned to ``cpu`` when the process may (:func:`ricsmc.rt.system.acquire`)."""
        from .system import acquire

        grants = acquire(scheduling, priority, cpu)
        self.counters["scheduling"] = grants.summary()
        if on_ready is not None:
            on_ready()
        try:
            self._serve(max_s)
        finally:
            grants.release()

    def _serve(self, max_s: float | None) -> None:
        clock = WallClock(1e-4)
        ts_ns = int(round(self.ts * 1e9))
        y, x = np.zeros(2), np.full(P.MAX_NX, np.nan)
        t_end = None if max_s is None else time.monotonic_ns() + int(max_s * 1e9)
        t0 = clock.now()
        i = 0
        while not self.stopped and (t_end is None or clock.now() < t_end):
            i += 1
            deadline = t0 + i * ts_ns
            if deadline < clock.now() - 10 * ts_ns:  # far behind (the process was stopped): re-anchor
                t0, i = clock.now(), 0
                deadline = t0
            while True:  # wait for the deadline, taking datagrams as they come (a SAFE acts on arrival)
                wait = deadline - clock.now() - clock.spin_ns
                if wait <= 0:
                    break
                if select.select([self.sock], [], [], wait * 1e-9)[0]:
                    self._drain()
            clock.sleep_until(deadline)
            lag = clock.now() - deadline
            if lag > self.counters.get("max_tick_lag_ns", 0):
                self.counters["max_tick_lag_ns"] = lag
            self._drain()
            if self._reanchor:
                self._reanchor = False
                t0, i = clock.now(), 0
                continue
            if self.client is not None:
                self._period(y, x)

    def stop(self) -> None:
        self.stopped = True

    def close(self) -> None:
        self.sock.close()

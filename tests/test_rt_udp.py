"""The UDP twin: a twin server process on loopback and the loop's packet accounting.

Oracles: the server's own record of what it injected (seeded faults: every dropped, duplicated and reordered
datagram is counted by the client exactly; delay spikes are classified late by their age), the server's
record of when it received SAFE (the watchdog on the UDP twin), and the loopback-only rule.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time

import numpy as np
import pytest

from ricsmc import ConfigError, load_scenario
from ricsmc.rt import run_realtime
from ricsmc.rt.backends import open_spec


def _server(*args):
    proc = subprocess.Popen([sys.executable, "-m", "ricsmc", "twin-server", "nominal", "--port", "0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    line = proc.stdout.readline()
    if not line.startswith("listening on udp://"):
        proc.kill()
        raise AssertionError(f"twin-server did not start: {line!r} {proc.stderr.read()}")
    return proc, int(line.rsplit(":", 1)[1])


def test_faults_are_counted_as_injected():
    """10 % loss, 2 % delay spikes of 5 ms, 3 % reordering, 3 % duplication at 1 kHz for 2 s."""
    proc, port = _server("--seed", "11", "--loss", "0.1", "--spike", "0.02", "--spike-ms", "5", "--reorder", "0.03",
                         "--duplicate", "0.03")  # fmt: skip
    sc = load_scenario(
        "nominal",
        {
            "duration": 2.0,
            "realtime": {
                "safe_ramp_s": 0.05,
                "watchdog_periods": 50.0,
                "udp": {"late_after_s": 0.0025, "max_stale_s": 0.5},
            },
        },
    )
    try:
        res = run_realtime(sc, f"udp://127.0.0.1:{port}", "ric-ismc-retuned")
    finally:
        proc.terminate()
        proc.wait(30)
    c = res.realtime["counters"]
    srv = c["server"]
    assert res.realtime["stop_kind"] == "completed" and res.realtime["periods_run"] == 2000
    assert srv["dropped"] > 100 and srv["delayed"] > 10 and srv["reordered"] > srv["delayed"]
    assert c["lost"] == srv["dropped"]
    assert c["duplicated"] == srv["duplicated"]
    assert c["reordered"] == srv["reordered"]  # reorders and spikes: sent after a later datagram
    # late: older than 2.5 ms on arrival. The server held every spike and some reordered ones (whose next datagrams
    # were lost or held too) that long: each of those is counted late. A datagram the server sent on time can still
    # arrive late when the loaded machine defers the loopback's receive path (ksoftirqd): at most 1 % of them here
    injected_late = sum(a > 0.0025 for a in srv["held_ages_s"])
    assert injected_late >= srv["delayed"]
    assert injected_late <= c["late"] <= injected_late + c["received"] // 100
    assert c["received"] == srv["sent"]
    assert c["held_periods"] > 0  # periods without a new measurement held the last one
    assert np.isfinite(res.y[res.timing["rt_mode"] == 0]).all()


def test_a_stalled_law_makes_the_udp_twin_safe_within_two_periods():
    proc, port = _server("--set", "Ts=0.02")
    sc = load_scenario(
        "nominal", {"duration": 2.0, "Ts": 0.02, "realtime": {"safe_ramp_s": 0.0, "watchdog_periods": 2.0}}
    )
    from ricsmc.laws import get_law
    from ricsmc.sim.simulator import make_controller

    c = make_controller(sc, "ric-ismc-retuned")
    c.step(c.init(), 0.0, np.zeros(2), np.zeros((3, 3)))  # compile the law's own step before the clock starts
    law, k, stall = get_law("ric-ismc").step, [0], []

    def step(P, S, t, y, r, fb, cmd, diag):
        law(P, S, t, y, r, fb, cmd, diag)
        if k[0] == 10:
            stall.append(time.monotonic_ns())
            time.sleep(0.3)
        k[0] += 1

    try:
        res = run_realtime(sc, f"udp://127.0.0.1:{port}", "ric-ismc-retuned", step=step)
    finally:
        proc.terminate()
        proc.wait(30)
    srv = res.realtime["counters"]["server"]
    assert (
        res.realtime["stop_kind"] == "watchdog"
        and "beyond the limit of 40 ms (realtime.watchdog_periods = 2)" in res.realtime["stop_reason"]
    )
    # the stall it reports is the one it saw: positive, at least the limit, at most the 0.3 s sleep
    gap_ms = float(re.search(r"no period completed for ([0-9.]+) ms", res.realtime["stop_reason"]).group(1))
    assert 40.0 <= gap_ms <= 300.0
    assert srv["safe_received"] > 0 and 0 < srv["safe_at_ns"] - stall[0] <= 2 * sc.Ts * 1e9


def test_loopback_only():
    sc = load_scenario("nominal")
    with pytest.raises(ConfigError, match="not a loopback address"):
        open_spec("udp://198.51.100.1:9150", sc.realtime)
    res = subprocess.run([sys.executable, "-m", "ricsmc", "twin-server", "--host", "198.51.100.1", "--port", "0"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 2 and "is not a loopback address" in res.stderr


def test_server_rejects_bad_fault_rates():
    res = subprocess.run([sys.executable, "-m", "ricsmc", "twin-server", "--loss", "1.5", "--port", "0"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert res.returncode == 2 and "--loss must be in [0, 1], got 1.5" in res.stderr


def test_the_watchdog_survives_ctrl_c_to_the_process_group_and_still_trips(tmp_path):
    """A terminal's Ctrl-C (SIGINT to the whole foreground group, also SIGTERM/SIGHUP from a session manager)
    reaches the watchdog too: it must not die, since the loop's safe stop still runs (the ramp) after it.
    Observed before the fix: a KeyboardInterrupt traceback from watchdog.py and `watchdog.exit_code = -2`."""
    import signal
    import time

    from ricsmc.rt.watchdog import ARMED, TRIPPED, start_watchdog

    proc, hb = start_watchdog({"kind": "none"}, 0.01, 2.0)
    try:
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            proc.send_signal(s)
        time.sleep(0.3)
        assert proc.poll() is None, proc.returncode
        hb.beat(time.monotonic_ns(), 0)
        hb.a[0] = ARMED  # then no period completes: it must still trip
        t_end = time.monotonic() + 5.0
        while hb.a[0] != TRIPPED and time.monotonic() < t_end:
            time.sleep(0.005)
        assert hb.a[0] == TRIPPED
    finally:
        hb.a[0] = 2  # DONE
        proc.wait(5)
        hb.close(unlink=True)


def _datagrams():
    """Datagrams a broken or hostile peer might send: raw bytes, and valid headers of every type with payloads
    truncated, padded or holding non-finite inputs."""
    from hypothesis import strategies as st

    from ricsmc.rt import protocol as P

    header = st.builds(lambda kind, seq, ver, magic: P.HEADER.pack(magic, ver, kind, 0, seq, 0),
                       st.integers(0, 255), st.integers(0, 2**32 - 1), st.sampled_from([P.VERSION, 0, 2]),
                       st.sampled_from([P.MAGIC, b"RSMX", b"\0\0\0\0"]))  # fmt: skip
    cmd = st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(), st.floats()).map(
        lambda u: P.header(P.CMD, 1, 0) + P.CMD_FMT.pack(*u, 0)
    )
    return st.one_of(
        st.binary(max_size=120),
        st.tuples(header, st.binary(max_size=40)).map(lambda hp: hp[0] + hp[1]),
        cmd.flatmap(lambda d: st.integers(0, len(d)).map(lambda n: d[:n])),
    )


def test_the_server_keeps_serving_through_malformed_datagrams_and_stops_within_a_second_of_sigint():
    """Oracle: the protocol (rt/protocol.py). No datagram, from the session's peer or another, ends the server;
    each malformed one is counted in STATS 'rejected' and named on stderr with its peer; a valid client then
    still gets its ACK and its measurements; SIGINT ends the process within 1 s with exit 0. Observed before
    the fix: a CMD shorter than ``<3dI`` killed the server with ``struct.error``."""
    import json
    import signal
    import socket

    from hypothesis import given, settings
    from hypothesis import strategies as st

    from ricsmc.rt import protocol as P

    proc, port = _server("--seed", "3", "--scheduling", "off")
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # the session's client
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # an unknown peer
    for s in (peer, other):
        s.settimeout(5.0)
    addr = ("127.0.0.1", port)
    try:
        peer.sendto(P.header(P.HELLO, 0, 0) + P.HELLO_FMT.pack(0.001), addr)
        assert P.HEADER.unpack_from(peer.recvfrom(4096)[0])[2] == P.ACK
        sent = {"n": 0}

        @settings(max_examples=400, deadline=None, database=None)
        @given(_datagrams(), st.booleans())
        def blast(data, from_peer):
            (peer if from_peer else other).sendto(data, addr)
            sent["n"] += 1

        blast()
        short = P.header(P.CMD, 1, 0) + b"\x01\x02"  # the reproduction of the issue
        peer.sendto(short, addr)
        time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read()
        other.sendto(P.header(P.STATS, 0, 0), addr)
        stats = json.loads(other.recvfrom(65536)[0][P.HEADER.size :])
        assert stats["rejected"] >= 1
        # a valid client still gets a session: ACK, then measurements of the twin
        fresh = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        fresh.settimeout(5.0)
        fresh.sendto(P.header(P.HELLO, 0, 0) + P.HELLO_FMT.pack(0.001), addr)
        kinds = [P.HEADER.unpack_from(fresh.recvfrom(4096)[0])[2] for _ in range(5)]
        assert kinds[0] == P.ACK and P.MEAS in kinds[1:]
        fresh.close()
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
        assert time.monotonic() - t0 < 1.0 and proc.returncode == 0, err
        assert "Traceback" not in err
        assert f"ignored a datagram from 127.0.0.1:{peer.getsockname()[1]}" in err
        assert json.loads(out.strip().splitlines()[-1])["rejected"] >= 1
    finally:
        if proc.poll() is None:
            proc.kill()
        peer.close()
        other.close()


def test_stats_fit_one_datagram_and_a_fault_mix_that_sends_nothing_is_refused():
    """Oracle: the UDP datagram limit (65,507 bytes on IPv4) and the protocol's hold rule. A STATS reply of a long
    faulty session (100,000 held ages) is cut to the newest ages that fit, with their total; loss + reorder +
    spike = 1 would hold every packet for a later one that is never sent, so it is refused. Observed before the
    fix: ``OSError: [Errno 90] Message too long`` killed the server after about 12 s at --reorder 0.5."""
    import json

    from ricsmc.rt.server import MAX_STATS_BYTES, Faults, TwinServer
    from ricsmc.sim.simulator import prepare

    with pytest.raises(ValueError, match="must be below 1"):
        Faults(reorder=1.0).check()
    srv = TwinServer(prepare(load_scenario("nominal"), "open-loop", 0), port=0)
    try:
        srv.counters["held_ages_s"] = [0.0012345] * 100_000
        raw = srv._stats_payload()
        d = json.loads(raw)
        assert len(raw) <= MAX_STATS_BYTES < 65_507
        assert d["held_ages_total"] == 100_000 and 0 < len(d["held_ages_s"]) < 100_000
    finally:
        srv.close()

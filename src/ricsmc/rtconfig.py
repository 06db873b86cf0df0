"""The ``[realtime]`` table of a scenario: pacing, overrun policy, scheduling, safety, backend settings.

Every field is validated like the rest of a scenario (:mod:`ricsmc._config`): unknown keys and values out of
range are rejected with a message naming the field. ``docs/realtime.md`` explains how to choose them on a rig.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._config import ConfigError, param

__all__ = ["RealtimeConfig", "EnvelopeConfig", "Mf624Config", "UdpConfig", "OVERRUN_POLICIES"]

OVERRUN_POLICIES = ("skip", "late", "stop")


@dataclass(frozen=True)
class EnvelopeConfig:
    """Safety envelope (``[realtime.envelope]``): leaving it triggers a safe stop."""

    enabled: bool = param(True, doc="check the envelope every period")
    stop_margin_deg: tuple[float, float] = param(
        (2.0, 5.0), "deg", 0.0, 90.0, "safe stop when a measured angle comes this close to its output range end"
    )
    max_rate_deg_s: tuple[float, float] = param(
        (150.0, 200.0), "deg/s", 1.0, 1e5, "safe stop beyond this measured rate (difference over rate_window_s)"
    )
    rate_window_s: float = param(0.01, "s", 0.0, 1.0, "window of the rate estimate (at least one period)")
    max_command_mu: tuple[float, float, float] = param(
        (10.0, 10.0, 10.0), "MU | V", 0.0, 10.0,
        "safe stop when |u_i| after the actuator stage exceeds this or the profile's input limit, whichever is "
        "smaller (the profile's unit: MU on the CE 150, V on the TRMS; the default leaves the input limits)",
    )  # fmt: skip


@dataclass(frozen=True)
class Mf624Config:
    """Humusoft MF624 wiring and scalings (``[realtime.mf624]``); model_facts §5, docs/realtime.md."""

    sysfs_root: str = param("/sys/class/uio", doc="folder holding uioN/name and uioN/maps (the emulator makes one)")
    dac_channels: tuple[int, int, int] = param((0, 1, 2), "", -1, 7, "DA channel of u1, u2, u3 (-1: not wired)")
    volts_per_mu: tuple[float, float, float] = param(
        (10.0, 10.0, 10.0),
        "V/MU",
        -10.0,
        10.0,
        "output scale: V = volts_per_mu * u (model_facts: 1 MU = 10 V)",
        estimate=True,
    )
    irc_channels: tuple[int, int] = param((0, 1), "", 0, 3, "IRC counter of the elevation and azimuth encoders")
    watchdog_ms: float = param(5.0, "ms", 1.0, 10_000.0, "the watchdog on the rig: outputs safe when no period "
                               "completed for Ts plus this long (the strict value: a lab PC with an isolated CPU or "
                               "a PREEMPT_RT kernel holds 1 ms)")  # fmt: skip
    counts_per_rev: tuple[int, int] = param(
        (4096, 4096), "counts/rev", 16, 100_000_000, "quadrature counts per revolution", estimate=True
    )
    angle_sign: tuple[float, float] = param((1.0, 1.0), "", -1.0, 1.0, "direction of each encoder (+1 or -1)")
    angle_offset_deg: tuple[float, float] = param(
        (-45.0, 0.0),
        "deg",
        -360.0,
        360.0,
        "user-frame angle at count 0 (counters are reset at start: CE 150 at rest on the lower stop)",
        estimate=True,
    )
    dout_run: int = param(0, "", 0, 255, "digital output byte written while running (e.g. an amplifier enable)")
    dout_safe: int = param(0, "", 0, 255, "digital output byte written on a safe stop and on close")
    estop_din_bit: int = param(-1, "", -1, 7, "digital input bit of an emergency-stop switch (1 = stop; -1: none)")

    def check(self, path: str) -> None:
        for i, s in enumerate(self.angle_sign):
            if s not in (-1.0, 1.0):
                raise ConfigError(f"{path}.angle_sign[{i}] must be +1 or -1, got {s:g}")
        wired = [c for c in self.dac_channels if c >= 0]
        if len(set(wired)) != len(wired):
            raise ConfigError(f"{path}.dac_channels must name distinct channels, got {list(self.dac_channels)}")
        if self.irc_channels[0] == self.irc_channels[1]:
            raise ConfigError(f"{path}.irc_channels must name two distinct counters, got {list(self.irc_channels)}")


@dataclass(frozen=True)
class UdpConfig:
    """UDP twin client (``[realtime.udp]``); the protocol is in :mod:`ricsmc.rt.protocol`."""

    late_after_s: float = param(
        0.0, "s", 0.0, 10.0, "a measurement older than this on arrival is late (0: two sample times)"
    )
    connect_timeout_s: float = param(2.0, "s", 0.01, 60.0, "wait this long for the server's first measurement")
    max_stale_s: float = param(
        0.25, "s", 0.0, 60.0, "backend error after this long without a new measurement (the last one is held)"
    )


@dataclass(frozen=True)
class RealtimeConfig:
    """Real-time loop (``[realtime]``): ``ricsmc rt``, :func:`ricsmc.rt.run_realtime`."""

    overrun: str = param(
        "skip", doc="after a period that ends past the next deadline: skip the missed periods and keep the phase "
        "(skip), run late and shift the schedule (late), or run late and stop safely after max_overruns in a row "
        "(stop)", choices=OVERRUN_POLICIES,
    )  # fmt: skip
    max_overruns: int = param(5, "", 1, 1_000_000, "consecutive overruns that stop the run (overrun = stop)")
    scheduling: str = param(
        "auto",
        doc="SCHED_FIFO, mlockall, CPU pinning: try (auto), skip (off), or refuse to run without (require)",
        choices=("auto", "off", "require"),
    )
    priority: int = param(80, "", 1, 99, "SCHED_FIFO priority of the loop (the watchdog takes one more)")
    cpu: int = param(-1, "", -1, 1023, "CPU to pin the loop to (-1: the last CPU of the process's set)")
    spin_s: float = param(1e-4, "s", 0.0, 0.01, "sleep to this before each deadline, then spin")
    watchdog: bool = param(True, doc="run the watchdog process (not with a simulated clock)")
    watchdog_ms: float = param(200.0, "ms", 1.0, 10_000.0, "the watchdog drives the outputs safe when no period "
                               "completed for Ts plus this long; the default suits a desktop or a virtual machine "
                               "(a vCPU stalled by its host, Linux's real-time throttling of 50 ms per second); "
                               "the MF624 backend uses mf624.watchdog_ms")  # fmt: skip
    watchdog_periods: float = param(0.0, "", 0.0, 1000.0, "if > 0 (at least 1): the watchdog's limit in sample "
                                    "times instead, for every backend (0: watchdog_ms)")  # fmt: skip
    safe_ramp_s: float = param(1.5, "s", 0.0, 60.0, "safe stop: ramp the main rotor (u1) down over this time "
                               "(0: cut at once); the other outputs go to 0 at once")  # fmt: skip
    flush_s: float = param(0.25, "s", 0.001, 10.0, "hand the logged rows to the writer thread this often")
    buffer_s: float = param(8.0, "s", 0.01, 600.0, "log ring capacity; rows the writer has not taken by then "
                            "are dropped and counted")  # fmt: skip
    envelope: EnvelopeConfig = param(EnvelopeConfig())
    mf624: Mf624Config = param(Mf624Config())
    udp: UdpConfig = param(UdpConfig())

    def check(self, path: str) -> None:
        if 0.0 < self.watchdog_periods < 1.0:
            raise ConfigError(f"{path}.watchdog_periods must be 0 (use watchdog_ms) or in [1, 1000], "
                              f"got {self.watchdog_periods:g}")  # fmt: skip
        if self.buffer_s < 2 * self.flush_s:
            raise ConfigError(f"{path}.buffer_s must be at least 2 * flush_s = {2 * self.flush_s:g} s, "
                              f"got {self.buffer_s:g}")  # fmt: skip

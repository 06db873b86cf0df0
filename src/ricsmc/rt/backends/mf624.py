"""``mf624[:/dev/uioN]``: a Humusoft MF624 card through Linux UIO (kernel module ``uio_mf624``).

Register map, conversions and sequences are those of model_facts §5 (:mod:`ricsmc.rt.mf624_map`); every
access is one ctypes load or store of the register's width on the mmap. Open: encoder init (IRCCTRL =
0x10101010, then 0: counters reset, quadrature), DAC init (0x2000 to DA0..DA7, then DACEN set and LDAC cleared,
read-modify-write), DOUT = ``dout_run``. Each write is a synchronous update (LDAC = 1, the DA registers, LDAC =
0). Each read turns the two IRC counters into angles, unwrapping the signed 32-bit counters (a wrap-around is a
difference of less than 2^31 counts between two reads). Safe: 0x2000 on the wired DACs, DOUT = ``dout_safe``;
close: safe, then DACEN cleared. Without a device argument the first ``uioN`` whose ``name`` is ``mf624`` is
used. Scalings and wiring: ``[realtime.mf624]``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..._config import ConfigError
from .. import mf624_map as R
from ..watchdog import action_spec
from . import BackendClass, BackendError, BaseBackend

__all__ = ["Mf624Card", "Mf624Backend", "BACKEND", "find_device", "counts_to_angle", "angle_to_counts",
           "mu_to_code"]  # fmt: skip

_WRAP = 1 << 32
_HALF = 1 << 31


def find_device(sysfs_root: str) -> str:
    """``/dev/uioN`` of the first UIO device named ``mf624`` under ``sysfs_root``."""
    root = Path(sysfs_root)
    for d in sorted(root.glob("uio*")):
        try:
            if (d / "name").read_text().strip() == "mf624":
                return f"/dev/{d.name}"
        except OSError:
            continue
    raise BackendError(f"no UIO device named mf624 under {sysfs_root} (is uio_mf624 loaded? docs/realtime.md)")


def counts_to_angle(counts: float, cpr: int, sign: float, offset_rad: float) -> float:
    """Angle [rad] of an unwrapped encoder count."""
    return sign * 2.0 * math.pi * counts / cpr + offset_rad


def angle_to_counts(angle: float, cpr: int, sign: float, offset_rad: float) -> int:
    """Nearest unwrapped count of ``angle`` [rad] (inverse of :func:`counts_to_angle`)."""
    return int(math.floor((angle - offset_rad) * cpr / (2.0 * math.pi) * sign + 0.5))


def mu_to_code(u: float, volts_per_mu: float) -> int:
    """DAC code of input ``u`` [MU] (V = volts_per_mu u; 14-bit offset binary, clipped)."""
    return R.volts_to_code(volts_per_mu * u)


class Mf624Card:
    """The card's registers on a :class:`~ricsmc.rt.mf624_map.UioMaps`; ``trace`` records every write as
    (register name, value) when it is a list (tests)."""

    def __init__(self, maps: R.UioMaps, trace: list[tuple[str, int]] | None = None):
        self.maps = maps
        self.trace = trace
        self.gpioc = maps.reg(0, R.GPIOC, 4)
        self.da = [maps.reg(1, off, 2) for off in R.DA]
        self.dio = maps.reg(1, R.DOUT, 2)
        self.ircctrl = maps.reg(2, R.IRCCTRL, 4)
        self.irc = [maps.reg(2, off, 4, signed=True) for off in R.IRC]

    def _w(self, reg: Any, name: str, value: int) -> None:
        reg.value = value
        if self.trace is not None:
            self.trace.append((name, value))

    def init(self, dout: int) -> None:
        """Encoder init, DAC init (model_facts §5), DOUT."""
        for v in R.IRC_INIT:
            self._w(self.ircctrl, "IRCCTRL", v)
        for ch in range(8):
            self._w(self.da[ch], f"DA{ch}", R.DAC_ZERO)
        self._w(self.gpioc, "GPIOC", (self.gpioc.value | R.DACEN) & ~R.LDAC & 0xFFFFFFFF)
        self._w(self.dio, "DOUT", dout)

    def write_codes(self, channels: list[int], codes: list[int]) -> None:
        """Synchronous update: LDAC = 1, the DA registers, LDAC = 0."""
        g = self.gpioc.value
        self._w(self.gpioc, "GPIOC", (g | R.LDAC) & 0xFFFFFFFF)
        for ch, code in zip(channels, codes, strict=True):
            self._w(self.da[ch], f"DA{ch}", code)
        self._w(self.gpioc, "GPIOC", g & ~R.LDAC & 0xFFFFFFFF)

    def din(self) -> int:
        return int(self.dio.value)

    def shutdown(self, channels: list[int], dout: int) -> None:
        """0x2000 to the motor DACs, DOUT, then DACEN cleared."""
        self.write_codes(channels, [R.DAC_ZERO] * len(channels))
        self._w(self.dio, "DOUT", dout)
        self._w(self.gpioc, "GPIOC", self.gpioc.value & ~(R.DACEN | R.LDAC) & 0xFFFFFFFF)


def _check(c: Any, path: str) -> None:
    """The wiring the backend indexes the card's registers with, whatever built the record (a TOML table is
    checked when it is read; a record made in code, e.g. by ``dataclasses.replace``, is not): DA channels in
    0..7 or -1 (not wired) and distinct, IRC counters in 0..3 and distinct; then the record's own rules."""
    n_da, n_irc = len(R.DA), len(R.IRC)
    dac = list(c.dac_channels)
    wired = [ch for ch in dac if ch >= 0]
    if len(dac) != 3 or not all(isinstance(ch, int) and -1 <= ch < n_da for ch in dac) or len(set(wired)) != len(wired):
        raise ConfigError(f"{path}.dac_channels must name three distinct DA channels in 0..{n_da - 1} "
                          f"(-1: not wired) for u1, u2, u3, got {dac}")  # fmt: skip
    irc = list(c.irc_channels)
    if len(irc) != 2 or not all(isinstance(ch, int) and 0 <= ch < n_irc for ch in irc) or irc[0] == irc[1]:
        raise ConfigError(f"{path}.irc_channels must name two distinct IRC counters in 0..{n_irc - 1} "
                          f"(elevation, azimuth), got {irc}")  # fmt: skip
    c.check(path)


class Mf624Backend(BaseBackend):
    """The CE 150 on an MF624 (spec ``mf624`` or ``mf624:/dev/uioN``); reads ``[realtime.mf624]``."""

    name = "mf624"
    spec_syntax = "mf624[:/dev/uioN]"
    config_key = "mf624"

    def __init__(self, arg: str, cfg: Any):
        self.cfg = self.section(cfg)
        _check(self.cfg, f"realtime.{self.config_key}")
        self.device = arg
        self.card: Mf624Card | None = None
        self.maps: R.UioMaps | None = None
        self.state = None
        self.hit = 0
        c = self.cfg
        self.channels = [ch for ch in c.dac_channels if ch >= 0]
        self.inputs = [i for i, ch in enumerate(c.dac_channels) if ch >= 0]
        self.codes = [R.DAC_ZERO] * len(self.channels)
        self.safe_codes = [R.DAC_ZERO] * len(self.channels)
        self.prev = [0, 0]
        self.acc = [0, 0]
        self.scale = [c.angle_sign[i] * 2.0 * math.pi / c.counts_per_rev[i] for i in range(2)]
        self.offset = [math.radians(c.angle_offset_deg[i]) for i in range(2)]
        self.trace: list[tuple[str, int]] | None = None

    def describe(self) -> str:
        return f"mf624:{self.device}"

    def open(self, run: Any, clock: Any) -> None:
        if not self.device:
            self.device = find_device(self.cfg.sysfs_root)
        try:
            self.maps = R.UioMaps(self.device, self.cfg.sysfs_root)
        except (OSError, ValueError) as exc:
            raise BackendError(f"MF624 {self.device}: {exc}") from None
        try:
            self.card = Mf624Card(self.maps, self.trace)
            self.card.init(self.cfg.dout_run)
        except (OSError, ValueError) as exc:
            self.close()
            raise BackendError(f"MF624 {self.device}: {exc}") from None
        for i, ch in enumerate(self.cfg.irc_channels):
            self.prev[i] = int(self.card.irc[ch].value)
            self.acc[i] = 0

    def read(self, k: int, y: np.ndarray) -> None:
        card = self.card
        if card is None:
            raise BackendError("MF624 is not open")
        bit = self.cfg.estop_din_bit
        if bit >= 0 and card.din() >> bit & 1:
            raise BackendError(f"emergency-stop input DIN{bit} is set (realtime.mf624.estop_din_bit)")
        irc = self.cfg.irc_channels
        for i in range(2):
            c = card.irc[irc[i]].value
            d = (c - self.prev[i] + _HALF) % _WRAP - _HALF
            self.prev[i] = c
            self.acc[i] += d
            y[i] = self.scale[i] * self.acc[i] + self.offset[i]

    def write(self, k: int, u: np.ndarray) -> None:
        card = self.card
        if card is None:
            raise BackendError("MF624 is not open")
        v = self.cfg.volts_per_mu
        codes = self.codes
        for j, i in enumerate(self.inputs):
            codes[j] = R.volts_to_code(v[i] * float(u[i]))
        card.write_codes(self.channels, codes)

    def safe(self) -> None:
        if self.card is not None:
            self.card.write_codes(self.channels, self.safe_codes)
            self.card._w(self.card.dio, "DOUT", self.cfg.dout_safe)

    def close(self) -> None:
        card, self.card = self.card, None
        try:
            if card is not None:
                card.shutdown(self.channels, self.cfg.dout_safe)
        finally:
            del card
            if self.maps is not None:
                self.maps.close()
                self.maps = None

    def watchdog_limit(self, cfg: Any, ts: float) -> tuple[float, str]:
        """The rig's strict limit: one sample time plus ``realtime.mf624.watchdog_ms`` (``realtime.watchdog_periods``
        sample times when > 0)."""
        if cfg.watchdog_periods > 0:
            return super().watchdog_limit(cfg, ts)
        ms = self.section(cfg).watchdog_ms
        return ts + ms * 1e-3, f"Ts + realtime.{self.config_key}.watchdog_ms = {ms:g}"

    def watchdog_action(self) -> dict[str, Any]:
        """0 V on the wired DACs, DACEN cleared, the safe DOUT (:class:`ricsmc.rt.mf624_map.SafeOutputs`)."""
        return action_spec(R, "SafeOutputs", device=self.device or find_device(self.cfg.sysfs_root),
                           sysfs_root=self.cfg.sysfs_root, dac=self.channels, dout_safe=self.cfg.dout_safe)  # fmt: skip

    def counters(self) -> dict[str, Any]:
        return {"counts": list(self.acc)}


BACKEND: BackendClass = Mf624Backend

"""Humusoft MF624 register map and conversions (model_facts §5); standard library only (the watchdog loads it:
:class:`SafeOutputs` is the MF624 backend's safe action).

UIO maps: map0 = BAR0 (32-bit registers), map1 = BAR2 (16-bit: ADC, DIO, DAC), map2 = BAR4 (32-bit:
counters, encoders). Map N is mmapped at offset N * PAGE_SIZE; the registers start at the map's ``offset``
(``/sys/class/uio/uioN/maps/mapN/offset``) within it.
"""

from __future__ import annotations

import ctypes
import math
import mmap
import os
from pathlib import Path
from typing import Any

__all__ = ["GPIOC", "DACEN", "LDAC", "EOLC", "DOUT", "DIN", "DA", "IRCCTRL", "IRC", "DAC_ZERO", "DAC_MAX",
           "volts_to_code", "code_to_volts", "UioMaps", "IRC_INIT", "uio_folder", "SafeOutputs"]  # fmt: skip

# BAR0
GPIOC = 0x54
DACEN = 1 << 26  # outputs enabled
LDAC = 1 << 23  # 1 holds DAC updates
EOLC = 1 << 17  # ADC busy
# BAR2 (16-bit)
DOUT = 0x10
DIN = 0x10
DA = tuple(0x20 + 2 * ch for ch in range(8))
# BAR4 (32-bit)
IRCCTRL = 0x6C
IRC = (0x70, 0x74, 0x78, 0x7C)
IRC_RESET_ALL = 0x10101010  # every encoder: reset mode 001 (held in reset), quadrature
IRC_INIT = (IRC_RESET_ALL, 0x00000000)  # encoder init: hold all in reset, then release (quadrature, no filter)

DAC_ZERO = 0x2000  # 0 V
DAC_MAX = 0x3FFF


def volts_to_code(v: float) -> int:
    """14-bit offset-binary DAC code of ``v`` [V]: round(0x4000 (v + 10) / 20), clipped to 0 .. 0x3FFF."""
    if not math.isfinite(v):
        return DAC_ZERO
    code = math.floor(0x4000 * (v + 10.0) / 20.0 + 0.5)
    return min(max(code, 0), DAC_MAX)


def code_to_volts(code: int) -> float:
    """Voltage of a DAC code (inverse of :func:`volts_to_code` on 0 .. 0x3FFF)."""
    return code * 20.0 / 0x4000 - 10.0


def uio_folder(device: str, sysfs_root: str) -> Path:
    """``sysfs_root/uioN`` of ``/dev/uioN`` (or of any file named uioN)."""
    return Path(sysfs_root) / Path(device).name


class UioMaps:
    """The three maps of an MF624 UIO device, mmapped, with single-width register accessors.

    Each access goes through a ctypes integer of the register's width placed on the mmap (``from_buffer``):
    one load or store of 16 or 32 bits, never a byte-wise copy or a numpy view that might split it.
    """

    def __init__(self, device: str, sysfs_root: str = "/sys/class/uio"):
        folder = uio_folder(device, sysfs_root)
        name_file = folder / "name"
        try:
            name = name_file.read_text().strip()
        except OSError as exc:
            raise OSError(f"{name_file}: cannot read the UIO device name ({exc.strerror or exc}); is uio_mf624 "
                          "loaded and the device present?") from None  # fmt: skip
        if name != "mf624":
            raise OSError(f"{name_file} says {name!r}, not 'mf624': {device} is another device")
        page = mmap.PAGESIZE
        self.fd = os.open(device, os.O_RDWR | os.O_SYNC)
        self._maps: list[mmap.mmap] = []
        self.base: list[int] = []
        self.size: list[int] = []
        try:
            for n in range(3):
                d = folder / "maps" / f"map{n}"
                offset = int((d / "offset").read_text().strip(), 0)
                size = int((d / "size").read_text().strip(), 0)
                length = (offset + size + page - 1) // page * page
                self._maps.append(mmap.mmap(self.fd, length, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE,
                                            offset=n * page))  # fmt: skip
                self.base.append(offset)
                self.size.append(size)
        except Exception:
            self.close()
            raise
        self._regs: dict[tuple[int, int, int], ctypes._SimpleCData] = {}

    def reg(self, bar: int, off: int, width: int, signed: bool = False) -> ctypes._SimpleCData:
        """The ctypes integer of register ``off`` (bytes) of map ``bar`` (0, 1, 2 for BAR0, BAR2, BAR4)."""
        key = (bar, off, width * (-1 if signed else 1))
        r = self._regs.get(key)
        if r is None:
            if off + width > self.size[bar] or off % width:
                raise ValueError(f"MF624 map{bar}: register 0x{off:x} ({8 * width}-bit) outside its {self.size[bar]} "
                                 "bytes or unaligned")  # fmt: skip
            tp = {(2, False): ctypes.c_uint16, (4, False): ctypes.c_uint32, (4, True): ctypes.c_int32}[width, signed]
            r = tp.from_buffer(self._maps[bar], self.base[bar] + off)
            self._regs[key] = r
        return r

    def close(self) -> None:
        """Release the registers and the maps (idempotent)."""
        self._regs = {}
        for m in self._maps:
            try:
                m.close()
            except (BufferError, ValueError):
                pass
        self._maps = []
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


class SafeOutputs:
    """The MF624 backend's safe action in the watchdog process (:func:`ricsmc.rt.watchdog.action_spec`): the card's
    registers mapped at start; on a trip 0x2000 (0 V) to the wired DACs, LDAC and DACEN cleared, DOUT =
    ``dout_safe``. ``params``: ``device``, ``sysfs_root``, ``dac`` (the wired channels), ``dout_safe``."""

    def __init__(self, params: dict[str, Any]):
        self.maps = UioMaps(str(params["device"]), str(params["sysfs_root"]))
        self.gpioc = self.maps.reg(0, GPIOC, 4)
        self.das = [self.maps.reg(1, DA[int(ch)], 2) for ch in params["dac"]]
        self.dout = self.maps.reg(1, DOUT, 2)
        self.dout_safe = int(params.get("dout_safe", 0))

    def apply(self) -> None:
        for r in self.das:
            r.value = DAC_ZERO
        self.gpioc.value = self.gpioc.value & ~(LDAC | DACEN) & 0xFFFFFFFF
        self.dout.value = self.dout_safe

    def close(self) -> None:
        self.gpioc = self.dout = None  # type: ignore[assignment]
        self.das = []
        self.maps.close()

"""An emulated MF624: the card's UIO layout in files, and a thread that plays the card and the plant.

:class:`EmulatedMF624` makes, under a folder, what ``uio_mf624`` shows on Linux::

    FOLDER/sys/class/uio/uioN/name                    "mf624"
    FOLDER/sys/class/uio/uioN/maps/mapM/{addr,offset,size}
    FOLDER/dev/uioN                                   3 pages: map M at offset M * PAGE_SIZE

so the :mod:`mf624 backend <ricsmc.rt.backends.mf624>` opens it unchanged (``sysfs_root`` =
``FOLDER/sys/class/uio``, device ``FOLDER/dev/uioN``). :meth:`EmulatedMF624.tick` does what the card does
between two looks: it latches the DA registers into the outputs when DACEN is set and LDAC clear (outputs 0 V
while DACEN is clear), records every change of an output with its CLOCK_MONOTONIC time (:attr:`history`),
holds the IRC counters of encoders whose IRCCTRL reset field is 001 at 0 and otherwise drives them from the
plant's angles (signed 32-bit, wrapping). With a twin attached (:meth:`attach_twin`) it integrates the plant
with the latched voltages; :meth:`start` runs ``tick`` in a thread every sample time.
"""

from __future__ import annotations

import ctypes
import math
import mmap
import threading
import time
from pathlib import Path
from typing import Any

from . import mf624_map as R

__all__ = ["EmulatedMF624"]


class EmulatedMF624:
    """An MF624 in files under ``folder`` (see the module docstring); ``offsets`` are the maps' in-page offsets."""

    def __init__(self, folder: str | Path, n: int = 0, offsets: tuple[int, int, int] = (0, 0x100, 0x80),
                 sizes: tuple[int, int, int] = (0x80, 0x80, 0x80)):  # fmt: skip
        self.folder = Path(folder)
        page = mmap.PAGESIZE
        uio = self.folder / "sys" / "class" / "uio" / f"uio{n}"
        for m in range(3):
            d = uio / "maps" / f"map{m}"
            d.mkdir(parents=True, exist_ok=True)
            (d / "addr").write_text(f"0x{0xFE000000 + m * 0x1000 + offsets[m]:08x}\n")
            (d / "offset").write_text(f"0x{offsets[m]:x}\n")
            (d / "size").write_text(f"0x{sizes[m]:x}\n")
        (uio / "name").write_text("mf624\n")
        (uio / "version").write_text("0.0.1 (emulated)\n")
        dev = self.folder / "dev"
        dev.mkdir(parents=True, exist_ok=True)
        self.device = str(dev / f"uio{n}")
        Path(self.device).write_bytes(b"\0" * (3 * page))
        self.sysfs_root = str(self.folder / "sys" / "class" / "uio")
        self._fh = open(self.device, "r+b")  # noqa: SIM115 (closed by close())
        self._mm = mmap.mmap(self._fh.fileno(), 3 * page)
        base = [m * page + offsets[m] for m in range(3)]
        self.gpioc = ctypes.c_uint32.from_buffer(self._mm, base[0] + R.GPIOC)
        self.da = [ctypes.c_uint16.from_buffer(self._mm, base[1] + off) for off in R.DA]
        self.dio = ctypes.c_uint16.from_buffer(self._mm, base[1] + R.DOUT)
        self.ircctrl = ctypes.c_uint32.from_buffer(self._mm, base[2] + R.IRCCTRL)
        self.irc = [ctypes.c_int32.from_buffer(self._mm, base[2] + off) for off in R.IRC]
        self.outputs = [R.DAC_ZERO] * 8  # latched codes
        self.history: list[tuple[int, int, int]] = []  # (t_ns, channel, code) of every output change
        self.position = [0, 0, 0, 0]  # encoder position [counts], unwrapped
        self.zero = [0, 0, 0, 0]  # position at the last release from reset
        self.din = 0
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.twin: Any = None

    # --------------------------------------------------------------------------------------------- card
    def volts(self, ch: int) -> float:
        """Voltage of output ``ch`` now."""
        return R.code_to_volts(self.outputs[ch])

    def tick(self) -> None:
        """One look of the card: latch the outputs, drive the counters (and the twin, when attached)."""
        with self._lock:
            g = self.gpioc.value
            now = time.monotonic_ns()
            for ch in range(8):
                code = self.da[ch].value if g & R.DACEN else R.DAC_ZERO
                if not g & R.DACEN or not g & R.LDAC:
                    if code != self.outputs[ch]:
                        self.outputs[ch] = code
                        self.history.append((now, ch, code))
            if self.twin is not None:
                self._advance_twin()
            ctrl = self.ircctrl.value
            for j in range(4):
                if (ctrl >> (8 * j + 4)) & 0x7 == 0b001:  # held in reset
                    self.zero[j] = self.position[j]
                    self.irc[j].value = 0
                else:
                    c = (self.position[j] - self.zero[j] + (1 << 31)) % (1 << 32) - (1 << 31)
                    self.irc[j].value = c

    def set_position(self, j: int, counts: int) -> None:
        """Move encoder ``j`` to ``counts`` (unwrapped) and show it in the counter."""
        with self._lock:
            self.position[j] = int(counts)
        self.tick()

    # --------------------------------------------------------------------------------------------- twin
    def attach_twin(self, run: Any, cfg: Any) -> None:
        """Drive the encoders from the twin of ``run`` (a prepared run) with the wiring and scalings ``cfg``
        (``[realtime.mf624]``); the twin starts at rest or trimmed as the scenario says, inputs from the DACs."""
        import numpy as np

        from .twin import TwinPlant

        self.twin = TwinPlant(run)
        self.cfg = cfg
        self._y = np.zeros(2)
        self._u = np.zeros(3)
        self._twin_t0: int | None = None
        self.twin.sense(self._y)
        self._set_encoders()

    def _set_encoders(self) -> None:
        c = self.cfg
        for i in range(2):
            a = (self._y[i] - math.radians(c.angle_offset_deg[i])) * c.counts_per_rev[i] / (2 * math.pi)
            self.position[c.irc_channels[i]] = int(math.floor(a * c.angle_sign[i] + 0.5))

    def _advance_twin(self) -> None:
        now = time.monotonic_ns()
        ts_ns = int(round(self.twin.ts * 1e9))
        if self._twin_t0 is None:
            self._twin_t0 = now
        due = (now - self._twin_t0) // ts_ns
        c = self.cfg
        for i, ch in enumerate(c.dac_channels):
            self._u[i] = self.volts(ch) / c.volts_per_mu[i] if ch >= 0 and c.volts_per_mu[i] else 0.0
        n = 0
        while self.twin.k < due and n < 50:  # against the wall clock, a bounded catch-up per look
            if self.twin.advance(self._u) < 0:
                self._y[:] = float("nan")
                break
            n += 1
        if n:
            self.twin.sense(self._y)
            if all(math.isfinite(v) for v in self._y):
                self._set_encoders()

    # ------------------------------------------------------------------------------------------ thread
    def start(self, period_s: float = 5e-4) -> None:
        """Run :meth:`tick` every ``period_s`` in a thread."""

        def work() -> None:
            t0 = time.monotonic()
            i = 0
            while not self._stop.is_set():
                self.tick()
                i += 1
                delay = t0 + i * period_s - time.monotonic()
                if delay > 0:
                    time.sleep(delay)

        self._thread = threading.Thread(target=work, name="ricsmc-mf624-emulator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(5.0)
            self._thread = None
        self.tick()

    def close(self) -> None:
        self.stop()
        self.gpioc = self.dio = self.ircctrl = None  # type: ignore[assignment]
        self.da, self.irc = [], []
        self._mm.close()
        self._fh.close()

    def __enter__(self) -> EmulatedMF624:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    """``python -m ricsmc.rt.emulator``: the emulated card in its own process (so that its work never holds the
    loop's interpreter lock). Prints ``ready DEVICE SYSFS_ROOT``; on SIGTERM or SIGINT writes the output
    history as JSON to ``--history`` and exits."""
    import argparse
    import json
    import signal

    from ..scenario import load_scenario
    from ..sim.simulator import prepare

    p = argparse.ArgumentParser(description="emulated Humusoft MF624 driven by the ricsmc twin")
    p.add_argument("--folder", required=True)
    p.add_argument("--scenario", default="nominal")
    p.add_argument("--overrides", default="{}", help="scenario overrides as JSON")
    p.add_argument("--period", type=float, default=2e-4, help="seconds between two looks of the card")
    p.add_argument("--history", default="", help="JSON file of the output changes, written on exit")
    a = p.parse_args(argv)
    sc = load_scenario(a.scenario, json.loads(a.overrides))
    emu = EmulatedMF624(a.folder)
    emu.attach_twin(prepare(sc, "open-loop"), sc.realtime.mf624)
    emu.twin.advance(emu._u.copy())  # load the compiled pieces before the card is announced
    emu.twin = None
    emu.attach_twin(prepare(sc, "open-loop"), sc.realtime.mf624)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    emu.start(a.period)
    print(f"ready {emu.device} {emu.sysfs_root}", flush=True)
    while not done.wait(0.05):
        pass
    emu.stop()
    if a.history:
        Path(a.history).write_text(json.dumps({"history": emu.history, "outputs": emu.outputs,
                                               "gpioc": int(emu.gpioc.value)}))  # fmt: skip
    emu.close()
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())

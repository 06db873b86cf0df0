"""The MF624 backend on the emulated card: every register path, without hardware.

Oracles: the register map and conversions of model_facts §5 (DAC code = 0x4000 (V + 10) / 20 clipped to
0 .. 0x3FFF, 0x2000 = 0 V; the init and shutdown sequences), exact integer round trips of encoder counts, the
counter's 32-bit wrap-around, and the emulated card's latched outputs (what a card would put on its pins).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from _emulated_card import start_card, stop_card
from ricsmc import load_scenario
from ricsmc.rt import mf624_map as R
from ricsmc.rt import run_realtime
from ricsmc.rt.backends import BackendError
from ricsmc.rt.backends.mf624 import Mf624Backend, angle_to_counts, counts_to_angle, mu_to_code
from ricsmc.rt.emulator import EmulatedMF624
from ricsmc.rt.timing import SimClock


@pytest.fixture()
def card(tmp_path):
    with EmulatedMF624(tmp_path / "card") as emu:
        yield emu


def _backend(emu, **mf):
    sc = load_scenario("nominal", {"realtime": {"mf624": {"sysfs_root": emu.sysfs_root, **mf}}})
    return Mf624Backend(emu.device, sc.realtime), sc


@pytest.mark.parametrize(("volts", "code"), [(-10.0, 0x0000), (0.0, 0x2000), (10.0, 0x3FFF), (5.0, 0x3000),
                                             (-12.0, 0x0000), (12.0, 0x3FFF), (9.9994, 0x3FFF), (-9.9994, 0x0000),
                                             (float("nan"), 0x2000)])  # fmt: skip
def test_dac_codes(volts, code):
    assert R.volts_to_code(volts) == code


def test_dac_code_scale_and_inverse():
    assert mu_to_code(1.0, 10.0) == 0x3FFF and mu_to_code(-1.0, 10.0) == 0 and mu_to_code(0.5, 10.0) == 0x3000
    for c in (0, 1, 0x1FFF, 0x2000, 0x2001, 0x3FFE):  # one LSB = 20 V / 2^14
        assert R.volts_to_code(R.code_to_volts(c)) == c


@pytest.mark.parametrize("cpr", [4096, 2000])
def test_counts_to_angle_and_back(cpr):
    off = math.radians(-45.0)
    for sign in (1.0, -1.0):
        for c in (-(2**31), -123457, -1, 0, 1, 999, 2**31 - 1, 3 * 2**31):
            assert angle_to_counts(counts_to_angle(c, cpr, sign, off), cpr, sign, off) == c
    assert counts_to_angle(cpr // 4, cpr, 1.0, 0.0) == pytest.approx(math.pi / 2, abs=1e-15)


def test_init_sequence_writes_what_the_map_says(card):
    be, sc = _backend(card, dout_run=0x5)
    be.trace = []
    card.gpioc.value = R.LDAC | (1 << 3)  # LDAC set and an unrelated bit: read-modify-write keeps bit 3
    be.open(None, SimClock())
    expected = [("IRCCTRL", 0x10101010), ("IRCCTRL", 0)] + [(f"DA{ch}", 0x2000) for ch in range(8)]
    expected += [("GPIOC", R.DACEN | (1 << 3)), ("DOUT", 0x5)]
    assert be.trace == expected
    card.tick()
    assert card.gpioc.value == R.DACEN | (1 << 3) and card.ircctrl.value == 0
    assert all(d.value == 0x2000 for d in card.da) and card.dio.value == 0x5 and card.outputs == [0x2000] * 8
    be.close()


def test_write_is_a_synchronous_update_and_close_leaves_0v(card):
    be, sc = _backend(card, dac_channels=[2, 0, -1], volts_per_mu=[10.0, 5.0, 10.0], dout_safe=0x1)
    be.trace = []
    be.open(None, SimClock())
    del be.trace[:]
    be.write(0, np.array([0.5, -1.0, 0.7]))
    g = card.gpioc.value
    assert be.trace == [("GPIOC", g | R.LDAC), ("DA2", 0x3000), ("DA0", R.volts_to_code(-5.0)), ("GPIOC", g)]
    card.tick()
    assert card.volts(2) == 5.0 and card.volts(0) == -5.0 and card.outputs[1] == 0x2000  # u3 is not wired
    be.close()
    card.tick()
    assert card.outputs == [0x2000] * 8 and not card.gpioc.value & R.DACEN and card.dio.value == 0x1
    assert [v for _t, _ch, v in card.history[-2:]] == [0x2000, 0x2000]


def test_each_input_goes_to_its_own_channel_with_its_own_scale_and_safe_writes_0v(card):
    """Oracle: the wiring table of model_facts §5 as configured. With u1 not wired, u2 on DA2 (5 V/MU) and u3 on
    DA0 (2 V/MU), each DA register holds the code of its own input times its own scale; ``safe()`` alone (before
    ``close()``) puts 0x2000 (0 V) on every wired channel and the safe DOUT on the pins."""
    be, sc = _backend(card, dac_channels=[-1, 2, 0], volts_per_mu=[10.0, 5.0, 2.0], dout_safe=0x3)
    be.open(None, SimClock())
    be.write(0, np.array([0.3, 0.5, -1.0]))
    card.tick()
    assert card.outputs[2] == R.volts_to_code(2.5) and card.outputs[0] == R.volts_to_code(-2.0)
    assert card.outputs[1] == 0x2000  # u1 is not wired
    be.safe()
    card.tick()
    assert card.outputs[0] == card.outputs[2] == 0x2000 and card.dio.value == 0x3
    be.close()


def test_ldac_holds_the_outputs(card):
    card.gpioc.value = R.DACEN | R.LDAC
    card.da[0].value = 0x3000
    card.tick()
    assert card.outputs[0] == 0x2000  # held
    card.gpioc.value = R.DACEN
    card.tick()
    assert card.outputs[0] == 0x3000


def test_encoder_angles_and_counter_wrap_around(card):
    be, sc = _backend(card, counts_per_rev=[4096, 8192], angle_sign=[1.0, -1.0], angle_offset_deg=[-45.0, 10.0])
    be.open(None, SimClock())
    card.tick()
    y = np.zeros(2)
    be.read(0, y)
    assert y[0] == pytest.approx(math.radians(-45.0)) and y[1] == pytest.approx(math.radians(10.0))
    # up past +2^31, a full wrap, back down (steps below 2^31 counts between two reads: the unwrapping assumes it)
    for step, pos in enumerate((2**31 - 5, 2**31 + 20, 2**32 + 7, 2**31 + 100, 1000, -5)):
        card.set_position(0, pos)
        be.read(step + 1, y)
        assert angle_to_counts(y[0], 4096, 1.0, math.radians(-45.0)) == pos
        if pos == 2**31 + 20:
            assert card.irc[0].value == -(2**31) + 20  # the counter itself wrapped to negative values
            assert y[0] == pytest.approx(math.radians(-45.0) + 2 * math.pi * (2**31 + 20) / 4096, rel=1e-12)
    card.set_position(1, -1000)
    be.read(10, y)
    assert y[1] == pytest.approx(math.radians(10.0) + 2 * math.pi * 1000 / 8192, rel=1e-12)
    be.close()


def test_registers_are_single_width_views_and_the_device_is_checked(card, tmp_path):
    maps = R.UioMaps(card.device, card.sysfs_root)
    try:
        import ctypes

        assert isinstance(maps.reg(0, R.GPIOC, 4), ctypes.c_uint32) and isinstance(maps.reg(1, R.DA[3], 2),
                                                                                     ctypes.c_uint16)  # fmt: skip
        assert isinstance(maps.reg(2, R.IRC[1], 4, signed=True), ctypes.c_int32)
        assert maps.base[1] == 0x100  # the map's in-page offset is added
        with pytest.raises(ValueError, match="unaligned"):
            maps.reg(0, 0x55, 4)
    finally:
        maps.close()
    name = card.folder / "sys" / "class" / "uio" / "uio0" / "name"
    name.write_text("not-mf624\n")
    be, _ = _backend(card)
    with pytest.raises(BackendError, match="says 'not-mf624', not 'mf624'"):
        be.open(None, SimClock())


def _emulator(tmp_path, over):
    """The emulated card, and the scenario of the loop wired to the sysfs folder the card makes."""
    proc, d, dev, sysfs = start_card(tmp_path, over)
    over = {**over, "realtime": {**over.get("realtime", {}), "mf624": {"sysfs_root": sysfs}}}
    return proc, d, dev, load_scenario("nominal", over)


def warm_law(sc):
    """Compile the law's own step (the one the Python test steps call) before the clock starts."""
    from ricsmc.sim.simulator import make_controller

    c = make_controller(sc, "ric-ismc-retuned")
    c.step(c.init(), 0.0, np.zeros(2), np.zeros((3, 3)))


def test_a_stalled_law_drives_the_card_to_0v_within_two_periods(tmp_path):
    """Watchdog on the emulated card (Ts = 30 ms: the bound is measured on the emulator's 0.2 ms looks). The
    watchdog's limit is Ts + 20 ms: a machine hiccup shorter than 20 ms (two test suites on two cores) does not
    trip it before the stall, and the card is still at 0 V within two periods of the stall."""
    over = {"duration": 2.0, "Ts": 0.03, "initial": {"trim": False, "psi_deg": -45.0},
            "realtime": {"safe_ramp_s": 0.0, "mf624": {"watchdog_ms": 20.0}},
            "controllers": {"ric-ismc": {"velocity_cutoff": [25.0, 25.0]}}}  # stable filter at Ts = 30 ms  # fmt: skip
    proc, d, dev, sc = _emulator(tmp_path, over)
    warm_law(sc)
    from ricsmc.laws import get_law

    law, k, stall = get_law("ric-ismc").step, [0], []

    def step(P, S, t, y, r, fb, cmd, diag):
        law(P, S, t, y, r, fb, cmd, diag)
        cmd[0] = 0.02  # a small torque (u1 about 0.39 MU): the DAC of u1 is away from 0 V before the stall
        if k[0] == 10:
            stall.append(time.monotonic_ns())
            time.sleep(0.3)
        k[0] += 1

    try:
        res = run_realtime(sc, f"mf624:{dev}", "ric-ismc", step=step)  # no lead stage: u1 holds its value
    finally:
        h = stop_card(proc, d)
    assert res.realtime["stop_kind"] == "watchdog" and res.realtime["watchdog"]["tripped"]
    assert stall, f"the watchdog tripped at period {k[0]}, before the stall at period 10 (a hiccup of the machine)"
    ch = sc.realtime.mf624.dac_channels[0]
    before = [c for t, c_, c in h["history"] if c_ == ch and t < stall[0]]
    assert before and before[-1] != 0x2000
    t_zero = min(t for t, c_, c in h["history"] if c_ == ch and c == 0x2000 and t > stall[0])
    assert t_zero - stall[0] <= 2 * sc.Ts * 1e9
    assert h["outputs"] == [0x2000] * 8 and not h["gpioc"] & R.DACEN


def test_emergency_stop_input_fails_the_read(card):
    be, sc = _backend(card, estop_din_bit=3)
    be.open(None, SimClock())
    y = np.zeros(2)
    be.read(0, y)
    card.dio.value = 1 << 3  # the switch pulls DIN3 high (DIN and DOUT share the register on the card)
    with pytest.raises(BackendError, match=r"emergency-stop input DIN3 is set \(realtime.mf624.estop_din_bit\)"):
        be.read(1, y)
    be.close()


@pytest.mark.parametrize(("mf", "text"), [
    ({"dac_channels": (0, 0, 1)}, r"realtime\.mf624\.dac_channels must name three distinct DA channels in 0\.\.7 "
                                  r"\(-1: not wired\) for u1, u2, u3, got \[0, 0, 1\]"),
    ({"dac_channels": (0, 1, 8)}, r"realtime\.mf624\.dac_channels must name three distinct DA channels in 0\.\.7 "
                                  r"\(-1: not wired\) for u1, u2, u3, got \[0, 1, 8\]"),
    ({"irc_channels": (1, 1)}, r"realtime\.mf624\.irc_channels must name two distinct IRC counters in 0\.\.3 "
                               r"\(elevation, azimuth\), got \[1, 1\]"),
    ({"irc_channels": (0, 4)}, r"realtime\.mf624\.irc_channels must name two distinct IRC counters in 0\.\.3"),
])  # fmt: skip
def test_wiring_made_in_code_is_refused_before_the_card_is_touched(card, mf, text):
    """Oracle: the card's channel counts (model_facts §5: DA0..DA7, IRC0..IRC3) and the wiring rule that each
    input has a channel of its own. A ``[realtime.mf624]`` record made in code (``dataclasses.replace``) skips
    the check a TOML table gets when it is read; the backend checks it when it is made, so ``run_realtime``
    fails with the field and the allowed range, and the card is never initialised (its DA registers still hold
    the zeros of the fresh file, not the 0x2000 of an init)."""
    import dataclasses

    from ricsmc import ConfigError

    sc = load_scenario("nominal", {"duration": 0.05, "realtime": {"mf624": {"sysfs_root": card.sysfs_root}}})
    rt = dataclasses.replace(sc.realtime, mf624=dataclasses.replace(sc.realtime.mf624, **mf))
    with pytest.raises(ConfigError, match=text):
        Mf624Backend(card.device, rt)
    with pytest.raises(ConfigError, match=text):
        run_realtime(dataclasses.replace(sc, realtime=rt), f"mf624:{card.device}", "ric-ismc-retuned",
                     clock=SimClock())  # fmt: skip
    assert [d.value for d in card.da] == [0] * 8 and card.gpioc.value == 0 and card.ircctrl.value == 0

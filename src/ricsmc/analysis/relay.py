"""Describing-function (harmonic-balance) estimate of a relay limit cycle, and the relay loop of law (50).

A relay ``v = -h sgn(σ)`` closes a loop with a linear part ``σ = G(s) (v - τ0)`` (``τ0`` a constant load at
the relay's output). Under the **filtering hypothesis** (the linear part passes the fundamental of the
relay's square wave and attenuates its harmonics, ``|G(3jω)| ≪ |G(jω)|``), σ is close to
``σ̄ + A sin ωt`` and the relay is replaced by its describing function. For the ideal symmetric relay
without bias

    N(A) = 4 h / (π A),     harmonic balance  1 + N(A) G(jω) = 0,

so the oscillation frequency ω0 is where the phase of G crosses −180° (``Im G = 0``, ``Re G < 0``) and the
amplitude is ``A = 4 h |G(jω0)| / π``. The DF of a relay without hysteresis is real, so ω0 does not depend
on the amplitude or the bias: only A does.

With a constant load ``τ0`` the relay output has a mean and a duty ``d = arccos(σ̄/A)/π`` (the fraction of
the period with σ < 0, where the relay gives ``+h``). Its mean and fundamental are

    h̄ = h (2d − 1),      N = 4 h sin(π d) / (π A) = 4 h sqrt(1 − (σ̄/A)²) / (π A),

and the two-input harmonic balance is

    DC:    σ̄ = G(0) (h̄ − τ0)          (h̄ = τ0 when G has a pole at 0),
    AC:    A = 4 h |G(jω0)| sin(π d) / π,     σ̄ = A cos(π d).

When no duty in (0, 1) balances, the relay never switches (e.g. ``|τ0| > h`` with a finite G(0)): it sits
on one level and no cycle is predicted.

Validity: the filtering hypothesis (checked by ``harmonic_ratio = |G(3jω0)|/(3|G(jω0)|)``, the relative size of
the third harmonic in σ; small, say < 0.1, is good), a cycle slow against the sample time (ω0 Ts ≪ 1), and
nothing else nonlinear in the loop: in particular an actuator that does not saturate (for the twin, where
the command does, see :mod:`ricsmc.analysis.harmonic`). A
harmonic-balance solution is a *stable* cycle if a larger amplitude (smaller equivalent gain N) decays and a
smaller one grows: the roots of ``den + N num`` move to the left half-plane for ``N = (1 − ε) N0`` and to the
right for ``N = (1 + ε) N0`` (Loeb's criterion through the equivalent gain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "RelayCycle",
    "relay_cycles",
    "phase_crossovers",
    "law50_relay_loop",
    "sigma_to_error",
]


@dataclass(frozen=True)
class RelayCycle:
    """One harmonic-balance solution of a relay loop.

    Attributes
    ----------
    omega : float
        Oscillation frequency ω0 [rad/s] (phase of G at −180°).
    amplitude : float
        Amplitude A of the fundamental of σ (units of σ).
    bias : float
        Mean σ̄ of σ.
    duty : float
        Fraction d of the period with σ < 0 (relay on ``+h``).
    gain : float
        Equivalent gain N0 of the fundamental.
    stable : bool
        Loeb's criterion through the equivalent gain (module docstring).
    harmonic_ratio : float
        ``|G(3jω0)| / (3 |G(jω0)|)``: third harmonic of σ relative to the fundamental (filtering hypothesis).
    """

    omega: float
    amplitude: float
    bias: float
    duty: float
    gain: float
    stable: bool
    harmonic_ratio: float


def _freq(num: np.ndarray, den: np.ndarray, w: np.ndarray | float, delay: float) -> np.ndarray:
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay)


def phase_crossovers(num: np.ndarray, den: np.ndarray, delay: float = 0.0, w_min: float = 1e-2,
                     w_max: float = 1e4, n: int = 4000) -> list[float]:  # fmt: skip
    """Frequencies [rad/s] where ``G = num/den`` (times ``e^{−s delay}``) is real and negative.

    Sign changes of ``Im G(jω)`` on a log grid, refined by Brent's method; ``Re G < 0`` there.

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients of G, highest power first.
    delay : float, optional
        Pure delay [s] (e.g. half a sample time for a ZOH).
    w_min, w_max : float, optional
        Search range [rad/s].
    n : int, optional
        Grid points.

    Returns
    -------
    list of float
        The crossover frequencies, ascending.
    """
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    w = np.logspace(math.log10(w_min), math.log10(w_max), n)
    g = _freq(num, den, w, delay)
    im = g.imag
    out = []
    for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
        w0 = brentq(lambda x: float(_freq(num, den, x, delay).imag), w[i], w[i + 1], xtol=1e-12, rtol=1e-12)
        if float(_freq(num, den, w0, delay).real) < 0.0:
            out.append(float(w0))
    return out


def _max_real(den: np.ndarray, num: np.ndarray, gain: float) -> float:
    n = np.zeros(max(den.size, num.size))
    n[-den.size :] += den
    n[-num.size :] += gain * num
    return float(np.max(np.roots(np.trim_zeros(n, "f")).real))


def relay_cycles(num: np.ndarray, den: np.ndarray, h: float, tau0: float = 0.0, delay: float = 0.0,
                 n_duty: int = 400) -> list[RelayCycle]:  # fmt: skip
    """Harmonic-balance solutions of ``v = −h sgn σ`` around ``σ = G(s)(v − τ0)`` (module docstring).

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients of G (highest power first); ``den`` may have a root at 0 (integrator).
    h : float
        Relay level, > 0.
    tau0 : float, optional
        Constant load at the relay output (the torque the loop must supply at the operating point).
    delay : float, optional
        Pure delay [s] added to G (in the balance; the stability test uses the rational part only).
    n_duty : int, optional
        Grid of the duty search (sign changes of the balance residual are refined by Brent's method).

    Returns
    -------
    list of RelayCycle
        One per solution (possibly several per crossover, e.g. a stable and an unstable cycle); empty when
        the phase never crosses −180° or the relay never switches.
    """
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"h must be > 0, got {h!r}")
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    integrator = den[-1] == 0.0
    g0 = math.inf if integrator else float(num[-1] / den[-1])
    out: list[RelayCycle] = []
    for w0 in phase_crossovers(num, den, delay):
        mag = float(abs(_freq(num, den, w0, delay)))
        ratio = float(abs(_freq(num, den, 3.0 * w0, delay))) / (3.0 * mag)

        def state(d: float, mag: float = mag) -> tuple[float, float, float]:
            hb = h * (2.0 * d - 1.0)
            amp = 4.0 * h * mag * math.sin(math.pi * d) / math.pi
            bias = amp * math.cos(math.pi * d) if integrator else g0 * (hb - tau0)
            return hb, amp, bias

        def resid(d: float) -> float:
            # integrator: the DC balance h̄ = τ0 fixes the duty (σ̄ follows from the AC balance); otherwise the
            # AC balance σ̄ = A cos(πd) must meet the DC one σ̄ = G(0)(h̄ − τ0)
            hb, amp, bias = state(d)
            return hb - tau0 if integrator else amp * math.cos(math.pi * d) - bias

        grid = np.linspace(1e-9, 1.0 - 1e-9, n_duty)
        res = np.array([resid(d) for d in grid])
        for i in np.flatnonzero(np.sign(res[:-1]) * np.sign(res[1:]) < 0):
            d = brentq(resid, grid[i], grid[i + 1], xtol=1e-13)
            _, amp, bias = state(d)
            if amp <= 0.0:
                continue
            gain = 4.0 * h * math.sin(math.pi * d) / (math.pi * amp)
            eps = 0.05
            stable = _max_real(den, num, (1 - eps) * gain) < 0.0 < _max_real(den, num, (1 + eps) * gain)
            out.append(RelayCycle(w0, amp, bias, d, gain, bool(stable), ratio))
    return out


def law50_relay_loop(a: float, B: float, grav_stiffness: float, T_motor: float, Lambda: float, lambda1: float,
                     wf: float, zf: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """``G(s) = σ(s)/τ_v(s)``: from the switching torque of law (50) to σ, the linear part closed.

    The loop of :func:`ricsmc.synthesis.design.loop_margins` (``C``, ``F``, ``A``, ``P`` there) with the switching
    torque ``τ_v`` added to the command::

        e = A P (τ_v − C e)             so  e = A P τ_v / (1 + C A P)
        σ = S(s) e,   S = s F + 2Λ + Λ²/s   (the σ of (5), corrected, with the filtered rate)

    With ``Df = s² + 2 zf wf s + wf²``, ``Da = (T s + 1)²``, ``Dp = a s² + B s + g``:

        G = Ns / Dcl,  Ns = wf² s² + (2Λ s + Λ²) Df,
        Dcl = s Df Da Dp + a [kd wf² s² + (kp s + ki) Df]   (the linear closed loop's characteristic polynomial)

    with ``kd = 2Λ + λ1``, ``kp = Λ² + 2Λλ1``, ``ki = λ1Λ²``. ``G(0) = 1/(a λ1) = 1/η1``: a constant switching
    torque is balanced by the RIC term ``−η1 σ``.

    Returns
    -------
    (num, den) : tuple of numpy.ndarray
        Coefficients, highest power first.
    """
    s = np.poly1d([1.0, 0.0])
    Df = np.poly1d([1.0, 2.0 * zf * wf, wf * wf])
    Da = np.poly1d([T_motor * T_motor, 2.0 * T_motor, 1.0])
    Dp = np.poly1d([a, B, grav_stiffness])
    kd = 2.0 * Lambda + lambda1
    kp = Lambda * Lambda + 2.0 * Lambda * lambda1
    ki = lambda1 * Lambda * Lambda
    Ns = wf * wf * s * s + (2.0 * Lambda * s + Lambda * Lambda) * Df
    Dcl = s * Df * Da * Dp + a * (kd * wf * wf * s * s + (kp * s + ki) * Df)
    return np.asarray(Ns.coeffs, dtype=float), np.asarray(Dcl.coeffs, dtype=float)


def sigma_to_error(Lambda: float, wf: float, zf: float, omega: float) -> float:
    """``|E/Σ(jω)| = 1/|S(jω)|``, ``S = s F + 2Λ + Λ²/s``: converts a σ amplitude into an angle amplitude."""
    s = 1j * omega
    F = wf * wf / (s * s + 2.0 * zf * wf * s + wf * wf)
    return float(1.0 / abs(s * F + 2.0 * Lambda + Lambda * Lambda / s))

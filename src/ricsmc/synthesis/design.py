"""Design relations of the RIC-based integral sliding mode controller (paper Section II).

Pure functions: transfer functions, characteristic polynomials and the Lyapunov gain bounds of
``/work/shared/paper/ric_ismc_ce150.md``, equations (5)-(38) and (50), read with the errata of
``model_facts.md`` §4:

* the generalised error is ``σ = ė + 2Λ e + Λ² ∫e`` (not (5) as printed, which would not give (8), (9), (22));
* the nominal reference-to-output map (11) has no stray factor ``s``.

Equation numbers in the docstrings refer to the paper.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

__all__ = [
    "nominal_plant",
    "ric_compensator",
    "q_filter",
    "closed_loop_polynomial",
    "disturbance_to_error_tf",
    "reference_to_nominal_output_tf",
    "lyapunov_gain_bounds",
    "invariant_set_radius",
    "reaching_time_bound",
    "gains_from_paper",
    "lumped_uncertainty_bound",
    "boundary_layer_cover",
    "loop_margins",
]


# --------------------------------------------------------------------------------------------------
# argument validation
# --------------------------------------------------------------------------------------------------
def _positive(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def _nonnegative(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return v


def _open_unit(name: str, value: float) -> float:
    v = float(value)
    if not (0.0 < v < 1.0):
        raise ValueError(f"{name} must be in (0, 1), got {value!r}")
    return v


def _half_open_unit(name: str, value: float) -> float:
    v = float(value)
    if not (0.0 <= v < 1.0):
        raise ValueError(f"{name} must be in [0, 1), got {value!r}")
    return v


def _nonzero(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v != 0.0):
        raise ValueError(f"{name} must be finite and nonzero, got {value!r}")
    return v


# --------------------------------------------------------------------------------------------------
# transfer functions
# --------------------------------------------------------------------------------------------------
def nominal_plant(a_n: float) -> ct.TransferFunction:
    """Nominal plant of (7): ``P_n(s) = 1 / (a_n s²)``.

    Parameters
    ----------
    a_n : float
        Nominal inertia, > 0.

    Returns
    -------
    control.TransferFunction
        The double integrator ``1/(a_n s²)`` (Fig. 1, text below (9)).
    """
    a_n = _positive("a_n", a_n)
    return ct.tf([1.0], [a_n, 0.0, 0.0])


def ric_compensator(a_n: float, lam: float) -> ct.TransferFunction:
    """RIC feedback compensator of (17): ``K(s) = a_n λ s`` (text above (19)).

    Parameters
    ----------
    a_n : float
        Nominal inertia, > 0.
    lam : float
        Cut-off frequency λ of the resulting Q filter (19), rad/s, > 0.

    Returns
    -------
    control.TransferFunction
        The (improper) derivative compensator ``a_n λ s``.
    """
    a_n = _positive("a_n", a_n)
    lam = _positive("lam", lam)
    return ct.tf([a_n * lam, 0.0], [1.0])


def q_filter(P_n: ct.TransferFunction, K: ct.TransferFunction) -> ct.TransferFunction:
    """Q filter of the RIC parametrisation (18): ``Q = P_n K / (1 + P_n K)``.

    The result is a minimal realisation with a monic denominator. With ``P_n = 1/(a_n s²)`` and
    ``K = a_n λ s`` it equals ``λ / (s + λ)``, eq. (19).

    Parameters
    ----------
    P_n : control.TransferFunction
        Nominal plant.
    K : control.TransferFunction
        RIC compensator.

    Returns
    -------
    control.TransferFunction
        ``Q(s)``, pole-zero cancellations removed.
    """
    L = ct.minreal(P_n * K, verbose=False)
    Q = ct.minreal(ct.feedback(L, 1), verbose=False)
    num = np.atleast_1d(np.asarray(Q.num[0][0], dtype=float))
    den = np.atleast_1d(np.asarray(Q.den[0][0], dtype=float))
    lead = den[0]
    return ct.tf(num / lead, den / lead)


def closed_loop_polynomial(Lambda: float, lambda1: float) -> np.ndarray:
    """Characteristic polynomial of the linear closed loop of law (50) with λ2 = 0.

    On ``a_n q̈ = τ − d`` with ``σ = ė + 2Λe + Λ²∫e`` (erratum to (5)),

    ``s³ + (2Λ + λ1) s² + (Λ² + 2Λλ1) s + λ1Λ² = (s + Λ)² (s + λ1)``.

    Parameters
    ----------
    Lambda : float
        Outer-loop bandwidth Λ, > 0.
    lambda1 : float
        RIC gain λ1 (η1 = a_n λ1), > 0.

    Returns
    -------
    numpy.ndarray
        Coefficients, highest power first, shape (4,).
    """
    L = _positive("Lambda", Lambda)
    l1 = _positive("lambda1", lambda1)
    return np.array([1.0, 2.0 * L + l1, L * L + 2.0 * L * l1, l1 * L * L])


def disturbance_to_error_tf(a_n: float, Lambda: float, lambda1: float) -> ct.TransferFunction:
    """Disturbance-to-error map of law (50) with λ2 = 0, zero reference.

    ``E(s)/D(s) = −s / (a_n (s + Λ)² (s + λ1))``.

    Derivation: plant ``a_n q̈ = τ − d``, ``q_ref = 0`` so ``e = q``, control
    ``τ = −a_n(2Λė + Λ²e) − a_n λ1 σ`` with ``σ = ė + 2Λe + Λ²∫e``. In Laplace form
    ``a_n s² E = −a_n(2Λs + Λ²)E − a_n λ1 (s + 2Λ + Λ²/s) E − D``; multiplying by ``s/a_n``,
    ``[s³ + (2Λ+λ1)s² + (Λ²+2Λλ1)s + λ1Λ²] E = −(s/a_n) D`` and the bracket is
    ``(s+Λ)²(s+λ1)`` (:func:`closed_loop_polynomial`). The zero at ``s = 0`` (integral action in σ)
    makes the DC gain zero: constant disturbances are rejected.

    Parameters
    ----------
    a_n : float
        Nominal inertia, > 0.
    Lambda : float
        Outer-loop bandwidth Λ, > 0.
    lambda1 : float
        RIC gain λ1, > 0.

    Returns
    -------
    control.TransferFunction
    """
    a_n = _positive("a_n", a_n)
    den = a_n * closed_loop_polynomial(Lambda, lambda1)
    return ct.tf([-1.0, 0.0], den)


def reference_to_nominal_output_tf(Lambda: float) -> ct.TransferFunction:
    """Nominal loop of Fig. 1 without feed-forward, eq. (11) corrected (erratum: no stray ``s``).

    ``q_n/q_ref = C P_n / (1 + C P_n) = (2Λs + Λ²) / (s² + 2Λs + Λ²)`` with ``C = a_n(2Λs + Λ²)``
    and ``P_n = 1/(a_n s²)``; independent of ``a_n``. With the feed-forward ``C_ff = a_n s²`` the
    nominal output equals the reference.

    Parameters
    ----------
    Lambda : float
        Outer-loop bandwidth Λ, > 0.

    Returns
    -------
    control.TransferFunction
    """
    L = _positive("Lambda", Lambda)
    return ct.tf([2.0 * L, L * L], [1.0, 2.0 * L, L * L])


# --------------------------------------------------------------------------------------------------
# Lyapunov redesign bounds
# --------------------------------------------------------------------------------------------------
def lyapunov_gain_bounds(rho: float, p0: float, sigma: float, theta: float) -> tuple[float, float]:
    """Smallest gains (η1, η2) satisfying (36), so that (35) ``V̇ ≤ −a_n⁻¹(1−θ)η1σ²`` holds.

    ``η1 ≥ (ρ − p0) / (θ|σ|)``, ``η2 ≥ p0``. η1 is non-negative by definition (text below (31)),
    so the bound is clipped at 0 when ``ρ ≤ p0``.

    Parameters
    ----------
    rho : float
        Disturbance size ρ of (27), >= 0.
    p0 : float
        Bound of the compensation error ``|p| ≤ p0`` (14), >= 0.
    sigma : float
        Generalised error at which the bound is evaluated, nonzero.
    theta : float
        Splitting constant θ of (34), in (0, 1).

    Returns
    -------
    tuple of float
        ``(eta1_min, eta2_min)``.

    Raises
    ------
    ValueError
        If an argument is outside its range; the message names it.
    """
    rho = _nonnegative("rho", rho)
    p0 = _nonnegative("p0", p0)
    sigma = _nonzero("sigma", sigma)
    theta = _open_unit("theta", theta)
    eta1 = max(rho - p0, 0.0) / (theta * abs(sigma))
    return eta1, p0


def invariant_set_radius(rho: float, p0: float, eta1: float, theta: float) -> float:
    """Radius of the positively invariant set Ω_η (37): ``|σ| ≤ (ρ − p0) / (η1 θ)``.

    Clipped at 0 when ``ρ ≤ p0``; the radius shrinks as ``1/η1``.

    Parameters
    ----------
    rho : float
        Disturbance size ρ, >= 0.
    p0 : float
        Compensation-error bound p0, >= 0.
    eta1 : float
        RIC gain η1 of (30), > 0.
    theta : float
        Splitting constant θ, in (0, 1).

    Returns
    -------
    float
        The radius, >= 0.

    Raises
    ------
    ValueError
        If an argument is outside its range; the message names it.
    """
    rho = _nonnegative("rho", rho)
    p0 = _nonnegative("p0", p0)
    eta1 = _positive("eta1", eta1)
    theta = _open_unit("theta", theta)
    return max(rho - p0, 0.0) / (eta1 * theta)


def reaching_time_bound(sigma0: float, eta2: float, rho: float, a_n: float, k: float = 0.0) -> float:
    """Upper bound on the time to reach σ = 0 with the switching law (31).

    With ``τ_v = −η2/(1−k) sgn σ`` and ``|τ_dis − τ̂_dis| ≤ ρ`` (ideal sliding, ``η2 > ρ``), (38) gives
    ``V̇ ≤ −a_n⁻¹(η2 − ρ)|σ|``; since ``V̇ = |σ| d|σ|/dt``, ``d|σ|/dt ≤ −(η2 − ρ)/a_n`` and

    ``t_r ≤ a_n |σ0| / (η2 − ρ)``.

    The factor ``1/(1−k) ≥ 1`` only enlarges the switching gain, so the bound holds (conservatively)
    for every ``k ∈ [0, 1)``.

    Parameters
    ----------
    sigma0 : float
        Initial generalised error σ(0).
    eta2 : float
        Switching gain η2, must exceed ρ.
    rho : float
        Bound on the compensation error, >= 0.
    a_n : float
        Nominal inertia, > 0.
    k : float, optional
        Constant k of (27), in [0, 1).

    Returns
    -------
    float
        Reaching-time bound in seconds (0 if ``σ0 = 0``).

    Raises
    ------
    ValueError
        If ``η2 ≤ ρ`` or an argument is outside its range.
    """
    s0 = float(sigma0)
    if not math.isfinite(s0):
        raise ValueError(f"sigma0 must be finite, got {sigma0!r}")
    rho = _nonnegative("rho", rho)
    a_n = _positive("a_n", a_n)
    _half_open_unit("k", k)
    e2 = float(eta2)
    if not (math.isfinite(e2) and e2 > rho):
        raise ValueError(f"eta2 must be > rho = {rho!r} (ideal sliding), got {eta2!r}")
    return a_n * abs(s0) / (e2 - rho)


def gains_from_paper(a_n: float, lambda1: float, lambda2: float, k: float = 0.0) -> tuple[float, float]:
    """Effective gains of law (50) from the paper's λ parameters.

    Substitution above (50): ``η1 = a_n λ1``, ``η2 = a_n λ2``; the laws (30), (31) then apply
    ``η1/(1−k)`` to σ and ``η2/(1−k)`` to ``sgn σ``. With ``k = 0`` (the paper's choice) these are
    ``a_n λ1`` and ``a_n λ2``.

    Parameters
    ----------
    a_n : float
        Nominal inertia, > 0.
    lambda1 : float
        RIC gain λ1, >= 0.
    lambda2 : float
        Switching gain λ2, >= 0.
    k : float, optional
        Constant k of (27), in [0, 1).

    Returns
    -------
    tuple of float
        ``(η1/(1−k), η2/(1−k))``.
    """
    a_n = _positive("a_n", a_n)
    lambda1 = _nonnegative("lambda1", lambda1)
    lambda2 = _nonnegative("lambda2", lambda2)
    k = _half_open_unit("k", k)
    return a_n * lambda1 / (1.0 - k), a_n * lambda2 / (1.0 - k)


def lumped_uncertainty_bound(*, inertia: float, viscous: float, coulomb: float, level: float, rate_max: float,
                             accel_max: float, disturbance_max: float = 0.0,
                             reaction_max: float = 0.0) -> float:  # fmt: skip
    """A-priori bound D of the lumped uncertainty of one axis that the switching and RIC terms must carry [N*m].

    With the nominal model compensated (gravity, friction at the reference rate, couplings, inertia in the
    equivalent control), what is left of the torque balance of the sliding dynamics is::

        a sigma' = -(eta1 sigma + eta2 sat(sigma/Phi))/(1-k) + Delta,
        |Delta| <= D = d_max + level (B |dq_ref|_max + C + a_n |ddq_ref|_max + r_max)

    the external disturbance (wind torque ``disturbance_max``), the relative error ``level`` of the friction at
    the peak reference rate, of the inertia on the peak reference acceleration, and of the reaction torque
    (``reaction_max`` = nominal reaction torque at full input; 0 on the elevation). The feedback parts of the
    equivalent control (2 Lambda e' + Lambda^2 e) are small inside the layer and are not counted; neither are
    the actuator's lag and the observer's error, which the loop's linear gain must tolerate. All arguments
    are >= 0.
    """
    vals = {"inertia": inertia, "viscous": viscous, "coulomb": coulomb, "level": level, "rate_max": rate_max,
            "accel_max": accel_max, "disturbance_max": disturbance_max, "reaction_max": reaction_max}  # fmt: skip
    for name, v in vals.items():
        _nonnegative(name, v)
    return disturbance_max + level * (viscous * rate_max + coulomb + inertia * accel_max + reaction_max)


def boundary_layer_cover(eta1: float, eta2: float, phi: float, k: float = 0.0) -> float:
    """Torque the law opposes to sigma at the edge of its boundary layer, (eta2 + eta1 Phi)/(1 - k) [N*m].

    Sizing rule: if it is at least the lumped bound D (:func:`lumped_uncertainty_bound`), then on |sigma| = Phi
    ``sigma sigma' <= -Phi ((eta2 + eta1 Phi)/(1-k) - D)/a <= 0``, so the layer |sigma| <= Phi is positively
    invariant (the boundary-layer form of (35)-(37)).
    """
    _nonnegative("eta1", eta1)
    _nonnegative("eta2", eta2)
    _nonnegative("phi", phi)
    k = _half_open_unit("k", k)
    return (eta2 + eta1 * phi) / (1.0 - k)


# --------------------------------------------------------------------------------------------------
# small-signal loop analysis
# --------------------------------------------------------------------------------------------------
def _law50_feedback(a: float, Lam: float, l1: float, wf: float | None, zf: float) -> ct.TransferFunction:
    """C(s) = a [(2 Lambda + lambda1) s F(s) + (Lambda^2 + 2 Lambda lambda1) + lambda1 Lambda^2 / s], the feedback
    part of (50) with the derivative through the velocity filter F (1 without ``wf``)."""
    s = ct.tf("s")
    if wf is None:
        F = ct.tf([1.0], [1.0])
    else:
        w = _positive("wf", wf)
        z = _positive("zf", zf)
        F = ct.tf([w * w], [1.0, 2.0 * z * w, w * w])
    kd = 2.0 * Lam + l1
    kp = Lam * Lam + 2.0 * Lam * l1
    ki = l1 * Lam * Lam
    return ct.minreal(a * (kd * s * F + kp + ki / s), verbose=False)


def loop_margins(
    a: float,
    B: float,
    grav_stiffness: float,
    T_motor: float,
    Lambda: float,
    lambda1: float,
    lead: ct.TransferFunction | None = None,
    wf: float | None = None,
    zf: float = 1.0 / math.sqrt(2.0),
) -> dict[str, float]:
    """Margins of the linearised elevation or azimuth loop of law (50) (λ2 = 0) with actuator lag.

    Open loop ``L = C(s) A(s) P(s)`` with

    * ``C(s) = a [(2Λ+λ1) s F(s) + (Λ² + 2Λλ1) + λ1Λ²/s]``, the feedback part of (50) on ``−e``
      (σ erratum), the derivative taken through ``F = wf² / (s² + 2 zf wf s + wf²)``;
    * ``A(s) = lead(s) / (T_motor s + 1)²``, the motor lag (47) and an optional lead compensator;
    * ``P(s) = 1 / (a s² + B s + grav_stiffness)``, the plant linearised at the operating point.

    For the elevation ``grav_stiffness = τ_g cos ψ`` with ψ measured from the downward vertical
    (``model_facts.md`` §2): it is negative above the horizontal (ψ > 90°), which is destabilising;
    for the azimuth it is 0. With ``B = grav_stiffness = 0``, no filter and no lag the closed-loop
    poles are those of ``(s+Λ)²(s+λ1)``.

    Parameters
    ----------
    a : float
        Inertia used by both controller and plant, > 0.
    B : float
        Viscous friction, >= 0.
    grav_stiffness : float
        Linearised gravity stiffness (N·m/rad), any sign.
    T_motor : float
        Motor time constant, >= 0 (0 means no lag).
    Lambda, lambda1 : float
        Controller parameters, > 0.
    lead : control.TransferFunction or None, optional
        Extra factor in the actuator path (None means 1).
    wf : float or None, optional
        Velocity-filter natural frequency, rad/s, > 0 (None means ``F = 1``).
    zf : float, optional
        Velocity-filter damping, > 0.

    Returns
    -------
    dict
        ``phase_margin_deg``, ``crossover_rad_s`` (gain crossover), ``gain_margin`` (absolute ratio,
        ``inf`` if the phase never crosses −180°; < 1 is the admissible gain *reduction* of a
        conditionally stable loop) from :func:`control.margin`, and
        ``max_real_closed_loop_pole`` of ``feedback(L, 1)`` (< 0 means stable).
    """
    a = _positive("a", a)
    B = _nonnegative("B", B)
    g = float(grav_stiffness)
    if not math.isfinite(g):
        raise ValueError(f"grav_stiffness must be finite, got {grav_stiffness!r}")
    T = _nonnegative("T_motor", T_motor)
    Lam = _positive("Lambda", Lambda)
    l1 = _positive("lambda1", lambda1)

    C = _law50_feedback(a, Lam, l1, wf, zf)
    A = ct.tf([1.0], [T * T, 2.0 * T, 1.0]) if T > 0.0 else ct.tf([1.0], [1.0])
    if lead is not None:
        A = lead * A
    P = ct.tf([1.0], [a, B, g])

    L = C * A * P
    gm, pm, _wcg, wcp = ct.margin(L)
    cl = ct.feedback(L, 1)
    poles = np.asarray(ct.poles(cl))
    return {
        "phase_margin_deg": float(pm),
        "crossover_rad_s": float(wcp),
        "gain_margin": float(gm),
        "max_real_closed_loop_pole": float(np.max(poles.real)),
    }

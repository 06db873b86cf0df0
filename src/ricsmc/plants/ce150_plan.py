"""Identification plan of the CE 150 (:class:`ricsmc.plants._plan.Plan`; docs/identification.md).

The CE 150 manual's order: motors and propellers first, then the bodies (inertia, friction, ballast), then
the couplings. Anchors: the gravity torque tau_g and the azimuth inertia a_phi (:mod:`ricsmc.ident._plans`).
"""

from __future__ import annotations

from ._plan import ExperimentSpec, Plan, StageSpec

__all__ = ["PLAN"]

PLAN = Plan(
    profile="ce150",
    experiments=(
        ExperimentSpec(
            "ident-ce150-static",
            ("motors",),
            (1.0, 1.0),
            static=True,
            purpose="static gravity torque and propeller characteristics: tau1(u1) = tau_g cos(psi), "
            "tau2(u2) = K u1 at eight held elevations",
        ),
        ExperimentSpec(
            "ident-ce150-motors",
            ("motors",),
            (1.0, 0.5),
            purpose="motor lags T1, T2 from fast small steps of both axes",
        ),
        ExperimentSpec(
            "ident-ce150-azimuth",
            ("motors", "body"),
            (0.1, 1.0),
            purpose="tail propeller a2, b2, T2 and the azimuth body (B_phi) with the main motor off",
        ),
        ExperimentSpec(
            "ident-ce150-elevation",
            ("body",),
            (1.0, 0.2),
            purpose="elevation body a_psi, B_psi, C_psi from steps below the horizontal",
        ),
        ExperimentSpec(
            "ident-ce150-friction",
            ("body",),
            (0.1, 1.0),
            purpose="azimuth Coulomb C_phi and viscous B_phi from small pulses and coast-downs",
        ),
        ExperimentSpec(
            "ident-ce150-ballast",
            ("body",),
            (1.0, 0.2),
            purpose="ballast torque K_b and servo lag T_b from a full-stroke move",
        ),
        ExperimentSpec(
            "ident-ce150-reaction",
            ("coupling",),
            (0.1, 1.0),
            purpose="reaction torque K, Tz, Tp with the body on its lower stop",
        ),
        ExperimentSpec(
            "ident-ce150-gyro",
            ("coupling",),
            (1.0, 0.5),
            purpose="gyroscopic k_G and centrifugal m_l from azimuth swings at held elevations",
        ),
        ExperimentSpec(
            "ident-ce150-validate",
            (),
            (1.0, 1.0),
            holdout=True,
            purpose="held-out validation: simultaneous steps of both axes and a ballast move",
        ),
    ),  # fmt: skip
    stages=(
        StageSpec("motors", ("a1", "b1", "T1", "a2", "b2", "T2"), "motors and propellers"),
        StageSpec(
            "body",
            ("a_psi", "B_psi", "C_psi", "B_phi", "C_phi", "K_b", "T_b"),
            "elevation and azimuth bodies, friction, ballast",
        ),  # fmt: skip
        StageSpec("coupling", ("K", "Tz", "Tp", "k_G", "m_l"), "reaction, gyroscopic and centrifugal couplings"),
    ),
    anchors=("tau_g", "a_phi"),
)

"""Identification plan of the TRMS 33-220 (:class:`ricsmc.plants._plan.Plan`; docs/identification.md).

Motors and rotors, then the pitch and yaw bodies, then the couplings. Anchors: Mg, I2 and the motor models'
scale k1, T10, k2, T20 (:mod:`ricsmc.ident._plans`).
"""

from __future__ import annotations

from ._plan import ExperimentSpec, Plan, StageSpec

__all__ = ["PLAN"]

PLAN = Plan(
    profile="trms-33-220",
    experiments=(
        ExperimentSpec(
            "ident-trms-static",
            ("motors",),
            (1.0, 1.0),
            static=True,
            purpose="static gravity moment and rotor characteristics: M1 = Mg sin(psi), M2 = kc tau1 at "
            "seven held pitches",
        ),
        ExperimentSpec(
            "ident-trms-yaw",
            ("motors", "body"),
            (0.1, 1.0),
            purpose="tail rotor a2, b2, T21 and the yaw body B1_phi, B2_phi with the main rotor off",
        ),
        ExperimentSpec(
            "ident-trms-pitch",
            ("motors", "body"),
            (1.0, 0.3),
            purpose="main motor T11 and the pitch body I1, B1_psi, B2_psi from pitch steps",
        ),
        ExperimentSpec(
            "ident-trms-coupling",
            ("coupling",),
            (1.0, 1.0),
            purpose="reaction kc, T0, Tp and gyroscopic Kgy from pitch steps and yaw swings",
        ),
        ExperimentSpec(
            "ident-trms-validate",
            (),
            (1.0, 1.0),
            holdout=True,
            purpose="held-out validation: simultaneous steps of both axes",
        ),
    ),  # fmt: skip
    stages=(
        StageSpec("motors", ("a1", "b1", "T11", "a2", "b2", "T21"), "motors and rotors"),
        StageSpec("body", ("I1", "B1_psi", "B2_psi", "B1_phi", "B2_phi"), "pitch and yaw bodies, friction"),
        StageSpec("coupling", ("kc", "T0", "Tp", "Kgy"), "reaction and gyroscopic couplings"),
    ),
    anchors=("Mg", "I2", "k1", "T10", "k2", "T20"),
)

"""Identification plans: the standard experiments of each plant profile, the stages, the fixed anchors.

A plan follows the CE 150 manual's order: motors and propellers first, then the bodies (inertia, friction,
ballast), then the couplings; each stage fixes what the stages before it found; ``joint`` refines every free
parameter on every fitted experiment from the staged values. ``validate`` experiments are held out of every
fit and only predicted.

Anchors. With angles as the only measurement, multiplying every torque of one axis and that axis' inertia by
the same factor leaves the angles unchanged (e.g. a_psi, B_psi, C_psi, tau_g, m_l, k_G, a1, b1, K_b on the
CE 150 elevation). One parameter per axis must therefore come from another measurement and stay fixed: the
gravity torque (weigh the body at a known arm) and the azimuth inertia (geometry, or a swing test). The TRMS
motor models tau = k/(T1 s + T0) u have two more such directions each (k, T1, T0 scaled together; k against
a, b), so its motor gains and denominators are normalised as well. ``docs/identification.md``.
"""

from __future__ import annotations

import importlib

from .._config import ConfigError
from ..plants import get_profile, profile_names
from ..plants._plan import STAGE_ORDER, ExperimentSpec, Plan, StageSpec

__all__ = ["ExperimentSpec", "StageSpec", "Plan", "PLANS", "get_plan", "STAGE_ORDER"]


def get_plan(profile: str) -> Plan:
    """The plan of ``profile``: ``PLAN`` of the module its record names (``PlantProfile.ident_plan_module``);
    ConfigError naming the profiles that have one otherwise."""
    prof = get_profile(profile)
    if not prof.ident_plan_module:
        have = [n for n in profile_names() if get_profile(n).ident_plan_module]
        raise ConfigError(f"no identification plan for profile {profile!r}; plans exist for {', '.join(have)}")
    plan = importlib.import_module(prof.ident_plan_module).PLAN
    if not isinstance(plan, Plan) or plan.profile != profile:
        raise RuntimeError(f"{prof.ident_plan_module}.PLAN must be the Plan of profile {profile!r}")
    return plan


#: profile -> plan, for every registered profile that has one
PLANS = {n: get_plan(n) for n in profile_names() if get_profile(n).ident_plan_module}

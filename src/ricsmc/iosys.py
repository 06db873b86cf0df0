"""The twin as a python-control system: :func:`nlsys` wraps a plant profile's kernel in a
``control.NonlinearIOSystem``, so that python-control's own tools (``input_output_response``,
``find_eqpt``, ``linearize``, a user's design code) run on the nonlinear model the simulator integrates.

The state equation is the profile's kernel ``rhs_into`` (the same compiled function as in the simulator and
:func:`ricsmc.linearize`), the outputs are the two angles in the profile's user frame::

    dx/dt = f(x, u, d),   y = (psi, phi) = user_angles(x)

with inputs u1, u2 (and u3, the CE 150's ballast command) in the profile's input unit, clipped to the input
limits by the kernel as on the rig, and optionally the external torques d_psi, d_phi [N*m]. The mechanical
stops are not part of it: the simulator projects the state onto them after each integration step, which no
ODE right-hand side can do, so a response that reaches a stop leaves the twin's behaviour there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._jit import plant_kernels
from .plants import get_profile, params_of

__all__ = ["nlsys"]


def nlsys(plant: Any, *, disturbance_inputs: bool = False, name: str | None = None) -> Any:
    """``control.NonlinearIOSystem`` of a plant profile's kernel (module docstring).

    Parameters
    ----------
    plant : profile parameter record (CE150Params, TRMSParams) or Scenario
        A Scenario contributes its nominal plant ``sc.plant``.
    disturbance_inputs : bool, optional
        Append the external torques (d_psi, d_phi) [N*m] as inputs.
    name : str, optional
        The system's name (default: the profile's).

    Returns
    -------
    control.NonlinearIOSystem
        States named after the profile's state names, inputs "u1", "u2" ("u3" with a ballast) and optionally
        "d_psi", "d_phi", outputs "psi", "phi" [rad, user frame]; continuous time.
    """
    p = params_of(plant)
    prof = get_profile(p.profile)
    kp = prof.pack(p)
    rhs = plant_kernels(prof.kernel_module).rhs_py
    nx = prof.nx
    nu = 3 if prof.has_ballast else 2
    inputs = ["u1", "u2", "u3"][:nu] + (["d_psi", "d_phi"] if disturbance_inputs else [])

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any = None) -> np.ndarray:
        uu = np.zeros(3)
        uu[:nu] = u[:nu]
        d = np.ascontiguousarray(u[nu : nu + 2], dtype=np.float64) if disturbance_inputs else np.zeros(2)
        out = np.empty(nx)
        rhs(float(t), np.ascontiguousarray(x, dtype=np.float64), uu, kp, d, out)
        return out

    def outfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any = None) -> np.ndarray:
        return np.asarray(prof.user_angles(np.asarray(x, dtype=np.float64)[None, :])[0])

    import control as ct  # python-control: 1.7 s to import, so only when a system is built

    return ct.nlsys(updfcn, outfcn, states=list(prof.state_names), inputs=inputs, outputs=["psi", "phi"],
                    name=name or prof.name, dt=0)  # fmt: skip

"""A stepped supertwist controller as a python-control system (needs the ``control``
package): ``nlsys(controller)`` is a discrete-time ``control.NonlinearIOSystem`` with
``dt = controller.ts``, inputs ``r``, ``theta``, ``theta_dot``, ``phi`` (and, with
``reference_derivatives=True``, ``r_dot`` and ``r_ddot``) and output ``u``, to interconnect
with python-control plants and simulate with ``control.input_output_response``.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from . import Controller

__all__ = ["nlsys"]

INPUTS = ("r", "theta", "theta_dot", "phi")
DERIVATIVES = ("r_dot", "r_ddot")


def nlsys(
    controller: Controller,
    *,
    name: str = "controller",
    inputs: Optional[Sequence[str]] = None,
    output: str = "u",
    reference_derivatives: bool = False,
) -> Any:
    """``controller`` as a discrete-time python-control system.

    Its one state counts samples. The output is :meth:`Controller.peek` (python-control may
    evaluate outputs more than once per sample; the controller's state does not move), the
    update :meth:`Controller.step`, once per sample: the torques are those of stepping the
    controller by hand, bit for bit. The controller is reset first.

    The inputs are ``r``, ``theta``, ``theta_dot``, ``phi``; the reference's derivatives are
    then taken as 0, right for a square wave or a step between its jumps. A reference that
    moves (a sine, a trajectory) needs them: with ``reference_derivatives=True`` the inputs
    are followed by ``r_dot`` and ``r_ddot``, as :meth:`Controller.step` takes them. ``inputs``
    renames the inputs (four, or six with the derivatives).
    """
    import control

    default = INPUTS + (DERIVATIVES if reference_derivatives else ())
    names = list(default if inputs is None else inputs)
    if len(names) != len(default):
        raise ValueError(
            f"inputs: {len(default)} names wanted ({', '.join(default)}), got {len(names)}"
        )
    controller.reset()

    def advance(t, x, u, params):
        controller.step(*u[: len(names)])
        return np.array([x[0] + 1.0])

    def torque(t, x, u, params):
        return np.array([controller.peek(*u[: len(names)])])

    return control.nlsys(
        advance,
        torque,
        inputs=names,
        outputs=[output],
        states=["samples"],
        dt=controller.ts,
        name=name,
    )

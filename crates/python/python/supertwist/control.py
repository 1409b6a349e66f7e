"""A stepped supertwist controller as a python-control system (needs the ``control``
package): ``nlsys(controller)`` is a discrete-time ``control.NonlinearIOSystem`` with
``dt = controller.ts``, inputs ``r``, ``theta``, ``theta_dot``, ``phi`` and output ``u``, to
interconnect with python-control plants and simulate with ``control.input_output_response``.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from . import Controller

__all__ = ["nlsys"]

INPUTS = ("r", "theta", "theta_dot", "phi")


def nlsys(controller: Controller, *, name: str = "controller", inputs: Sequence[str] = INPUTS, output: str = "u") -> Any:
    """``controller`` as a discrete-time python-control system.

    Its one state counts samples. The output is :meth:`Controller.peek` (python-control may
    evaluate outputs more than once per sample; the controller's state does not move), the
    update :meth:`Controller.step`, once per sample: the torques are those of stepping the
    controller by hand, bit for bit. The controller is reset first.
    """
    import control

    controller.reset()

    def advance(t, x, u, params):
        controller.step(u[0], u[1], u[2], u[3])
        return np.array([x[0] + 1.0])

    def torque(t, x, u, params):
        return np.array([controller.peek(u[0], u[1], u[2], u[3])])

    return control.nlsys(
        advance,
        torque,
        inputs=list(inputs),
        outputs=[output],
        states=["samples"],
        dt=controller.ts,
        name=name,
    )

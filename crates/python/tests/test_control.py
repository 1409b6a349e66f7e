"""python-control: a stepped controller as a discrete-time nlsys closes the loop around a
python-control plant and gives supertwist's own run of that loop."""

import importlib.util
import pathlib

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "control_loop.py"


def load_example():
    spec = importlib.util.spec_from_file_location("control_loop", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_python_control_loop_is_supertwists_loop():
    ex = load_example()
    t, r, theta, u = ex.closed_loop(seconds=6.0)
    ours = ex.supertwist_run(seconds=6.0)
    assert np.max(np.abs(theta - ours.signals["theta"])) < 1e-9
    assert np.max(np.abs(u - ours.signals["u"])) < 1e-6
    # And it tracks: within 0.01° at the end of the first step.
    k = int(round(4.999 / ex.TS))
    assert abs(np.degrees(r[k] - theta[k])) < 0.01


def test_a_moving_reference_reaches_the_controller_with_its_derivatives():
    import math

    import control

    from supertwist.control import nlsys

    ex = load_example()
    n = 4000
    t = np.arange(n) * ex.TS
    w = 2 * math.pi * 0.5
    a = math.radians(10.0)
    r, r_dot, r_ddot = a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)

    def loop(with_derivatives):
        c = ex.controller()
        inplist = ["controller.r"] + (["controller.r_dot", "controller.r_ddot"] if with_derivatives else [])
        system = control.interconnect(
            [ex.plant(), nlsys(c, reference_derivatives=with_derivatives)],
            inplist=inplist, inputs=[f"in{i}" for i in range(len(inplist))],
            outlist=["joint.theta", "controller.u"], outputs=["theta", "u"],
            connections=[["controller.theta", "joint.theta"], ["controller.theta_dot", "joint.theta_dot"],
                         ["controller.phi", "joint.phi"], ["joint.u", "controller.u"]],
        )
        u_in = np.vstack([r, r_dot, r_ddot]) if with_derivatives else r
        out = control.input_output_response(system, t, u_in)
        return out.outputs[0], out.outputs[1]

    theta, u = loop(True)
    # The torques are those of stepping the controller by hand with the derivatives, bit for bit.
    c = ex.controller()
    plant = ex.plant()
    x = np.zeros(4)
    for k in range(200):
        y = plant.C @ x
        assert c.step(r[k], y[0], y[1], y[2], r_dot[k], r_ddot[k]) == u[k]
        x = plant.A @ x + plant.B[:, 0] * u[k]
    # With its derivatives the sine is tracked; without them the controller lags behind it.
    late = slice(n // 2, n)
    with_err = np.max(np.abs(np.degrees(r[late] - theta[late])))
    theta0, _ = loop(False)
    without_err = np.max(np.abs(np.degrees(r[late] - theta0[late])))
    assert with_err < 0.2 < without_err, (with_err, without_err)

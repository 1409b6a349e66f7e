"""The lab from Python: the command line's numbers, scenarios as files, names and dicts, the
command line's errors, divergence as such, studies independent of threads, Ctrl-C."""

import json
import math
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

import supertwist


def test_run_paper_gives_the_command_lines_metrics_bit_for_bit(cli, tmp_path):
    subprocess.run([cli, "paper", "--metrics-only", "--out", str(tmp_path / "p")], check=True,
                   stdout=subprocess.DEVNULL)
    theirs = json.loads((tmp_path / "p" / "metrics.json").read_text())["runs"]
    ours = supertwist.run("paper", progress=False)
    assert len(ours) == len(theirs) == 6
    for r, t in zip(ours, theirs):
        assert (r.joint, r.controller) == (t["joint"], t["controller"])
        assert r.metrics == {k: t[k] for k in r.metrics}, (r.joint, r.label)
        assert not t["diverged"] and r.diverged is None
        assert r.diagnostics == t.get("diagnostics"), (r.joint, r.label)


def test_a_run_owns_its_signals_and_scenario():
    result = supertwist.run("nominal", progress=False)
    run = result["joint 1", "rbf-sta"]
    assert run is result[2]
    s = run.signals
    assert set(s) >= {"t", "reference", "theta", "theta_dot", "phi", "phi_dot", "theta_measured",
                      "theta_dot_measured", "phi_measured", "e", "e_dot", "zeta", "u", "f_hat", "disturbance"}
    assert all(isinstance(v, np.ndarray) and v.shape == (20_000,) for v in s.values())
    assert s["t"][1] == pytest.approx(1e-3)
    # The metrics are those of the signals: ISE is the sum of e² Ts of the true error.
    e_true = s["reference"] - s["theta"]
    assert run.metrics["ise"] == pytest.approx(float(np.sum(e_true ** 2) * 1e-3), rel=1e-12)
    assert run.network is not None and "w1" in run.network
    assert set(run.diagnostics) >= {"width_projections", "min_width", "dead_fraction"}
    assert tomllib.loads(result.scenario)["name"] == "nominal"
    assert "RBF-STA" in result.table()


def test_a_dict_with_a_files_keys_runs_as_the_file(repo):
    as_dict = tomllib.loads((repo / "scenarios" / "nominal.toml").read_text())
    by_dict = supertwist.run(as_dict, trajectories=False, progress=False)
    by_name = supertwist.run("nominal", trajectories=False, progress=False)
    assert by_dict.metrics() == by_name.metrics()
    by_path = supertwist.run(repo / "scenarios" / "nominal.toml", trajectories=False, progress=False)
    assert by_path.metrics() == by_name.metrics()


def test_precision_both_gives_the_command_lines_f32_twins(cli, tmp_path):
    subprocess.run([cli, "run", "nominal", "--precision", "both", "--metrics-only", "--out",
                    str(tmp_path / "p")], check=True, stdout=subprocess.DEVNULL)
    theirs = json.loads((tmp_path / "p" / "metrics.json").read_text())["runs"]
    ours = supertwist.run("nominal", trajectories=False, precision="both", progress=False)
    assert len(ours) == len(theirs) == 12
    assert sum(r.label.endswith(" (f32)") for r in ours) == 6
    for r, t in zip(ours, theirs):
        assert r.label == t["label"]
        assert r.metrics == {k: t[k] for k in r.metrics}, (r.joint, r.label)
    with pytest.raises(ValueError, match="precision"):
        supertwist.run("nominal", precision="f16")


def test_set_overrides_by_key_path_as_the_command_line():
    base = supertwist.run("nominal", trajectories=False, progress=False)
    changed = supertwist.run("nominal", {"joints[0].controllers[0].lambda2": 90.0}, trajectories=False, progress=False)
    assert changed[0].metrics != base[0].metrics
    assert changed[3].metrics == base[3].metrics


@pytest.mark.parametrize(
    "scenario, set, path",
    [
        ("paper", {"ts": -1.0}, "ts"),
        ("paper", {"joints[0].controllers[2].lambda2": float("nan")}, "joints[0].controllers[2].lambda2"),
        ("no-such-scenario", None, "no-such-scenario"),
        ({"name": "x", "duration": 1.0, "ts": 1e-3, "reference": {"kind": "step", "amplitude_deg": 1.0},
          "joints": [{"plant": {"kind": "flexible-joint", "motor_inertia": 0.0}, "controllers": []}]}, None, "joints[0]"),
        ("paper-coupled", {"plant.a3": 0.07}, "plant.a3"),
    ],
)
def test_bad_input_raises_the_command_lines_one_line(scenario, set, path):
    with pytest.raises(supertwist.ScenarioError) as info:
        supertwist.run(scenario, set, progress=False)
    assert isinstance(info.value, ValueError)
    message = str(info.value)
    assert path in message and "\n" not in message, message


def test_a_diverged_run_is_reported_as_diverged_never_as_nan():
    variation = {f"joints[{j}].variation.{p}": -0.2
                 for j in (0, 1) for p in ("motor_inertia", "motor_damping", "link_inertia", "link_damping", "stiffness")}
    result = supertwist.run("paper", variation, trajectories=False, progress=False)
    sta2 = result[2, "sta"]
    assert sta2.diverged is not None and 0 < sta2.diverged < 20
    assert sta2.metrics is None
    for r in result:
        assert r.metrics is None or all(math.isfinite(v) for v in r.metrics.values())


def test_a_study_is_the_same_whatever_the_threads():
    one = supertwist.study("paper-robustness", {"duration": 1.0}, runs=8, threads=1, progress=False)
    two = supertwist.study("paper-robustness", {"duration": 1.0}, runs=8, threads=2, progress=False)
    assert len(one) == 8 * 6
    for k in one.rows["metrics"]:
        assert np.array_equal(one.rows["metrics"][k].filled(-1), two.rows["metrics"][k].filled(-1))
    assert one.rows["variation"].shape == (48, 5)
    assert np.all(np.abs(one.rows["variation"]) <= 0.2)
    ise = one.rows["metrics"]["ise"]
    assert isinstance(ise, np.ma.MaskedArray) and not np.any(np.isnan(ise.compressed()))
    # summary.json: a group per joint and controller, each counting this study's runs.
    groups = one.summary["groups"]
    assert len(groups) == 6 and all(g["runs"] == 8 for g in groups)
    assert {g["controller"] for g in groups} == {"sta", "rbf-smc", "rbf-sta"}


def test_ctrl_c_stops_a_study_cleanly():
    code = "import supertwist; supertwist.study('paper-robustness', runs=1_000_000, threads=1, progress=False)"
    p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0
    assert "KeyboardInterrupt" in err, err
    assert time.monotonic() - t0 < 30


def test_verify_quick_passes():
    checks = supertwist.verify(quick=True)
    assert checks and all(c["status"] != "fail" for c in checks), [c for c in checks if c["status"] == "fail"]


def test_plots_draw_the_tracking():
    matplotlib = pytest.importorskip("matplotlib")  # python-control brings it
    matplotlib.use("Agg")
    result = supertwist.run("nominal", progress=False)
    ax = result["joint 1", "sta"].plot()
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["reference", "motor angle θ", "link angle φ"]
    assert np.allclose(ax.get_lines()[1].get_ydata(), np.degrees(result[0].signals["theta"]))
    fig = result.plot()
    assert len(fig.axes) == 6
    no_trajectory = supertwist.run("nominal", trajectories=False, progress=False)
    with pytest.raises(ValueError):
        no_trajectory[0].plot()


def test_a_run_writes_the_command_lines_folder_and_never_a_foreign_one(cli, tmp_path):
    supertwist.run("nominal", trajectories=False, progress=False, out=tmp_path / "mine")
    subprocess.run([cli, "paper", "--scenario", "nominal", "--metrics-only", "--out", str(tmp_path / "theirs")],
                   check=True, stdout=subprocess.DEVNULL)
    mine = json.loads((tmp_path / "mine" / "metrics.json").read_text())
    theirs = json.loads((tmp_path / "theirs" / "metrics.json").read_text())
    assert mine["runs"] == theirs["runs"]
    full = supertwist.run("nominal", progress=False, out=tmp_path / "full")
    assert (tmp_path / "full" / "report.html").is_file() and (tmp_path / "full" / "joint1_sta.csv").is_file()
    written = json.loads((tmp_path / "full" / "metrics.json").read_text())["runs"][0]
    assert full[0].metrics == {k: written[k] for k in full[0].metrics}
    foreign = tmp_path / "notes"
    foreign.mkdir()
    (foreign / "mine.txt").write_text("mine")
    with pytest.raises(Exception) as info:
        supertwist.run("nominal", trajectories=False, progress=False, out=foreign, force=True)
    assert "notes" in str(info.value)
    assert (foreign / "mine.txt").read_text() == "mine" and sorted(p.name for p in foreign.iterdir()) == ["mine.txt"]


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.3, 1.0])
def test_ctrl_c_at_any_moment_of_a_tune_raises_and_never_hangs(delay):
    # Ctrl-C from the tune's first moment on: KeyboardInterrupt within seconds, the interpreter
    # alive to print it, never a hang or a panic.
    code = ("import sys, supertwist; print('ready', flush=True); "
            "supertwist.tune('paper-fair', {'duration': 2.0}, budget=400, threads=1, progress=False)")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0
    assert "KeyboardInterrupt" in err, err
    assert "panicked" not in err, err
    assert time.monotonic() - t0 < 30


def test_none_in_set_takes_a_key_out_as_an_empty_set_does():
    step = supertwist.run("nominal", {"reference.kind": "step", "reference.frequency_hz": None, "duration": 0.5},
                          trajectories=False, progress=False)
    assert 'kind = "step"' in step.scenario and "frequency_hz" not in step.scenario.split("[reference]")[1].split("[")[0]
    with pytest.raises(supertwist.ScenarioError, match="has no such key to remove"):
        supertwist.run("nominal", {"reference.frequncy_hz": None}, progress=False)

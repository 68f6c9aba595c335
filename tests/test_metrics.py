"""Metrics on a synthetic result whose values are known in closed form."""

import numpy as np
import pytest

from robotfb.analysis.metrics import compute_metrics
from robotfb.sim.result import SimResult


def synthetic(T=20.0, dt=0.01):
    t = np.arange(0, T + dt / 2, dt)
    m = t.size
    e = np.column_stack([np.exp(-t), np.zeros(m)])
    q = np.column_stack([t, 2 * t])
    qh = q - np.column_stack([0.1 * np.exp(-t), np.zeros(m)])
    dq = np.ones((m, 2))
    dqh = dq + 0.2
    tau = np.column_stack([3 * np.ones(m), -4 * np.ones(m)])
    z = np.zeros((m, 2))
    return SimResult(t=t, q=q, dq=dq, qh=qh, dqh=dqh, x=z, xd=e, e=e, tau=tau, wall_time=2.0)


def test_metrics_closed_form():
    m = compute_metrics(synthetic())
    assert m["max_abs_e"] == pytest.approx(1.0)
    assert m["final_abs_e"] == pytest.approx(np.exp(-20))
    assert m["max_abs_qt"] == pytest.approx(0.1)
    assert m["rms_velocity_error"] == pytest.approx(0.2 * np.sqrt(2))
    assert m["max_abs_tau"] == pytest.approx(4.0)
    assert m["rms_tau"] == pytest.approx(5.0)
    assert m["real_time_factor"] == pytest.approx(10.0)
    # RMS of exp(-t) over [10, 20]: sqrt((e^-20 - e^-40) / 20) (sampled, so approx)
    assert m["rms_abs_e_tail"] == pytest.approx(np.sqrt((np.exp(-20) - np.exp(-40)) / 20), rel=0.02)


def test_empty_result():
    r = synthetic()
    empty = SimResult(
        **{k: getattr(r, k)[:0] for k in ("t", "q", "dq", "qh", "dqh", "x", "xd", "e", "tau")},
        completed=False,
        stop_time=0.0,
        stop_cause="x",
    )
    m = compute_metrics(empty)
    assert m["samples"] == 0 and m["completed"] is False


def test_tail_window_is_half_the_run_at_most_10_s():
    from robotfb.analysis.metrics import tail_window

    assert tail_window(60.0) == 10.0 and tail_window(20.0) == 10.0
    assert tail_window(3.0) == 1.5 and tail_window(0.0) == 0.0
    assert tail_window(3.0, tail=10.0) == 3.0  # never longer than the run
    assert tail_window(30.0, tail=2.0) == 2.0


def test_short_run_tail_is_its_second_half():
    m = compute_metrics(synthetic(T=4.0))
    assert m["tail_window"] == 2.0
    # RMS of exp(-t) over [2, 4]: sqrt((e^-4 - e^-8) / 4) (sampled, so approx)
    assert m["rms_abs_e_tail"] == pytest.approx(np.sqrt((np.exp(-4) - np.exp(-8)) / 4), rel=0.02)
    asked = compute_metrics(synthetic(T=4.0), tail=100.0)
    assert asked["tail_window"] == 4.0  # cut to the run: the RMS over every sample
    e = np.exp(-synthetic(T=4.0).t)
    assert asked["rms_abs_e_tail"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)


def test_metrics_table_names_the_window():
    from rich.console import Console

    from robotfb.report import metrics_table

    con = Console(width=120, record=True)
    con.print(metrics_table(compute_metrics(synthetic(T=4.0))))
    assert "RMS |e|, last 2 s" in con.export_text()


def test_settings_state_the_windows():
    from robotfb.config import parse_config
    from robotfb.sim.build import build

    st = build(parse_config({"simulation": {"duration": 3.0}})).settings()["metrics"]
    assert st["tail window [s]"] == 1.5 and st["transient [s]"] == 10.0
    assert st["tail window rule"] == "the last 50% of the run, at most 10 s"


def test_pose_metrics_split_position_m_and_orientation_rad():
    from robotfb import simulate
    from robotfb.analysis.metrics import pose_metrics

    res = simulate(
        {
            "robot": {"name": "urdf", "path": "tests/data/iiwa7_nomesh.urdf"},
            "simulation": {"duration": 0.3},
        }
    )
    m = res.metrics()
    pos = np.linalg.norm(res.xd[:, :3] - res.x[:, :3], axis=1)  # position error from x, xd
    assert m["max_abs_e_position"] == pytest.approx(pos.max(), rel=1e-12)
    assert m["final_abs_e_position"] == pytest.approx(pos[-1], rel=1e-12)
    rot = np.linalg.norm(res.e[:, 3:], axis=1)
    assert m["max_abs_e_orientation"] == pytest.approx(rot.max(), rel=1e-12)
    # the mixed norm is the root of the two parts' squares
    assert m["final_abs_e"] == pytest.approx(np.hypot(pos[-1], rot[-1]), rel=1e-9)
    planar = simulate({"simulation": {"duration": 0.2}})
    assert pose_metrics(planar) == {} and "max_abs_e_position" not in planar.metrics()

"""ISO 9283 path characteristics on constructed runs whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow import Path
from pathfollow.sim.iso9283 import iso9283, stations

RADIUS = 1.0


def circle() -> Path:
    t = np.linspace(0.0, 2.0 * np.pi, 17)
    pts = np.c_[RADIUS * np.cos(t), RADIUS * np.sin(t)]
    pts[-1] = pts[0]
    return Path.from_waypoints(pts, closed=True)


def laps(path: Path, offsets: list[float], speeds: list[float], v_c: float = 0.1):
    """Rows of laps of the path, lap i at normal offset offsets[i] [m] (outwards) and speed
    speeds[i] × v_c; returns (t, η1, y, speed)."""
    length = path.length
    eta, y, speed, t = [], [], [], []
    clock = 0.0
    for offset, factor in zip(offsets, speeds, strict=True):
        s = np.arange(0.0, length, 0.002)
        lam = s  # λ is arc length to well below a millimetre on this spline
        p = path.point(lam)
        normal = p / np.linalg.norm(p, axis=1)[:, None]
        eta.append(s + len(eta) * length)
        y.append(p + offset * normal)
        v = np.full(len(s), factor * v_c)
        speed.append(v)
        t.append(clock + s / (factor * v_c))
        clock = t[-1][-1] + 0.002 / (factor * v_c)
    return np.concatenate(t), np.concatenate(eta), np.vstack(y), np.concatenate(speed)


def test_on_the_path_at_the_commanded_speed_everything_is_zero():
    path = circle()
    t, eta, y, v = laps(path, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    out = iso9283(stations(t, eta, y, v, 0.1, path, 0.0), 0.1)
    assert out["cycles"] == 2  # whole cycles after the first row
    for key in ("AT_p", "RT_p"):
        assert out[key] < 1e-5
    for key in ("AV", "RV", "FV"):
        assert abs(out[key]) < 1e-9


def test_accuracy_is_the_barycentre_s_offset_and_repeatability_the_spread_about_it():
    path = circle()
    t, eta, y, v = laps(path, [0.004, 0.004, 0.004], [1.0, 1.0, 1.0])
    same = iso9283(stations(t, eta, y, v, 0.1, path, 0.0), 0.1)
    assert same["AT_p"] == pytest.approx(0.004, abs=2e-5) and same["RT_p"] < 1e-5
    t, eta, y, v = laps(path, [0.003, -0.003, 0.003, -0.003], [1.0] * 4)
    spread = iso9283(stations(t, eta, y, v, 0.1, path, 0.0), 0.1)
    assert spread["cycles"] == 3
    # barycentre 1 mm outside; the points 4 and 2 mm from it: l̄ + 3 S_l
    l = np.array([0.002, 0.004, 0.002])
    assert spread["AT_p"] == pytest.approx(0.001, abs=2e-5)
    assert spread["RT_p"] == pytest.approx(l.mean() + 3.0 * l.std(ddof=1), abs=2e-5)


def test_velocity_accuracy_repeatability_and_fluctuation():
    path = circle()
    t, eta, y, v = laps(path, [0.0] * 3, [1.1, 0.9, 1.0])
    out = iso9283(stations(t, eta, y, v, 0.1, path, 0.0), 0.1)
    means = np.array([1.1, 0.9]) * 0.1
    assert out["AV"] == pytest.approx(100 * (means.mean() - 0.1) / 0.1, abs=1e-6)
    assert out["RV"] == pytest.approx(100 * 3 * means.std(ddof=1) / 0.1, abs=1e-6)
    assert out["FV"] == pytest.approx(0.0, abs=1e-9)  # constant within each cycle


def test_it_does_not_apply_to_fewer_than_two_cycles_an_open_path_or_no_constant_speed():
    path = circle()
    t, eta, y, v = laps(path, [0.0, 0.0], [1.0, 1.0])
    assert (
        iso9283(stations(t, eta, y, v, 0.1, path, 0.0), 0.1) is None
    )  # one whole cycle after the start
    t, eta, y, v = laps(path, [0.0] * 3, [1.0] * 3)
    assert iso9283(stations(t, eta, y, v, None, path, 0.0), 0.1) is None
    assert iso9283(stations(t, eta, y, v, 0.1, path, t[-1] * 0.5), 0.1) is None  # settles too late
    open_path = Path.from_waypoints(
        [[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]], frame="rotation-minimizing"
    )
    assert iso9283(stations(t, eta, y, v, 0.1, open_path, 0.0), 0.1) is None


def test_a_run_of_more_than_two_laps_reports_it_in_its_summary():
    from pathfollow.run import run_scenario
    from pathfollow.scenarios import load_scenario

    s = run_scenario(load_scenario("experiment-90", ["duration=250.0"])).summary()
    iso = s["iso9283"]
    assert iso["cycles"] == 2
    assert iso["AT_p"] <= s["cross_track_max_ss"] + 1e-6  # the barycentre is no farther off
    assert abs(iso["AV"]) < 0.01 and iso["FV"] < 0.1  # nominal: on speed [%]


def test_the_run_folder_gets_the_iso_figure_only_when_it_applies(tmp_path):
    import subprocess
    import sys
    from pathlib import Path as FilePath

    exe = str(FilePath(sys.executable).parent / "pathfollow")
    for name, duration, expected in (("long", "250.0", True), ("short", "20.0", False)):
        out = tmp_path / name
        proc = subprocess.run(
            [
                exe,
                "simulate",
                "experiment-90",
                "--out",
                str(out),
                "--quiet",
                "--set",
                f"duration={duration}",
            ],
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 0, proc.stderr
        assert (out / "iso9283.png").exists() is expected

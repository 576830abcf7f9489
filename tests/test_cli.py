"""The command line: what a user types, and what happens on bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pathfollow.scenarios import SCHEMA, builtin_names, load_scenario


def cli(*args, cwd=None):
    proc = subprocess.run(
        [sys.executable, "-m", "pathfollow", *args], capture_output=True, text=True, cwd=cwd
    )
    return proc.returncode, proc.stdout, proc.stderr


def test_scenarios_lists_the_builtins():
    code, out, _ = cli("scenarios")
    assert code == 0
    for name in ("example1", "example1-undamped", "experiment-90", "experiment-160"):
        assert name in out


def test_a_reader_that_leaves_early_gets_no_traceback():
    """``pathfollow scenarios | head -1``: the pipe closes after the first line; the command
    stops printing, says nothing on stderr and exits 141 (128 + SIGPIPE)."""
    proc = subprocess.Popen([sys.executable, "-m", "pathfollow", "scenarios"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader leaves; the rest of the listing meets a closed pipe
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141, err
    assert first.startswith(b"example1")
    assert err == b""


def test_simulate_writes_the_run_directory(tmp_path):
    out = tmp_path / "run"
    code, _, err = cli("simulate", "example1", "--out", str(out), "--quiet",
                            "--set", "duration=2.0", "--set", "controller.rho=-5")  # fmt: skip
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    for key in ("scenario", "duration_s", "control_rate_hz", "settle_s", "cross_track_max_ss",
                "cross_track_rms_ss", "speed_ref", "speed_error_rms_ss",
                "base_yaw_total_variation", "joint_limit_violation_max", "sigma_min_beta_min",
                "left_tube", "laps", "wall_s", "controller_step_us_median"):  # fmt: skip
        assert key in summary
    assert summary["duration_s"] == 2.0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "y_1", "y_3", "eta1", "eta2", "xi1_1", "xi1_2", "xi2_2", "v_eta",
                "v_xi_1", "q_4", "dq_1", "base_x", "base_y", "base_theta", "gamma_2", "u_6",
                "sigma_min_beta"):  # fmt: skip
        assert col in header
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert len(rows) == 1 + 201  # 100 Hz for 2 s, both ends
    for fig in ("top_view.png", "view_3d.png", "joints.png", "virtual_outputs.png"):
        assert (out / fig).stat().st_size > 10_000
    # an existing run directory is not overwritten without --force
    code, _, err = cli("simulate", "example1", "--out", str(out), "--quiet")
    assert code == 2 and "already exists" in err and "--force" in err
    assert json.loads((out / "summary.json").read_text())["duration_s"] == 2.0


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--set", "controler.rho=-5"], "'controler': unknown (did you mean 'controller'?)"),
        (["--set", "controller.rhoo=-5"], "controller.rhoo: unknown key (did you mean 'rho'?)"),
        (["--set", "sensing.control_rate=500"], "(control_rate is a top-level key)"),
        (
            ["--set", "controller.transversal_poles=[-1, -2, -3, -4]"],
            "controller.transversal_poles: got [-1, -2, -3, -4]; expected 2 or 3 finite numbers",
        ),
        (
            ["--set", "controller.rho=5"],
            "controller.rho: got 5; the damping of eq. (8) must be <= 0",
        ),
        (["--set", "controller.rho=abc"], "controller.rho: got 'abc'; expected a finite number"),
        (["--set", "duration=-1"], "duration: got -1; expected a positive number"),
        (
            [
                "--set",
                "path.waypoints=[[0.0, 0.0, 0.6], [1.0, nan, 0.6], [2.0, 0.0, 0.6]]",
                "--set",
                "path.closed=false",
            ],
            "path.waypoints[1][1]: got nan",
        ),
        (
            ["--set", "path.waypoints=[[0.0, 0.0, 0.6]]", "--set", "path.closed=false"],
            "path.waypoints: got 1 waypoint(s)",
        ),
        (["--set", "robot.model='husky-ur5'"], "robot.model: got 'husky-ur5'; valid robots are"),
        (
            ["--set", "controller.joint_intervals_deg.wrest=[0.0, 1.0]"],
            "joint_intervals_deg.wrest: no such joint; joints are waist, shoulder, elbow, wrist",
        ),
        (["--set", "controller.W=[1.0, 2.0]"], "controller.W: got 2 numbers; expected 6"),
        (["--set", "path.frame='bishop'"], "path.frame: got 'bishop'; valid frames are"),
        (["--set", "controller.transversal_poles=[1.0, -2.0]"], "transversal_poles: got"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, needle):
    out = tmp_path / "run"
    code, _, err = cli("simulate", "example1", "--out", str(out), "--quiet", *args)
    assert code == 2
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert needle in err, err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no half-written staging directory either


def test_unknown_scenario_lists_the_builtins(tmp_path):
    code, _, err = cli("simulate", "example2", "--out", str(tmp_path / "x"))
    assert code == 2 and "example1" in err and "neither a built-in" in err


def test_scenario_file_with_extends(tmp_path):
    file = tmp_path / "mine.toml"
    file.write_text('extends = "example1"\nname = "mine"\nduration = 1.0\n')
    code, _, err = cli("simulate", str(file), "--out", str(tmp_path / "run"), "--quiet")
    assert code == 0, err
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["scenario"] == "mine"


def test_every_schema_key_is_documented():
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text()
    for table, keys in SCHEMA.items():
        for key in keys:
            assert f"`{key}`" in doc, f"{table}.{key} is not in docs/scenarios.md"


def _documented_defaults() -> dict[tuple[str, str], str]:
    """(table, key) -> the default column of docs/scenarios.md's tables."""
    from pathlib import Path

    out, table = {}, None
    for line in (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text().splitlines():
        if line.startswith("## "):
            heading = line[3:].strip()
            table = (
                "" if heading == "Top level" else heading.strip("`[]") if "[" in heading else None
            )
        elif table is not None and line.startswith("| `"):
            key, default = (cell.strip() for cell in line.strip("|").split("|")[:2])
            out[table, key.strip("`")] = default
    return out


def _read_default(cell: str):
    """The value a docs cell starts with (a number, a list, a quoted string, true/false), or
    None when the cell is prose ("the joint limits", "see below")."""
    import ast

    token = cell.split(" (")[0].strip().strip("`")
    if token in ("true", "false"):
        return token == "true"
    try:
        return ast.literal_eval(token)
    except (ValueError, SyntaxError):
        return None


def test_every_documented_default_is_the_schema_s():
    """docs/scenarios.md against the schema, whose defaults come from the configuration
    dataclasses (ControllerConfig, Base, PlantConfig, SensingConfig)."""
    documented = _documented_defaults()
    checked = 0
    for table, keys in SCHEMA.items():
        for key, (_, default, _) in keys.items():
            if default is None:
                continue
            value = _read_default(documented[table, key])
            assert value is not None, f"{table}.{key}: the docs give {documented[table, key]!r}"
            if isinstance(default, list):
                np.testing.assert_allclose(value, default, err_msg=f"{table}.{key}")
            else:
                assert value == default, f"{table}.{key}: docs {value!r}, schema {default!r}"
            checked += 1
    assert checked >= 30  # every numeric, boolean and string default is compared


def test_the_schema_s_defaults_are_the_dataclasses():
    import dataclasses
    import math

    from pathfollow.control import ControllerConfig
    from pathfollow.robot import Base
    from pathfollow.sim.mujoco_plant import PlantConfig
    from pathfollow.sim.sensing import SensingConfig

    assert SCHEMA["controller"]["transversal_poles"][1] == list(ControllerConfig.transversal_poles)
    assert SCHEMA["robot"]["wheelbase"][1] == Base.wheelbase
    assert math.radians(SCHEMA["robot"]["steering_limit_deg"][1]) == Base.steering_limit
    assert SCHEMA["plant"]["timestep"][1] == PlantConfig.timestep
    for f in dataclasses.fields(SensingConfig):
        assert SCHEMA["sensing"][f.name][1] == f.default, f.name


def test_builtins_load():
    for name in builtin_names():
        load_scenario(name)


def test_the_example_runs_and_follows_the_path():
    from pathlib import Path

    example = Path(__file__).parents[1] / "examples" / "follow_loop.py"
    proc = subprocess.run([sys.executable, str(example)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.strip().splitlines()[-1]
    cross_mm = float(last.split("|ξ1| = ")[1].split(" mm")[0])
    assert cross_mm < 1.0


def test_progress_is_one_line_per_run_in_a_log_and_nothing_with_quiet(tmp_path):
    args = ("simulate", "example1", "--set", "duration=0.5")
    code, out, err = cli(*args, "--out", str(tmp_path / "a"))  # stderr is a pipe here
    assert code == 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("example1: run done in "), err
    code, out, err = cli(*args, "--out", str(tmp_path / "b"), "--quiet")
    assert code == 0 and err == "" and out.startswith("example1: completed")


def test_compile_loads_or_builds_every_kernel_and_says_so():
    code, out, err = cli("compile")
    assert code == 0, err
    assert out.startswith("pathfollow: kernels compiled and cached in ")
    assert cli("compile", "--quiet")[:2] == (0, "")


def test_a_run_that_stays_put_reports_no_negative_zero_laps(tmp_path):
    out = tmp_path / "run"
    # asked for no speed, the output backs up by micrometres while it closes in on the path
    code, text, err = cli("simulate", "panda-omni", "--out", str(out), "--set", "duration=15.0",
                          "--set", "controller.speed=0.0")  # fmt: skip
    assert code == 0, err
    laps = json.loads((out / "summary.json").read_text())["laps"]
    assert -0.005 < laps < 0.0  # (what the line rounds)
    assert " 0.00 laps;" in text and "-0.00" not in text, text


def test_a_run_on_an_open_path_reports_metres_along_it_not_laps(tmp_path):
    out = tmp_path / "run"
    line = "path.waypoints=[[1.5, 0.0, 0.65], [1.5, 1.0, 0.65], [1.5, 2.0, 0.65]]"
    code, text, err = cli("simulate", "example1", "--out", str(out), "--set", line,
                          "--set", "path.closed=false", "--set", "path.frame='rotation-minimizing'",
                          "--set", "duration=5.0")  # fmt: skip
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    along = summary["eta1_final"] - summary["eta1_initial"]
    assert 0.45 < along < 0.55  # 5 s at 0.1 m/s
    assert f" {along:.2f} m of the path's 2.00 m;" in text and "laps" not in text, text


@pytest.mark.parametrize(
    "args,needle",
    [
        (("simulate", "example1"),
         "pathfollow simulate: error: the following arguments are required: --out"),
        (("frobnicate",), "pathfollow: error: argument command: invalid choice: 'frobnicate'"),
        (("sweep", "example1", "--out", "{tmp}", "--preset", "nosuch"),
         "pathfollow sweep: error: argument --preset: invalid choice: 'nosuch'"),
    ],
    ids=["missing", "command", "choice"],
)  # fmt: skip
def test_a_command_line_the_parser_refuses_is_one_line(tmp_path, args, needle):
    # argparse printed its usage block first
    args = [a.replace("{tmp}", str(tmp_path / "sweep")) for a in args]
    code, out, err = cli(*args)
    assert code == 2 and out == "", (out, err)
    assert len(err.strip().splitlines()) == 1 and err.startswith(needle), err
    assert err.rstrip().endswith("--help` lists the options)"), err

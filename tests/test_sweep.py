"""Sweeps on Ray through the real command: rows for every run (failures too), resume, a lost
worker retried, the figures, and bad input in one line."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pathfollow.campaign.plan import parse_grid
from pathfollow.errors import ScenarioError

PATHFOLLOW = str(Path(sys.executable).parent / "pathfollow")
SHORT = ["--set", "duration=2.0", "--workers", "2", "--quiet"]


def sweep(*args, env=None):
    return subprocess.run([PATHFOLLOW, "sweep", *args], capture_output=True, text=True,
                          timeout=600, env=env)  # fmt: skip


def rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_a_2_by_3_grid_on_2_workers_writes_every_row_and_resumes(tmp_path):
    out = tmp_path / "sweep"
    args = ["example1", "--out", str(out), "--grid", "controller.rho=-1,-10",
            "--grid", "controller.speed=0.05,0.1,0.15", *SHORT]  # fmt: skip
    proc = sweep(*args)
    assert proc.returncode == 0, proc.stderr
    table = rows(out)
    assert sorted((r["controller.rho"], r["controller.speed"]) for r in table) == sorted(
        (rho, v) for rho in ("-1", "-10") for v in ("0.05", "0.1", "0.15"))  # fmt: skip
    assert all(r["exit_class"] == "completed" and r["termination"] == "completed" for r in table)
    assert all(float(r["wall_s"]) > 0 and r["host"] for r in table)
    import pyarrow.parquet as pq

    parquet = pq.read_table(out / "results.parquet")
    assert (
        parquet.num_rows == 6 and str(parquet.schema.field("cross_track_max_ss").type) == "double"
    )
    assert (out / "sweep_heatmap.png").stat().st_size > 10_000
    assert "6 runs (0 kept from before, 6 run now" in proc.stdout
    again = sweep(*args)  # the same command again: nothing to run
    assert again.returncode == 0 and "6 kept from before, 0 run now" in again.stdout
    with open(out / "results.csv", newline="") as f:  # two rows lost: exactly those run
        lines = f.readlines()
    (out / "results.csv").write_text("".join(lines[:-2]))
    third = sweep(*args)
    assert "4 kept from before, 2 run now" in third.stdout
    assert len(rows(out)) == 6


def test_failing_runs_are_rows_and_a_lost_worker_is_retried(tmp_path):
    out = tmp_path / "sweep"
    fault = tmp_path / "fault"
    env = {**os.environ, "PATHFOLLOW_SWEEP_FAULT_ONCE": str(fault)}
    proc = sweep("example1", "--out", str(out), "--grid",
                 "initial.dq=[0.0, 0.0, 0.0, 0.0],[1e12, 0.0, 0.0, 0.0]",
                 "--grid", "robot.base=diff-drive,omni", *SHORT, env=env)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert fault.exists()  # one worker died mid-run ...
    table = rows(out)
    assert len(table) == 4  # ... and its run was retried: every run is a row
    classes = {(json.loads(r["initial.dq"])[0], r["robot.base"]): r["exit_class"] for r in table}
    assert classes[(1e12, "diff-drive")] == "stopped early"
    assert classes[(0.0, "diff-drive")] == "completed"
    # W has 6 entries for a diff-drive base; an omni base needs 7: an error row, not the end
    omni = [r for r in table if r["robot.base"] == "omni"]
    assert all(r["exit_class"] == "error" and "controller.W" in r["reason"] for r in omni)


def test_the_attraction_preset_maps_which_starts_converge(tmp_path):
    out = tmp_path / "roa"
    proc = sweep("example1", "--out", str(out), "--preset", "attraction", "--samples", "4",
                 "--set", "duration=8.0", "--workers", "2", "--quiet")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = rows(out)
    assert len(table) == 4 and all(r["converged"] in ("True", "False") for r in table)
    assert all(r["reason"] for r in table)
    assert (out / "attraction.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--grid", "controller.rho"], "--grid: got 'controller.rho'; expected KEY=V1,V2"),
        (["--grid", "controller.rhoo=-1,-2"], "controller.rhoo: unknown key (did you mean 'rho'?)"),
        (["--grid", "controller.rho=1,-2"], "controller.rho: got 1; the damping of eq. (8)"),
        # (the bad one of the values named, not the first: it said "got '0.1'", all as words)
        (["--grid", "controller.speed=0.1,abc"], "controller.speed: got 'abc'; expected a speed"),
        (["--random", "controller.rho=-1:-5"], "--random controller.rho: got '-1:-5'; expected "
         "finite LO < HI"),
        (["--random", "controller.rho=a:b"], "expected LO:HI, two numbers"),
        (["--grid", "controller.rho=-1", "--color", "nope"], "--color: got 'nope'; valid are"),
        (["--grid", "controller.rho=-1", "--workers", "0"], "--workers: got 0"),
        (["--grid", "controller.rho=-1", "--seed", "-1"], "--seed: got -1; expected a whole "
         "number >= 0"),  # (was numpy's ValueError, a traceback)
        (["--preset", "attraction", "--seed", "-2"], "--seed: got -2; expected a whole number"),
        ([], "sweep: give --grid KEY=V1,V2,... or --random KEY=LO:HI"),
        (["--grid", "controller.rho=-1", "--random", "controller.rho=-2:-1"],
         "a key is swept twice"),
        # (Ray's own init retried these for minutes: nohost:1 ran ten, a warning every 30 s)
        (["--grid", "controller.rho=-1", "--address", "127.0.0.1:1"],
         "--address: nothing answers at '127.0.0.1:1' within 5 s (Connection refused)"),
        (["--grid", "controller.rho=-1", "--address", "nohost.invalid:6379"],
         "--address: nothing answers at 'nohost.invalid:6379'"),
        (["--grid", "controller.rho=-1", "--address", "nohost"],
         "--address: got 'nohost'; expected HOST:PORT"),
    ],
)  # fmt: skip
def test_bad_sweep_input_is_one_line_exit_2(tmp_path, args, needle):
    proc = sweep("example1", "--out", str(tmp_path / "s"), *args, "--quiet")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr, proc.stderr
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("sig,code,word", [(signal.SIGTERM, 143, "terminated"),
                                           (signal.SIGINT, 130, "interrupted")],
                         ids=["SIGTERM", "SIGINT"])  # fmt: skip
def test_a_sweep_stopped_from_outside_keeps_its_rows_and_resumes(tmp_path, sig, code, word):
    """A sweep stopped by SIGTERM or Ctrl-C once two runs are in: those rows stay in
    results.csv and results.parquet, the command line says so in one line, and the same
    command runs the rest. Before, Ray's core had put its own handler over the command
    line's: SIGTERM printed a native stack dump and killed the process (no parquet)."""
    out = tmp_path / "sweep"
    args = [PATHFOLLOW, "sweep", "example1", "--out", str(out),
            "--grid", "controller.speed=0.05,0.06,0.07,0.08,0.09,0.1",
            "--grid", "controller.rho=-5,-10", "--set", "duration=30.0", "--workers", "2",
            "--quiet"]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and len(results.read_text().splitlines()) >= 3:
            break  # the header and two rows
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pathfollow: {word}; wrote {out}/: "), err
    kept = len(rows(out))
    assert 2 <= kept < 12 and f"{kept} of the 12 runs in results.csv" in lines[0], (kept, err)
    import pyarrow.parquet as pq

    assert pq.read_table(out / "results.parquet").num_rows == kept
    if sig == signal.SIGTERM:
        again = subprocess.run(args, capture_output=True, text=True, timeout=600)
        assert again.returncode == 0, again.stderr
        assert f"12 runs ({kept} kept from before, {12 - kept} run now" in again.stdout
        assert len(rows(out)) == 12


def test_grid_values_are_toml_each_and_bare_words_strings():
    """Each --grid value is read on its own: a number stays a number beside a word, a list
    keeps its commas, a quoted string its comma."""
    assert parse_grid("controller.speed=0.1,abc") == ("controller.speed", [0.1, "abc"])
    assert parse_grid("robot.base=omni,fixed") == ("robot.base", ["omni", "fixed"])
    assert parse_grid("k=[-2.0, -3.0],omni") == ("k", [[-2.0, -3.0], "omni"])
    assert parse_grid('k="a,b",c') == ("k", ["a,b", "c"])
    assert parse_grid("k=-1,-5,-10") == ("k", [-1, -5, -10])
    with pytest.raises(ScenarioError, match="expected one or more values"):
        parse_grid("k=x,")


def test_an_address_that_accepts_but_is_not_a_ray_head_is_refused(tmp_path):
    """A listener that accepts connections and says nothing (a port of another service):
    Ray's init waited on it for as long as it was left (5 minutes, then killed)."""
    import socket

    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(8)  # the kernel accepts; nothing reads or writes
        port = listener.getsockname()[1]
        proc = sweep("example1", "--out", str(tmp_path / "s"), "--grid", "controller.rho=-1",
                     "--address", f"127.0.0.1:{port}", "--quiet")  # fmt: skip
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    refused = f"pathfollow: error: --address: '127.0.0.1:{port}' accepts a connection but "
    assert proc.stderr.startswith(refused + "does not answer as a Ray head's GCS"), proc.stderr
    assert not (tmp_path / "s").exists()


def test_a_sweep_joins_a_running_cluster_at_its_address(tmp_path):
    """``--address HOST:PORT``: the rows run on the cluster that `ray start --head` began."""
    import socket

    with socket.socket() as probe:  # a free port for the head's GCS
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    ray = str(Path(sys.executable).parent / "ray")
    started = subprocess.run([ray, "start", "--head", f"--port={port}", "--num-cpus=1",
                              "--include-dashboard=false", "--disable-usage-stats"],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
    try:
        assert started.returncode == 0, started.stderr
        proc = sweep("example1", "--out", str(tmp_path / "s"), "--grid", "duration=1.0,2.0",
                     "--address", f"127.0.0.1:{port}", "--quiet")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert sorted(r["simulated_s"] for r in rows(tmp_path / "s")) == ["1.0", "2.0"]
    finally:
        subprocess.run([ray, "stop"], capture_output=True, timeout=120)


def test_without_ray_the_sweep_says_so(tmp_path):
    code = ("import sys; sys.modules['ray'] = None; from pathfollow.cli import main; "
            "sys.exit(main(sys.argv[1:]))")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, "sweep", "example1", "--out",
                           str(tmp_path / "s"), "--grid", "controller.rho=-1"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("pathfollow: error: sweep: runs on Ray, the optional extra: "
                                   "pip install 'pathfollow[sweep]'")  # fmt: skip

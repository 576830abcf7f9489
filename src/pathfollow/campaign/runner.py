"""Sweeps on Ray: every run a task, every result a row, the rows on disk as they come.

Ray starts locally with ``workers`` processes, or joins a running cluster at ``address``.
A run that diverges or raises is a row (its termination and reason), never the end of the
sweep; a worker lost mid-run is retried once (Ray's ``max_retries``), then recorded as
lost. Rows are appended to DIR/results.csv as they finish, so that running the same command
again resumes: finished rows are kept, only the others run. DIR/results.parquet is written
from them at the end; per-run folders only with ``keep_runs``.
"""

from __future__ import annotations

import csv
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

from .. import native_stderr
from ..errors import PathfollowError, ScenarioError
from ..rundir import signals_held
from .plan import RunSpec

#: a run converged when it completed and, after settling, PF1 and PF2 hold to these
CONVERGED_CROSS_TRACK = 0.015  # [m]
CONVERGED_SPEED_ERROR = 0.01  # [m/s]
SUMMARY_FIELDS = (
    "scenario", "termination", "duration_s", "simulated_s", "control_rate_hz", "settle_s",
    "speed_ref", "path_length", "cross_track_max_ss", "cross_track_rms_ss",
    "cross_track_max_ss_measured", "estimate_error_max_ss", "speed_error_rms_ss",
    "speed_error_rms_ss_measured", "base_yaw_total_variation", "joint_limit_violation_max",
    "sigma_min_beta_min", "left_tube", "laps", "eta1_initial", "eta1_final",
    "controller_step_us_median", "input_saturation_fraction",
)  # fmt: skip
ISO_FIELDS = ("cycles", "AT_p", "RT_p", "AV", "RV", "FV")
RUN_FIELDS = ("exit_class", "converged", "reason", "start_cross_track", "wall_s", "host",
              "worker", "started", "ended")  # fmt: skip
#: test hook: when set to a path that does not exist yet, the first run creates it and its
#: worker process dies (a lost worker), which Ray must retry
FAULT_ENV = "PATHFOLLOW_SWEEP_FAULT_ONCE"


class SweepUnavailableError(PathfollowError):
    """``pathfollow sweep`` without the optional extra (Ray)."""


def require_ray() -> None:
    try:
        import ray  # noqa: F401
    except ImportError:
        raise SweepUnavailableError(
            "sweep: runs on Ray, the optional extra: pip install 'pathfollow[sweep]'"
        ) from None


def columns(keys: list[str]) -> list[str]:
    """The columns of results.csv for a sweep of ``keys``."""
    return ["id", *keys, *RUN_FIELDS, *SUMMARY_FIELDS, *(f"iso9283_{f}" for f in ISO_FIELDS),
            "diagnosis"]  # fmt: skip


def run_one(source: str, sets: list[str], spec: RunSpec, keep: str | None) -> dict[str, Any]:
    """One run of the sweep as a row; whatever goes wrong is in the row, not raised."""
    fault = os.environ.get(FAULT_ENV)
    if fault and not os.path.exists(fault):
        FilePath(fault).write_text(spec.id)
        os._exit(17)  # the worker process dies mid-run
    from ..run import run_scenario, write_result
    from ..scenarios import load_scenario

    start, started = time.perf_counter(), time.time()
    host = socket.gethostname()
    row: dict[str, Any] = {"id": spec.id, **spec.values, "host": host,
                           "worker": f"{host}:{os.getpid()}", "started": started}  # fmt: skip
    try:
        scenario = load_scenario(source, [*sets, *spec.overrides()])
        result = run_scenario(scenario)
        s = result.summary()
        for key in SUMMARY_FIELDS:
            row[key] = s[key]
        for key in ISO_FIELDS:
            row[f"iso9283_{key}"] = s["iso9283"][key] if s["iso9283"] else None
        row["diagnosis"] = " | ".join(s["diagnosis"])
        xi = result.block("xi1")
        row["start_cross_track"] = float((xi[0] ** 2).sum() ** 0.5) if len(xi) else None
        done = s["termination"] == "completed"
        settled = (done and s["cross_track_max_ss"] is not None
                   and s["cross_track_max_ss"] <= CONVERGED_CROSS_TRACK
                   and s["speed_error_rms_ss"] <= CONVERGED_SPEED_ERROR)  # fmt: skip
        row["exit_class"] = "completed" if done else "stopped early"
        row["converged"] = bool(settled)
        row["reason"] = "converged" if settled else (s["diagnosis"] or ["did not settle"])[0]
        if keep:
            folder = FilePath(keep) / spec.id
            folder.mkdir(parents=True, exist_ok=True)
            write_result(result, scenario, folder, figures=False)
    except Exception as exc:  # a bad combination, a bug: a row that says so
        row.update(exit_class="error", converged=False, termination="error",
                   reason=f"{type(exc).__name__}: {exc}")  # fmt: skip
    row["wall_s"] = time.perf_counter() - start
    row["ended"] = time.time()
    return row


@dataclass
class SweepOutcome:
    total: int
    ran: int
    failed: int
    resumed: int
    wall_s: float
    rows: list[dict[str, Any]]
    ray_start_s: float = 0.0  # of wall_s, starting (or joining) Ray


def run_sweep(
    source: str,
    sets: list[str],
    specs: list[RunSpec],
    out: FilePath,
    workers: int,
    address: str | None = None,
    keep_runs: bool = False,
    progress: Callable[[int, int, int], None] | None = None,
) -> SweepOutcome:
    """Run every spec not in ``out``/results.csv yet; returns all rows (old and new)."""
    import ray

    keys = list(specs[0].values) if specs else []
    results = out / "results.csv"
    header = columns(keys)
    done = _finished(results, header)
    todo = [s for s in specs if s.id not in done]
    if todo and address:  # (before anything is written: a bad address leaves nothing)
        _check_reachable(address)
    out.mkdir(parents=True, exist_ok=True)
    new_file = not results.exists()
    start = time.perf_counter()
    failed = 0
    rows = list(done.values())
    ray_start = 0.0
    if todo:
        handlers = _signal_handlers()
        _start_ray(ray, workers, address)
        _restore(handlers)  # (Ray's core puts its own over them: a stack dump, then death)
        ray_start = time.perf_counter() - start
        remote = ray.remote(num_cpus=1, max_retries=1)(run_one)
        keep = str(out / "runs") if keep_runs else None
        try:
            with open(results, "a", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=header, extrasaction="ignore")
                if new_file:
                    writer.writeheader()
                pending = {remote.remote(source, sets, spec, keep): spec for spec in todo}
                while pending:
                    ready, _ = ray.wait(list(pending), num_returns=1)
                    for ref in ready:
                        spec = pending.pop(ref)
                        try:
                            row = ray.get(ref)
                        except Exception as exc:  # the worker was lost twice
                            row = {"id": spec.id, **spec.values, "exit_class": "error",
                                   "converged": False, "termination": "error",
                                   "reason": f"worker lost: {type(exc).__name__}"}  # fmt: skip
                        failed += row["exit_class"] != "completed"
                        with signals_held():  # a row whole, or none
                            writer.writerow(row)
                            f.flush()
                        rows.append(row)
                        if progress is not None:
                            progress(len(rows) - len(done), failed, len(pending))
        except BaseException as stop:  # Ctrl-C, SIGTERM (or what Ray made of one it caught in
            # its native wait, which the command line then raises as the signal): the rows so
            # far kept, the sweep resumable
            with signals_held():
                with native_stderr.captured([]):  # (Ray's core on the tasks it drops: noise)
                    ray.shutdown()
                _write_parquet(rows, header, out / "results.parquet")
            stop.written = out  # type: ignore[attr-defined]
            stop.kept = (  # type: ignore[attr-defined]
                f"{len(rows)} of the {len(specs)} runs in results.csv and results.parquet, "
                "no figures; the same command runs the rest"
            )
            raise
        ray.shutdown()
    _write_parquet(rows, header, out / "results.parquet")
    return SweepOutcome(len(specs), len(todo), failed, len(done), time.perf_counter() - start,
                        rows, ray_start)  # fmt: skip


def _signal_handlers() -> dict[int, Any]:
    """Python's handlers of SIGINT and SIGTERM (none off the main thread, which cannot set
    them)."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    return {sig: h for sig, h in handlers.items() if h is not None}


def _restore(handlers: dict[int, Any]) -> None:
    for sig, handler in handlers.items():
        signal.signal(sig, handler)


def _start_ray(ray: Any, workers: int, address: str | None) -> None:
    import logging

    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.ERROR,
                              "include_dashboard": False}  # fmt: skip
    printed: list[str] = []
    try:
        if address:  # Ray's core prints its retries to fd 2: kept for a cluster that answers
            with native_stderr.captured(printed):
                ray.init(address=address, **kwargs)
            sys.stderr.write("".join(line + "\n" for line in printed))
        else:  # a cluster of this machine alone: on the loopback interface only
            ray.init(num_cpus=workers, _node_ip_address="127.0.0.1", **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise ScenarioError(
            f"--address: cannot join the Ray cluster at {address!r} ({exc})"
        ) from None
    sys.stderr.flush()


#: how long a cluster's head may take to accept a connection before --address is refused [s]
REACH_TIMEOUT_S = 5.0


def _check_reachable(address: str) -> None:
    """Refuse an ``--address`` HOST:PORT that nothing answers at (a ScenarioError): Ray's own
    ``init`` retries such an address for many minutes (nohost:1 ran ten, printing a warning
    every 30 s). ``auto`` and ``ray://`` (Ray Client) addresses are Ray's to find."""
    if address == "auto" or address.startswith("ray://"):
        return
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ScenarioError(f"--address: got {address!r}; expected HOST:PORT (the head node's "
                            "GCS port, 6379 by default) or auto")  # fmt: skip
    try:
        connection = socket.create_connection((host, int(port)), timeout=REACH_TIMEOUT_S)
    except OSError as exc:
        raise ScenarioError(
            f"--address: nothing answers at {address!r} within {REACH_TIMEOUT_S:g} s "
            f"({exc.strerror or exc}); is `ray start --head` running there?"
        ) from None
    with connection:
        if os.environ.get("RAY_USE_TLS", "0").lower() in ("0", "", "false"):
            _check_speaks_grpc(connection, address)


#: an HTTP/2 client's connection preface and an empty SETTINGS frame (RFC 9113, 3.4 and 6.5)
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def _check_speaks_grpc(connection: socket.socket, address: str) -> None:
    """Refuse an address that accepts a connection but is not a Ray head's GCS, a gRPC server
    (plain HTTP/2, which opens with a SETTINGS frame of its own): Ray's ``init`` waited on a
    listener that said nothing for as long as it was left (5 minutes, then killed)."""
    try:
        connection.sendall(_HTTP2_PREFACE)
        reply = connection.recv(9)  # a frame's header: length (3), type (1), flags, stream
    except OSError:
        reply = b""
    if len(reply) < 4 or reply[3] != 4:
        raise ScenarioError(
            f"--address: {address!r} accepts a connection but does not answer as a Ray head's "
            f"GCS (a gRPC server) within {REACH_TIMEOUT_S:g} s; is it the head's GCS port "
            "(6379 by default, `ray start --head` prints it)?"
        )


def _finished(results: FilePath, header: list[str]) -> dict[str, dict[str, Any]]:
    """The rows already in results.csv, by id; a file of another sweep is refused."""
    if not results.exists():
        return {}
    with open(results, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != header:
            raise ScenarioError(
                f"--out: {str(results.parent)!r} holds a sweep of other keys "
                f"({', '.join(reader.fieldnames or [])}); choose another folder"
            )
        return {row["id"]: _typed(row) for row in reader}


def _typed(row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, text in row.items():
        if text in ("True", "False"):
            out[key] = text == "True"
        elif text == "":
            out[key] = None
        else:
            try:
                out[key] = float(text)
            except ValueError:
                out[key] = text
    return out


def _write_parquet(rows: list[dict[str, Any]], header: list[str], file: FilePath) -> None:
    """results.parquet: one typed column per field (numbers as float64, lists as text)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {}
    for key in header:
        values = [_cell(row.get(key)) for row in rows]
        numeric = all(v is None or (isinstance(v, int | float) and not isinstance(v, bool))
                      for v in values)  # fmt: skip
        boolean = all(v is None or isinstance(v, bool) for v in values)
        if boolean and any(v is not None for v in values):
            data[key] = pa.array(values, type=pa.bool_())
        elif numeric:
            data[key] = pa.array([None if v is None else float(v) for v in values], pa.float64())
        else:
            data[key] = pa.array([None if v is None else str(v) for v in values], pa.string())
    pq.write_table(pa.table(data), file)


def _cell(value: Any) -> Any:
    if isinstance(value, str) and value.startswith("["):
        return value
    if isinstance(value, list):
        return str(value)
    return value

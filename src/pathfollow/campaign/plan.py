"""What a sweep runs: the grid (× random samples) of scenario keys, or the random starts of
a region-of-attraction preset, each a :class:`RunSpec` with a stable id.

``--grid KEY=V1,V2,...`` takes TOML values (``--grid controller.rho=-1,-5,-10``, lists as
``--grid "controller.transversal_poles=[-2.0, -3.0],[-4.0, -5.0]"``, bare words as strings:
``--grid robot.base=omni,fixed``); ``--random KEY=LO:HI`` draws uniformly in [LO, HI].
Every combination is validated as ``--set`` would be before anything runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..scenarios import load_scenario

PRESETS = ("attraction",)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: the keys it sets, by their scenario names."""

    id: str
    values: dict[str, Any]

    def overrides(self) -> list[str]:
        """The ``--set`` items of this run."""
        return [f"{key}={toml_value(value)}" for key, value in self.values.items()]


def run_id(values: dict[str, Any]) -> str:
    """A stable id of a run: the same keys at the same values, the same id (resume)."""
    text = json.dumps(values, sort_keys=True, default=float)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def toml_value(value: Any) -> str:
    """``value`` as the TOML text ``--set`` reads."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ScenarioError(f"--grid: cannot write {value!r} as a scenario value")


def parse_grid(item: str) -> tuple[str, list[Any]]:
    """``KEY=V1,V2,...`` → (key, values)."""
    key, text = _split(item, "--grid", "KEY=V1,V2,..., e.g. controller.rho=-1,-5,-10")
    try:
        values = tomllib.loads(f"v = [{text}]")["v"]
    except tomllib.TOMLDecodeError:  # bare words among them: each value on its own
        values = [_grid_value(v.strip()) for v in _top_level_items(text)]
    if not values or any(v == "" for v in values):
        raise ScenarioError(f"--grid {key}: got {text!r}; expected one or more values")
    return key, values


def _grid_value(text: str) -> Any:
    """One value of ``--grid``: TOML where it reads as TOML (``0.1``, ``[-2.0, -3.0]``,
    ``true``), else a bare word, a string (``omni``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _top_level_items(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and quotes: ``[1, 2],omni`` is two."""
    items, depth, quote, start = [], 0, "", 0
    for i, c in enumerate(text):
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return items


def parse_random(item: str) -> tuple[str, float, float]:
    """``KEY=LO:HI`` → (key, lo, hi)."""
    key, text = _split(item, "--random", "KEY=LO:HI, e.g. controller.rho=-20:-1")
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise ScenarioError(f"--random {key}: got {text!r}; expected LO:HI, two numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ScenarioError(f"--random {key}: got {text!r}; expected finite LO < HI")
    return key, lo, hi


def _split(item: str, flag: str, form: str) -> tuple[str, str]:
    if "=" not in item:
        raise ScenarioError(f"{flag}: got {item!r}; expected {form}")
    key, text = item.split("=", 1)
    if not key.strip():
        raise ScenarioError(f"{flag}: got {item!r}; expected {form}")
    return key.strip(), text


def _rng(seed: int) -> np.random.Generator:
    """The draws' generator, or a ScenarioError for a seed that is not a whole number >= 0
    (numpy's SeedSequence raised its own ValueError from inside, a traceback on the CLI)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ScenarioError(f"--seed: got {seed!r}; expected a whole number >= 0")
    return np.random.default_rng(seed)


def grid_plan(
    grid: list[tuple[str, list[Any]]],
    random: list[tuple[str, float, float]],
    samples: int,
    seed: int,
) -> list[RunSpec]:
    """Every combination of the grid, each with ``samples`` random draws (one draw, or
    none, without random keys)."""
    keys = [k for k, _ in grid] + [k for k, _, _ in random]
    if len(set(keys)) != len(keys):
        raise ScenarioError(f"--grid/--random: a key is swept twice ({', '.join(keys)})")
    rng = _rng(seed)
    specs = []
    for combo in product(*(values for _, values in grid)):
        for _ in range(samples if random else 1):
            values = dict(zip((k for k, _ in grid), combo, strict=True))
            for key, lo, hi in random:
                values[key] = float(rng.uniform(lo, hi))
            specs.append(RunSpec(run_id(values), values))
    return specs


def attraction_plan(
    source: str, sets: list[str], samples: int, seed: int, max_distance: float
) -> list[RunSpec]:
    """Random starts around the path: the end-effector placed (in the horizontal plane) up
    to ``max_distance`` [m] from a uniformly drawn point of the path in a uniform direction,
    the base at a uniform heading, every joint uniform in the middle half of its preferred
    interval."""
    scenario = load_scenario(source, sets)
    robot = scenario.build_robot()
    path = scenario.build_path()
    controller = scenario.build_controller(robot, path)
    lo, hi = controller.limits.q_min, controller.limits.q_max
    rng = _rng(seed)
    start, end = path.lam_range
    specs = []
    for _ in range(samples):
        point = path.point(rng.uniform(start, end))
        distance, direction = max_distance * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        middle, half = 0.5 * (lo + hi), 0.25 * (hi - lo)
        q = rng.uniform(middle - half, middle + half) / robot.arm.scenario_unit  # ° or m
        values = {
            "initial.ee_xy": [round(float(point[0] + distance * math.cos(direction)), 6),
                              round(float(point[1] + distance * math.sin(direction)), 6)],
            "initial.heading_deg": round(float(rng.uniform(-180.0, 180.0)), 4),
            "initial.q_deg": [round(float(v), 4) for v in q],
        }  # fmt: skip
        specs.append(RunSpec(run_id(values), values))
    return specs


def validate(source: str, sets: list[str], specs: list[RunSpec]) -> None:
    """Every run's scenario loads (keys, values and what they must fit); the first builds."""
    for k, spec in enumerate(specs):
        scenario = load_scenario(source, [*sets, *spec.overrides()])
        if k == 0:
            robot = scenario.build_robot()
            controller = scenario.build_controller(robot, scenario.build_path())
            scenario.initial_state(robot, controller)

"""Campaigns: parameter sweeps and regions of attraction, run on Ray (optional extra)."""

from .plan import RunSpec, attraction_plan, grid_plan, parse_grid, parse_random
from .runner import require_ray, run_one, run_sweep

__all__ = ["RunSpec", "attraction_plan", "grid_plan", "parse_grid", "parse_random",
           "require_ray", "run_one", "run_sweep"]  # fmt: skip

"""The step's records as numba structrefs, for the :class:`~pathfollow.control.step.StepPlan`.

Python keeps its records as named tuples (:class:`~pathfollow.robot.arm.ToolFrame`,
:class:`~pathfollow.control.redundancy.Limits`, :class:`~pathfollow.control.limits.HardLimits`,
the path's, the robot's, the obstacles'); the plan holds each as a structref of the same
fields, the same arrays (the step's writes are the tuple's). numba passes a named tuple of
arrays as its arrays, and counts a reference to each on both sides of every call that reads
or hands it on; a structref is one pointer, one count. The counting cost more than the
arithmetic: a TIAGo step on its path made about 500 atomic counts, half its time (perf), its
QP with limits binding 770, a third of its.

Compiled code reads a structref's fields as it reads the tuple's (``state.gamma_b``), so the
kernels take either; :func:`structref_of` makes the plan's (the controller's state, the
step's own record, has its structref in :mod:`~pathfollow.control.step`).
"""

from __future__ import annotations

from typing import Any

import numba as nb
from numba.experimental import structref

from ..compiled import StructType
from ..path.chart import ChartData
from ..robot.arm import ToolFrame
from ..robot.model import RobotData
from .limits import HardLimits
from .loops import Reference
from .obstacles import ObstacleData, ObstacleWork
from .redundancy import Limits


@structref.register
class ToolType(StructType):
    pass


class ToolRef(structref.StructRefProxy):
    """:class:`~pathfollow.robot.arm.ToolFrame` as a structref."""


structref.define_proxy(ToolRef, ToolType, list(ToolFrame._fields))


@nb.njit(cache=True, error_model="numpy")
def _tool(*fields):
    return ToolRef(*fields)


@structref.register
class LimitsType(StructType):
    pass


class LimitsRef(structref.StructRefProxy):
    """:class:`~pathfollow.control.redundancy.Limits` as a structref."""


structref.define_proxy(LimitsRef, LimitsType, list(Limits._fields))


@nb.njit(cache=True, error_model="numpy")
def _limits(*fields):
    return LimitsRef(*fields)


@structref.register
class HardType(StructType):
    pass


class HardRef(structref.StructRefProxy):
    """:class:`~pathfollow.control.limits.HardLimits` as a structref."""


structref.define_proxy(HardRef, HardType, list(HardLimits._fields))


@nb.njit(cache=True, error_model="numpy")
def _hard(*fields):
    return HardRef(*fields)


@structref.register
class ChartType(StructType):
    pass


class ChartRef(structref.StructRefProxy):
    """:class:`~pathfollow.path.chart.ChartData` as a structref."""


structref.define_proxy(ChartRef, ChartType, list(ChartData._fields))


@nb.njit(cache=True, error_model="numpy")
def _chart(*fields):
    return ChartRef(*fields)


@structref.register
class RobotType(StructType):
    pass


class RobotRef(structref.StructRefProxy):
    """:class:`~pathfollow.robot.model.RobotData` as a structref."""


structref.define_proxy(RobotRef, RobotType, list(RobotData._fields))


@nb.njit(cache=True, error_model="numpy")
def _robot(*fields):
    return RobotRef(*fields)


@structref.register
class ReferenceType(StructType):
    pass


class ReferenceRef(structref.StructRefProxy):
    """:class:`~pathfollow.control.loops.Reference` as a structref."""


structref.define_proxy(ReferenceRef, ReferenceType, list(Reference._fields))


@nb.njit(cache=True, error_model="numpy")
def _reference(*fields):
    return ReferenceRef(*fields)


@structref.register
class ObstaclesType(StructType):
    pass


class ObstaclesRef(structref.StructRefProxy):
    """:class:`~pathfollow.control.obstacles.ObstacleData` as a structref."""


structref.define_proxy(ObstaclesRef, ObstaclesType, list(ObstacleData._fields))


@nb.njit(cache=True, error_model="numpy")
def _obstacles(*fields):
    return ObstaclesRef(*fields)


@structref.register
class ObstacleWorkType(StructType):
    pass


class ObstacleWorkRef(structref.StructRefProxy):
    """:class:`~pathfollow.control.obstacles.ObstacleWork` as a structref."""


structref.define_proxy(ObstacleWorkRef, ObstacleWorkType, list(ObstacleWork._fields))


@nb.njit(cache=True, error_model="numpy")
def _obstacle_work(*fields):
    return ObstacleWorkRef(*fields)


#: each record type's structref constructor
_CONSTRUCTORS: dict[type, Any] = {
    ToolFrame: _tool, Limits: _limits, HardLimits: _hard,
    ChartData: _chart, RobotData: _robot, Reference: _reference, ObstacleData: _obstacles,
    ObstacleWork: _obstacle_work,
}  # fmt: skip


def structref_of(record: Any) -> Any:
    """The structref of the named tuple ``record`` (one of this module's record types): its
    fields, the same arrays."""
    return _CONSTRUCTORS[type(record)](*record)

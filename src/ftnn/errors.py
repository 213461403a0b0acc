"""One exception hierarchy for ftnn, rooted at :class:`FtnnError`.

Each class mixes in the built-in exception a caller would naturally catch (``ValueError`` for bad
values, ``FileNotFoundError`` for missing files, ``RuntimeError`` for faults during a run), so that
``except ValueError`` keeps working for code that does not know ftnn.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from types import FrameType
from typing import Any


class FtnnError(Exception):
    """Base class of every error ftnn raises on purpose."""


class RobotNotFoundError(FtnnError, FileNotFoundError):
    """A URDF path that does not exist or is not a file, or a mesh/package directory missing."""


class UnknownRobotError(FtnnError, ValueError):
    """A robot name that is neither bundled, in example-robot-data, nor a path."""


class UrdfError(FtnnError, ValueError):
    """A URDF that cannot be used: malformed XML, broken tree, unphysical or missing values.

    Attributes:
        defects: Every refused item of the file, one line each (the message joins them), so a
            file with several defects is reported in one go.

    """

    def __init__(self, message: str, defects: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.defects: tuple[str, ...] = tuple(defects) or (message,)


class ParameterError(FtnnError, ValueError):
    """An option or parameter with an invalid value (names the parameter and the value)."""


class DimensionError(ParameterError):
    """An array of the wrong shape (names the parameter, the expected and the received shape)."""


class UnknownNameError(ParameterError):
    """A name (controller, trajectory, disturbance, ...) not in its registry; lists the valid ones."""


class UnknownKeywordError(ParameterError, TypeError):
    """A keyword argument a constructor does not take (names it and the valid ones)."""


class ScenarioError(ParameterError):
    """A scenario file with unknown keys or invalid values."""


class ReferenceLimitError(ParameterError):
    """A reference that leaves a joint's URDF position range or exceeds its velocity limit
    (refused before the run; names the joint, the value, the limit, the first time and the
    opt-out ``beyond_limits``: :mod:`ftnn.plants.limits_check`).
    """


class ViewerUnavailableError(FtnnError, ImportError):
    """The optional viewer dependency (meshcat) cannot be imported; the message says what to install."""


class EngineUnavailableError(FtnnError, ImportError):
    """A sweep engine whose optional dependency is missing (names the extra to install)."""


class PlantUnavailableError(FtnnError, ImportError):
    """A plant whose optional dependency is missing (names the extra to install)."""


class LogTooLargeError(FtnnError, MemoryError):
    """A run whose log would not fit in the available memory (refused before it starts)."""


class SweepTooLargeError(FtnnError, MemoryError):
    """A sweep whose rows would not fit on disk or in memory, or whose time exceeds the bound
    asked for (refused before it starts, with the estimate).
    """


class ResultFileError(FtnnError, ValueError):
    """A saved result that is missing or is not a result file (names the file and what lacks)."""


class OutputError(FtnnError, OSError):
    """An output file or folder that cannot be written (names the path and the reason)."""


class SweepStoreError(OutputError):
    """A sweep folder that cannot be used as it is: a store file that is a symbolic link, a
    folder or not a sweep's, or a folder another sweep is writing (names the file and why).
    """


class SimulationDiverged(FtnnError, RuntimeError):
    """A closed-loop run whose state or torque became NaN, infinite or unphysically large:
    :func:`ftnn.simulate` raises it with the run's partial result, whose ``status`` is
    ``"diverged"`` and whose ``divergence`` is this error's.

    Attributes:
        divergence: The :class:`ftnn.simulation.Divergence`.
        time, joint, quantity, value: Its fields: when [s], which joint, which signal (``"q"``,
            ``"v"`` or ``"tau"``), the offending value.
        result: The partial :class:`ftnn.simulation.SimulationResult` up to the last finite sample,
            or ``None`` if nothing was recorded.

    """

    #: Where a Python caller finds the partial result, as the message says it; a command that
    #: shows the partial result itself (``ftnn run``) prints :meth:`command_message`.
    KEPT = " (exception.result)"

    def __init__(self, message: str, *, divergence: Any, result: Any = None) -> None:
        super().__init__(message)
        self.divergence = divergence
        self.time, self.joint, self.quantity, self.value = divergence
        self.result = result

    def command_message(self) -> str:
        """The message without the Python pointer to ``exception.result``."""
        return str(self).replace(self.KEPT, "", 1)


class SimulationInterrupted(KeyboardInterrupt):
    """A run of :func:`ftnn.simulate` ended early on request (its ``stop()`` returned True:
    ``ftnn run`` asks whether Ctrl-C or SIGTERM came): a ``KeyboardInterrupt``, so that it stops
    a program as Ctrl-C does, carrying what was computed.

    Attributes:
        result: The partial :class:`ftnn.simulation.SimulationResult`, status
            ``"interrupted"``: the samples computed before the request (it saves and loads as
            any result).

    """

    def __init__(self, message: str, *, result: Any) -> None:
        super().__init__(message)
        self.result = result


class FtnnWarning(UserWarning):
    """Base class of the warnings ftnn issues."""


#: The folder of the ftnn package (frames in it are ftnn's own, not the user's).
_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep


def user_stacklevel() -> int:
    """The ``stacklevel`` that points a warning at the first caller outside ftnn (the user's
    line calling :func:`ftnn.simulate`, :func:`ftnn.simulate_batch`, ``scenario.run``...),
    however deep in ftnn it is issued; call it in the function that calls ``warnings.warn``.
    """
    frame: FrameType | None = sys._getframe(1)  # the function that warns: stacklevel 1
    level = 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    return level


class UrdfRepairWarning(FtnnWarning):
    """A small URDF defect repaired at load (default policy; see docs/urdf.md).

    The message is one line naming the file, the link, what was wrong and what was changed
    (principal moments before and after). The same lines are on ``Robot.report.warnings``;
    ``load_robot(..., strict=True)`` refuses instead of repairing.
    """


class DescriptionWarning(FtnnWarning):
    """A part of a robot description the model leaves out (an MJCF body Pinocchio's parser
    does not read: :mod:`ftnn.robot.mjcf`), said once per load.
    """


class EffortLimitWarning(FtnnWarning):
    """A run whose commanded torque passed a joint's URDF effort limit without ``saturate``
    (one per run, one line listing each joint, its peak, limit and time spent beyond it); also
    the joints ``saturate`` cannot clip (no effort limit in the URDF), named once at build.
    """


class MissingMeshWarning(FtnnWarning):
    """A ``<visual>`` mesh of a URDF that cannot be found: the viewer draws that link from the
    kinematic tree instead (one warning per mesh, saying where ``package://`` paths are looked up
    and how to add a folder).
    """


class MeshRefusedWarning(MissingMeshWarning):
    """A ``<visual>`` mesh the viewer will not read (docs/viewer.md, "Mesh files"): a path out
    of the robot's folders and the package search path, a ``package://`` name that is not a
    package's, a file that is not a mesh or that a mesh loader cannot read, a texture likewise,
    or a file too large to embed. That link is drawn as for a missing mesh; one line each,
    naming the file and why.
    """


class SavedUrdfWarning(FtnnWarning):
    """A saved run replayed from the URDF text it carries, because its robot's file moved,
    changed or was deleted since the run.
    """


class WorkerDiedWarning(FtnnWarning):
    """A sweep's worker process died (killed, out of memory): the jobs it took with it run
    again (one line: how many).
    """


class SweepRowWarning(FtnnWarning):
    """Lines of a sweep's ``rows.jsonl`` that are not rows of its plan (foreign, duplicated,
    torn, of the wrong keys or types) or a missing rows file, ignored: their runs run again (one
    line naming the file, the lines and why).
    """


class FixedBaseWarning(FtnnWarning):
    """A robot that looks made to move (wheels, legs, or a free-flyer base in
    example-robot-data) loaded with its root link fixed to the world, as every robot ftnn loads
    (one line: the file, what makes it look mobile, the root link, the wheels to lock).
    """


class BeyondLimitsWarning(FtnnWarning):
    """A reference beyond a joint limit run anyway, as asked (``beyond_limits``): the line the
    refusal would have been (:mod:`ftnn.plants.limits_check`).
    """


class TaskStartWarning(FtnnWarning):
    """A task reference started from a nearby posture instead of the robot's home, where the
    home is singular for the task's frame: the line gives the posture used, as the exact
    ``start = [...]`` to pass (:mod:`ftnn.references.start`).
    """


class PositionLimitWarning(FtnnWarning):
    """A run in which a simulated joint passed its URDF position limit on a plant that does not
    stop it (``position_limits = "warn"``): one line listing the joints, each with the amount
    beyond and the first time (:func:`ftnn.plants.limits_check.warn_passes`).
    """


class SampledLoopWarning(FtnnWarning):
    """A run whose bandwidth, control period and nominal model are beyond what the tuning rule
    can make stable (:func:`ftnn.controllers.tuning.sampled_loop_warning`), said before it
    starts: one line with ``λ ω dt`` and the control period or the bandwidth that fixes it.
    """

"""Soft tasks of the whole-body QP, one file each (in the spirit of Pink).

A task contributes ``n_rows`` least-squares rows ``sqrt(w) (A u - b)`` over the decision
``u = [vx, vy, wz, v_rx, v_lx, v_rz, v_lz]``; the QP cost is the sum of their squares. Each ``b`` is a desired
velocity written as *feed-forward + gain x error*, so a target moving at constant velocity is tracked without
lag (the feed-forward is not scaled by the gain).

Interface: ``task.fill(ctx, a_out, b_out)`` writes the weighted rows into ``a_out`` (n_rows, 7) -- skipped when
``a_out`` is None, which the tracker passes after the first tick for tasks with ``constant_rows`` -- and the
weighted right-hand side into ``b_out`` (n_rows,). ``ctx`` is a :class:`~tfs_kin.wholebody.context.TickContext`.
"""

from .beam import BeamTask
from .platform import PlatformTask
from .posture import PostureTask
from .smoothness import SmoothnessTask

__all__ = ["BeamTask", "PlatformTask", "PostureTask", "SmoothnessTask"]

"""Plain-text summaries of a loaded robot: its joints (type, limits, speed, effort, moving mass) and totals."""

from __future__ import annotations

import math

import numpy as np

#: Pinocchio joint short names -> readable type
_JOINT_TYPES = {
    "JointModelPlanar": "planar (x, y, yaw)",
    "JointModelPX": "prismatic x",
    "JointModelPY": "prismatic y",
    "JointModelPZ": "prismatic z",
    "JointModelRZ": "revolute z",
    "JointModelRUBZ": "continuous z",
    "JointModelRUBY": "continuous y",
    "JointModelRUBX": "continuous x",
}


def joint_rows(robot) -> list[dict]:
    """One dict per joint: name, type, nq, nv, lower/upper (m or rad; None when unbounded), velocity limit
    (m/s or rad/s), effort limit (N or N m) and the mass of the body the joint moves (kg)."""
    m = robot.model
    rows = []
    for jid in range(1, m.njoints):
        joint = m.joints[jid]
        iq, iv = joint.idx_q, joint.idx_v
        kind = joint.shortname()
        bounded = kind in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelRZ")
        rows.append(
            {
                "name": m.names[jid],
                "type": _JOINT_TYPES.get(kind, kind),
                "nq": joint.nq,
                "nv": joint.nv,
                "lower": float(m.lowerPositionLimit[iq]) if bounded else None,
                "upper": float(m.upperPositionLimit[iq]) if bounded else None,
                "velocity": float(m.velocityLimit[iv]) if bounded or joint.nv == 1 else None,
                "effort": float(m.effortLimit[iv]) if bounded or joint.nv == 1 else None,
                "body_mass_kg": float(m.inertias[jid].mass),
            }
        )
    return rows


def _cell(x, fmt: str = "{:.3f}") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return fmt.format(x) if isinstance(x, float) else str(x)


def summary_text(robot) -> str:
    """An aligned table of :func:`joint_rows` with a header line (name, nq, nv, total mass, frames)."""
    rows = joint_rows(robot)
    head = ("joint", "type", "nq", "nv", "lower", "upper", "vel. limit", "effort", "body kg")
    table = [head] + [
        (
            r["name"],
            r["type"],
            str(r["nq"]),
            str(r["nv"]),
            _cell(r["lower"]),
            _cell(r["upper"]),
            _cell(r["velocity"]),
            _cell(r["effort"], "{:.0f}"),
            _cell(r["body_mass_kg"], "{:.2f}"),
        )
        for r in rows
    ]
    widths = np.max([[len(c) for c in row] for row in table], axis=0)
    lines = [
        f"{robot.name}: nq={robot.model.nq} nv={robot.model.nv} total mass {robot.total_mass_kg:.2f} kg "
        f"({robot.urdf_path.name})",
        "  "
        + "  ".join(h.ljust(w) if i < 2 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths, strict=True))),
        "  " + "-" * (int(np.sum(widths)) + 2 * (len(head) - 1)),
    ]
    for row in table[1:]:
        lines.append(
            "  "
            + "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths, strict=True)))
        )
    lines.append("  (limits in m and m/s for prismatic joints, rad and rad/s for revolute/continuous ones)")
    return "\n".join(lines)

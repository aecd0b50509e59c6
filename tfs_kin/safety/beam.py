"""Geometric model of the x-ray field on the detector plane and the four perimeter radiation detectors.

Licensing rules require that all radiation from the source lands on the image intensifier (seed, Section 3.2).
The TFS checks this with four radiation detectors around the intensifier's perimeter: if any of them sees the
beam, the generator is disabled.

Model (all assumptions, stated once in :class:`BeamParams`): the collimated field is a cone from the source
focal spot along the source frame's +y axis; on the detector plane (normal +y) it is a disc of radius
``r_field = d_sid * tan(half_angle)`` centred where the central ray meets the plane. With source and detector
aligned (rx = lx, rz = lz) the disc is centred on the detector; a horizontal offset ``dx = x_src - x_det`` and a
vertical offset ``dz = z_src - z_det`` move it by (dx, dz). Perimeter detector k sits at distance ``r_perim`` from
the detector centre at angle k * 90 deg in the image plane (x, z); it sees radiation when it lies inside the disc.
The field is contained when ``hypot(dx, dz) + r_field <= r_active``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..validation import finite_scalar


@dataclass(frozen=True)
class BeamParams:
    """X-ray field and detector geometry (m). Assumptions: a 9-inch image intensifier (active radius 0.114 m),
    a field collimated to 0.090 m radius at the detector, perimeter detectors 0.125 m from the centre."""

    source_detector_distance_m: float = 0.90
    field_radius_m: float = 0.090
    active_radius_m: float = 0.114
    perimeter_radius_m: float = 0.125

    def __post_init__(self):
        for name in ("source_detector_distance_m", "field_radius_m", "active_radius_m", "perimeter_radius_m"):
            finite_scalar(getattr(self, name), f"BeamParams.{name}", positive=True)

    @property
    def half_angle_rad(self) -> float:
        """Collimator half-angle of the cone: atan(r_field / d_sid)."""
        return math.atan2(self.field_radius_m, self.source_detector_distance_m)


BEAM = BeamParams()

#: unit directions of the four perimeter detectors in the image plane (x, z)
_PERIMETER_DIRS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))


def perimeter_hits(dx_m: float, dz_m: float, params: BeamParams = BEAM) -> tuple[bool, bool, bool, bool]:
    """Which of the four perimeter detectors the field disc covers, for a source-to-detector offset (dx, dz) m.

    Detector k at p_k = r_perim * d_k is hit when |p_k - (dx, dz)| < r_field.
    """
    dx = finite_scalar(dx_m, "dx_m")
    dz = finite_scalar(dz_m, "dz_m")
    r = params.perimeter_radius_m
    rf2 = params.field_radius_m**2
    return tuple(((r * ux - dx) ** 2 + (r * uz - dz) ** 2) < rf2 for ux, uz in _PERIMETER_DIRS)  # type: ignore[return-value]


def field_contained(dx_m: float, dz_m: float, params: BeamParams = BEAM) -> bool:
    """True when the whole field disc lies on the active area: hypot(dx, dz) + r_field <= r_active."""
    return math.hypot(dx_m, dz_m) + params.field_radius_m <= params.active_radius_m


def leak_offset_m(params: BeamParams = BEAM) -> float:
    """Smallest offset along a detector direction at which a perimeter detector is hit: r_perim - r_field."""
    return params.perimeter_radius_m - params.field_radius_m

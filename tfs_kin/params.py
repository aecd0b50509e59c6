"""Every figure the library uses, in SI units, with its source.

This is the single place where numbers from the source dissertation (the "seed", see ``docs/``) and the
geometric assumptions it does not give are written down. Other modules import from here; nothing else types a
physical constant.

Conventions
-----------
* SI inside: m, s, rad, kg, N, V. The seed identified its channel models with positions in **mm** and inputs in
  **V**; those printed values are kept here verbatim (names end in ``_mm``) and converted once, by the
  ``*_si`` helpers below, so that ``C`` is in m/(s^2 V) and ``b`` in 1/s.
* Frames follow REP-103: x forward (the subject's walking direction in the default knee set-up), y left, z up.
* ``Assumption`` entries are ours: the seed does not give them. Each carries its reason.

Sources are cited as "eq N", "Table N", "Section N" of the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

MM = 1.0e-3  # metres per millimetre
INCH = 0.0254  # metres per inch
DEG = math.pi / 180.0  # radians per degree
GRAVITY = 9.81  # m/s^2


# ---------------------------------------------------------------------------------------------------------
# Masses (Table 1) and wheels (Section 5, eq 15)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Masses:
    """Rigid-body masses of the TFS, kg (Table 1). The right side carries the x-ray source, the left the detector."""

    platform_kg: float = 695.0
    right_horizontal_kg: float = 20.0
    left_horizontal_kg: float = 20.0
    right_vertical_kg: float = 30.0
    left_vertical_kg: float = 27.0

    @property
    def total_kg(self) -> float:
        """Total TFS mass, kg (Table 1: 792)."""
        return (
            self.platform_kg
            + self.right_horizontal_kg
            + self.left_horizontal_kg
            + self.right_vertical_kg
            + self.left_vertical_kg
        )


MASSES = Masses()


@dataclass(frozen=True)
class Wheel:
    """MIWD wheel (Section 5, eq 15): 150 mm diameter, 25 mm thick, hard polyurethane."""

    diameter_m: float = 0.150
    thickness_m: float = 0.025
    density_kg_m3: float = 1300.0  # ~1.3 g/cm^3
    #: Assumption: mass of one steering fork + hub motor housing that turns with the steer joint. Not given by
    #: the seed; a plausible figure so the steer link has inertia. It is part of the 695 kg platform mass.
    fork_mass_kg: float = 4.0
    #: MIWD steer-drive gear coupling: drive-wheel angle change per steer angle change (rad/rad). The seed does
    #: not give it; 0 means uncoupled. Exposed so a user can model a coaxial steer/drive gear train.
    steer_drive_coupling: float = 0.0

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def mass_kg(self) -> float:
        """Mass of one wheel, kg (solid cylinder of polyurethane, ~0.57 kg)."""
        return self.density_kg_m3 * math.pi * self.radius_m**2 * self.thickness_m


WHEEL = Wheel()


# ---------------------------------------------------------------------------------------------------------
# Platform geometry: ASSUMPTIONS (the seed gives none of these numbers)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Geometry:
    """TFS geometry in the platform frame ``base_link`` (on the floor under the platform reference point).

    All values are **assumptions** chosen to be plausible for a 792 kg platform that straddles a walking
    subject; the seed does not publish them. Layout: a main body at the front (centred on the origin) and two
    wings extending backwards (-x) on both sides of the subject, who walks in the gap between the wings with the
    chest facing the laser on the rear face of the main body. The horizontal axes run along x on the wings, the
    vertical axes ride on the horizontal carriages; the source is on the right wing (y < 0), the detector on the
    left (y > 0), so the beam runs along +y through the gap.
    """

    # main body box (x, y, z sizes), its centre at (0, 0, body_center_z_m)
    body_size_m: tuple[float, float, float] = (0.90, 1.50, 1.00)
    body_center_z_m: float = 0.62
    # wings: boxes behind the main body; inner faces at y = +-wing_inner_y_m (gap for the subject)
    wing_length_m: float = 1.30
    wing_width_m: float = 0.25
    wing_height_m: float = 0.30
    wing_inner_y_m: float = 0.50
    # horizontal axes: mid-travel position along x (the carriage origin at joint value 0) and travel
    horizontal_mid_x_m: float = -1.10  # centre of the gap along x, behind the main body
    horizontal_travel_m: float = 0.80  # "about 800 mm of total travel" (Section 4.3)
    # vertical axes: beam-centre height range above the floor (joint value = beam height)
    #: ankle (~0.07 m) to hip (~1.0 m) height plus a 420 mm stair rise (Section 7.3 / 10.5), with margin
    vertical_min_m: float = 0.05
    vertical_max_m: float = 1.35
    vertical_home_m: float = 0.50  # knee height of a 66-inch subject
    # source and detector faces (y) measured from the centreline
    source_face_y_m: float = -0.45
    detector_face_y_m: float = 0.45
    # laser scanner: on the rear face of the main body, at chest height, looking backwards (-x)
    laser_xyz_m: tuple[float, float, float] = (-0.45, 0.0, 1.25)
    #: nominal chest standoff from the laser (m): puts the knee near the axes' mid-travel in normal gait
    nominal_standoff_m: float = 0.55
    # MIWD steer-axis positions (x, y) in base_link. Two MIWDs on the centreline, front and rear of the main
    # body, so the platform can rotate about any point; passive casters elsewhere (not modelled kinematically).
    miwd_2_xy_m: tuple[tuple[float, float], ...] = ((0.35, 0.0), (-0.35, 0.0))
    # Extended variant: four MIWDs, at the front corners of the main body and the rear ends of the wings.
    miwd_4_xy_m: tuple[tuple[float, float], ...] = (
        (0.35, 0.60),
        (0.35, -0.60),
        (-1.65, 0.625),
        (-1.65, -0.625),
    )
    #: steering caster trail (m): horizontal offset of the contact point behind the steer axis. 0 = the contact
    #: point lies on the steer axis, which is what the ICR kinematics assume (Section 5).
    caster_trail_m: float = 0.0


GEOMETRY = Geometry()


@dataclass(frozen=True)
class ShapeSizes:
    """Primitive-shape sizes of the URDF links (m) and the joint efforts the seed does not give.

    All **assumptions** (the seed publishes no drawings): sizes only shape the inertias and the MeshCat
    pictures; none of them changes a kinematic figure. Each link's mass comes from Table 1 / PA10_PARAMS.
    """

    #: vertical guide column carried by each horizontal carriage (x, y, z); it stands on the wing top
    column_size_m: tuple[float, float, float] = (0.16, 0.16, 1.60)
    column_floor_clearance_m: float = 0.02
    #: horizontal carriage plate riding on the wing top (x, y, z)
    carriage_size_m: tuple[float, float, float] = (0.30, 0.25, 0.06)
    #: source housing / image-intensifier housing on the vertical carriages (x, y, z); the beam-side face sits
    #: at GEOMETRY.source_face_y_m / detector_face_y_m
    source_size_m: tuple[float, float, float] = (0.18, 0.20, 0.18)
    detector_size_m: tuple[float, float, float] = (0.30, 0.16, 0.30)
    #: laser scanner housing on a mast above the main body (x, y, z)
    laser_size_m: tuple[float, float, float] = (0.08, 0.08, 0.08)
    #: steering fork drawn as a box (x, y, z) above the wheel
    fork_size_m: tuple[float, float, float] = (0.10, 0.06, 0.20)
    #: assumption: hub-motor torque of a MIWD drive (N m) and steering-motor torque (N m)
    drive_effort_nm: float = 60.0
    steer_effort_nm: float = 30.0
    #: PA-10 links drawn as cylinders of this radius between DH frames
    pa10_link_radius_m: float = 0.06
    pa10_base_size_m: tuple[float, float, float] = (0.20, 0.20, 0.10)
    #: PA-10 joint torques (N m) for the URDF <limit effort>: assumption, order of magnitude of the arm's
    #: published payload capacity (10 kg at ~1 m); only used by dynamics checks
    pa10_effort_nm: tuple[float, ...] = (232.0, 232.0, 100.0, 100.0, 14.5, 14.5, 14.5)
    #: rail carriage box (x, y, z) and the linear-motor force (N), assumptions
    rail_carriage_size_m: tuple[float, float, float] = (0.30, 0.30, 0.05)
    rail_effort_n: float = 1000.0


SHAPES = ShapeSizes()


# ---------------------------------------------------------------------------------------------------------
# Actuator / joint limits
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AxisLimits:
    """Kinematic limits of the Cartesian axes and the platform.

    Velocity/acceleration figures follow from the identified channel models at +-10 V (C/b is the top speed of
    ``m x'' + b x' = C u``); they are computed in :func:`channel_top_speed_mps`. The numbers here are the
    planning limits (assumptions, a margin below the model's physical limits).
    """

    horizontal_speed_mps: float = 1.5
    horizontal_accel_mps2: float = 8.0
    vertical_speed_mps: float = 1.0
    vertical_accel_mps2: float = 8.0
    jerk_mps3: float = 200.0
    #: soft position limits sit this far inside the hard travel (Section 10.4 mentions soft limits)
    soft_limit_margin_m: float = 0.02
    platform_speed_mps: float = 1.5
    platform_accel_mps2: float = 1.2
    platform_yaw_rate_rps: float = 1.0
    platform_yaw_accel_rps2: float = 2.0
    steer_rate_rps: float = 2.0 * math.pi  # assumption: one turn per second
    steer_accel_rps2: float = 20.0  # assumption
    drive_speed_mps: float = 1.5
    drive_accel_mps2: float = 1.5
    #: assumption (trajectories): jerk limits the seed does not give, set so that the acceleration limit above
    #: is reached in ~0.1 s (platform, yaw, drive) or ~0.05 s (steering): smooth for a 792 kg platform
    platform_jerk_mps3: float = 12.0
    platform_yaw_jerk_rps3: float = 20.0
    steer_jerk_rps3: float = 400.0
    drive_jerk_mps3: float = 15.0
    horizontal_effort_n: float = 2000.0
    vertical_effort_n: float = 4000.0


LIMITS = AxisLimits()


# ---------------------------------------------------------------------------------------------------------
# Channel dynamics (Chapters 5-7, Tables 5-6, eqs 17, 22-25, 30-32, 37): m x'' + b x' = C u
# ---------------------------------------------------------------------------------------------------------
SATURATION_V = 10.0  # amplifier input saturation, +-10 V (Section 5)


@dataclass(frozen=True)
class ChannelModel:
    """Per-unit-mass channel model ``x'' + b x' = C u`` as identified: C in mm/(s^2 V), b in 1/s.

    ``mass_kg`` is the moving mass used in the fit (needed to recover the physical C_i = C m and b_i = b m).
    """

    name: str
    c_mm: float
    b: float
    mass_kg: float
    source: str
    b_pos: float | None = None
    b_neg: float | None = None

    @property
    def c_si(self) -> float:
        """C in m/(s^2 V)."""
        return self.c_mm * MM

    @property
    def force_per_volt_n(self) -> float:
        """Physical motor constant C_i = C m, N/V (C converted to SI)."""
        return self.c_si * self.mass_kg

    @property
    def damping_n_s_per_m(self) -> float:
        """Physical viscous damping b_i = b m, N s/m."""
        return self.b * self.mass_kg


PLATFORM_OPEN_LOOP = ChannelModel("platform-open-loop", 57.59, 1.888, MASSES.total_kg, "eq 17")
PLATFORM_IDENTIFIED = ChannelModel(
    "platform", 85.94, 1.515, MASSES.total_kg, "G_pCL, Section 5.1 (closed-loop P fit, saturation modelled)"
)
#: Walk-calibrated platform (SPEC 3 "Known inconsistency"): cached result of the grey-box fit of C and b to the
#: seed's described walk trial (5.3) by tfs_kin.dynamics.calibration.fit_walk_calibrated(); a test re-runs it.
PLATFORM_WALK_CALIBRATED = ChannelModel(
    "platform-walk-calibrated", 93.97, 0.1216, MASSES.total_kg, "grey-box fit to the described walk of 5.3"
)
HORIZONTAL_SIMPLE = ChannelModel(
    "horizontal", 2335.0, 4.14, MASSES.left_horizontal_kg + MASSES.left_vertical_kg, "Table 5 (simple)"
)
HORIZONTAL_BIDIRECTIONAL = ChannelModel(
    "horizontal-bidirectional",
    1856.0,
    0.5 * (3.76 + 1.79),
    MASSES.left_horizontal_kg + MASSES.left_vertical_kg,
    "Table 5, eq 22: b(u) = b_ave + sign(u) b_diff",
    b_pos=3.76,
    b_neg=1.79,
)
HORIZONTAL_ADVANCED = ChannelModel(
    "horizontal-advanced",
    1620.0,
    0.5 * (1.44 + 0.33),
    MASSES.left_horizontal_kg + MASSES.left_vertical_kg,
    "Table 5, eqs 23-25 (with Stribeck/Coulomb friction)",
    b_pos=1.44,
    b_neg=0.33,
)
VERTICAL = ChannelModel("vertical", 3043.0, 28.2, MASSES.left_vertical_kg, "eq 37: 3043 / (s (s + 28.2))")


@dataclass(frozen=True)
class StribeckFriction:
    """Friction force of the horizontal axis (eq 25), N, with v in m/s:

    f(v) = a1 (tanh(k1 v) - tanh(k2 v)) + a2 tanh(k3 v)
    """

    a1_n: float = 118.0
    k1_s_per_m: float = 3340.0
    k2_s_per_m: float = 21300.0
    a2_n: float = 63.5
    k3_s_per_m: float = 22000.0

    def force_n(self, v_mps):
        """Friction force (N) opposing motion at velocity ``v_mps`` (eq 25)."""
        return self.a1_n * (math.tanh(self.k1_s_per_m * v_mps) - math.tanh(self.k2_s_per_m * v_mps)) + (
            self.a2_n * math.tanh(self.k3_s_per_m * v_mps)
        )


STRIBECK = StribeckFriction()


@dataclass(frozen=True)
class GravityCompensation:
    """Vertical-axis gravity compensation (Table 6, eqs 30-32)."""

    u_g_left_v: float = 0.72
    u_g_right_v: float = 0.76
    c_av_left_n_per_v: float = 368.0
    c_av_right_n_per_v: float = 387.0

    def saturation_v(self, side: str) -> tuple[float, float]:
        """Effective input range [-(10 + u_g), 10 - u_g] of a gravity-compensated vertical axis (eq 32)."""
        ug = self.u_g_left_v if side == "left" else self.u_g_right_v
        return (-(SATURATION_V + ug), SATURATION_V - ug)


GRAVITY_COMPENSATION = GravityCompensation()


# ---------------------------------------------------------------------------------------------------------
# Controllers tuned on the robot (eqs 19, 27, 38). Gains as printed: V/mm and V s/mm; SI helpers convert.
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PDGains:
    """PD gains K(s) = kp + kd s as printed (V/mm, V s/mm)."""

    kp_v_per_mm: float
    kd_v_s_per_mm: float
    source: str

    @property
    def kp_v_per_m(self) -> float:
        return self.kp_v_per_mm / MM

    @property
    def kd_v_s_per_m(self) -> float:
        return self.kd_v_s_per_mm / MM


PLATFORM_PD = PDGains(0.2, 0.02, "eq 19")
HORIZONTAL_PD = PDGains(0.1, 0.01, "eq 27")
VERTICAL_PD = PDGains(0.4, 0.02, "eq 38")
#: The legacy velocity-mode PI scaled Kp down for errors below this threshold (Section 4.2)
LEGACY_PI_SCHEDULE_THRESHOLD_M = 10.0 * MM


# ---------------------------------------------------------------------------------------------------------
# Sensors and loop rates (Section 1 conventions, Section 4.3)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Rates:
    control_hz: float = 1000.0  # simulation default (the seed's FPGA loop ran faster)
    camera_hz: float = 60.0  # "All camera systems onboard the TFS currently run at 60 Hz" (4.3)
    kinect_hz: float = 30.0  # nominal; seed effective ~15 Hz
    laser_hz: float = 50.0  # assumption: not given by the seed
    motion_resample_hz: float = 60.0  # seed pipeline (4.3)
    motion_cutoff_hz: float = 3.0  # seed pipeline: 3 Hz Butterworth low-pass
    kinect_depth_min_m: float = 0.8
    kinect_depth_max_m: float = 4.0


RATES = Rates()

#: Field of view keeps the joint while the image error stays below this (abstract / Section 6.3)
FIELD_OF_VIEW_ERROR_M = 40.0 * MM


@dataclass(frozen=True)
class MotionSensors:
    """Defaults of the simulated chest laser and joint camera (tfs_kin.motion.sensors). All are assumptions:
    the seed gives none of these figures (rates are in RATES)."""

    #: chest cross-section at the laser height, an ellipse: half depth (front-back) and half width (adult)
    chest_half_depth_m: float = 0.10
    chest_half_width_m: float = 0.16
    #: a small industrial scanner (URG-04LX class): angular step, half field used, range limits, range noise
    laser_step_deg: float = 0.36
    laser_half_fov_deg: float = 60.0
    laser_range_m: tuple[float, float] = (0.06, 4.0)
    laser_noise_m: float = 0.010
    #: camera: latency (two 60 Hz frames), white noise, dropped-frame probability, occlusion episodes
    #: (Poisson starts per second, uniform durations) and the image half size (a 12-inch detector ~ +-0.15 m)
    camera_latency_s: float = 2.0 / 60.0
    camera_noise_m: float = 0.0005
    camera_drop_prob: float = 0.02
    camera_occlusion_rate_hz: float = 0.1
    camera_occlusion_s: tuple[float, float] = (0.2, 0.8)
    camera_view_half_m: float = 0.15


MOTION_SENSORS = MotionSensors()


# ---------------------------------------------------------------------------------------------------------
# PA-10 (Chapter 9, Table 9) -- standard DH
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PA10:
    """Mitsubishi PA10-7C, standard DH (theta_i, d_i, a_i = 0, alpha_i), SPEC section 8.

    d = [d_bs, 0, d_se, 0, d_ew, 0, d_wt]. Table 9 gives d3 = 17.7165 in (0.450 m), d5 = 18.8976 in (0.480 m),
    d7 = 2.7559 in (0.070 m) and d1 = 0; d_bs = 0.317 m is the base-to-shoulder height of public PA-10 models.
    """

    alpha_rad: tuple[float, ...] = tuple(a * DEG for a in (-90.0, 90.0, -90.0, 90.0, -90.0, 90.0, 0.0))
    d_m: tuple[float, ...] = (0.317, 0.0, 0.450, 0.0, 0.480, 0.0, 0.070)
    a_m: tuple[float, ...] = (0.0,) * 7
    joint_limits_rad: tuple[float, ...] = tuple(
        v * DEG for v in (177.0, 91.0, 174.0, 137.0, 255.0, 165.0, 255.0)
    )
    #: not public in an authoritative source: documented default, a parameter everywhere it is used
    max_speed_rps: tuple[float, ...] = (1.0, 1.0, 2.0, 2.0, 2.0 * math.pi, 2.0 * math.pi, 2.0 * math.pi)
    #: link masses of a public simulator: base, links 1..7
    base_mass_kg: float = 3.04
    link_masses_kg: tuple[float, ...] = (9.78, 8.41, 3.52, 4.31, 3.45, 1.46, 0.24)
    #: assumption: joint accelerations and jerks used for time-scaling (not public)
    max_accel_rps2: tuple[float, ...] = (5.0, 5.0, 10.0, 10.0, 20.0, 20.0, 20.0)
    max_jerk_rps3: tuple[float, ...] = (50.0, 50.0, 100.0, 100.0, 200.0, 200.0, 200.0)
    #: SVD truncation rule of the seed (eqs 131-134)
    svd_cond_max: float = 300.0
    #: prismatic rails under the arm (the seed's proposed extension): travel and speed (assumptions)
    rail_travel_m: float = 2.0
    rail_speed_mps: float = 1.5
    rail_accel_mps2: float = 5.0
    #: assumption (trajectories, pitch time scaling): rail jerk, reaches rail_accel_mps2 in 0.1 s (10 x the
    #: acceleration per second, the same ratio as the arm joints' assumed jerk/acceleration)
    rail_jerk_mps3: float = 50.0
    rail_mass_kg: float = 15.0


PA10_PARAMS = PA10()


@dataclass(frozen=True)
class PitchBracket:
    """Source/detector bracket held by the PA-10 around the shoulder, and the pitch study's tolerances.

    All geometry is an **assumption** (the seed shows a bracket in a figure without dimensions): a C-shaped
    bracket whose source and detector faces sit on the beam axis either side of the glenohumeral centre and
    whose spine is ``arc_depth_m`` from the beam axis, where the flange holds it (flange z towards the beam
    centre, beam along flange x).
    """

    #: assumption: beam-centre distance from the flange (spine depth of the C), m
    arc_depth_m: float = 0.40
    #: assumption: source-to-detector face distance on the beam axis (clears a shoulder ~0.3 m deep), m
    face_distance_m: float = 0.60
    #: tracked = within these of the target (issue 8)
    tol_position_m: float = 5.0 * MM
    tol_orientation_rad: float = 2.0 * DEG
    #: assumption: clearance kept between the arm (elbow, wrist centre) and the subject's body segments, m
    subject_clearance_m: float = 0.10
    #: assumption: radii of the subject's body segments used for clearance (thorax, upper arm, forearm), m
    thorax_radius_m: float = 0.16
    upper_arm_radius_m: float = 0.06
    forearm_radius_m: float = 0.05
    #: assumption: zero-phase low-pass of the landmark tracks before forming targets (pitching studies
    #: typically filter joint centres at ~13-20 Hz), Hz
    landmark_cutoff_hz: float = 18.0


PITCH_BRACKET = PitchBracket()


# ---------------------------------------------------------------------------------------------------------
# Seed man model (Table 8, RoboWorks, inches) for the pitch study
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ManModel:
    """DH rows (theta, d, a, alpha) of the seed's man model (Table 8). Lengths in inches as printed, angles in
    degrees; ``None`` marks a variable joint (q_man has six: LAnkle, LKnee, HipZ, HipX, HipY, RShoX)."""

    rows: tuple[tuple[object, float, float, float], ...] = (
        ("LAnkle", 0.0, 16.0, 0.0),
        ("LKnee", -3.5, 18.7, -90.0),
        ("HipZ", 0.0, 0.0, 90.0),
        ("HipX", 0.0, 0.0, 0.0),
        (90.0, 0.0, 0.0, 90.0),
        ("HipY", 26.7, 0.0, -90.0),
        (-90.0, -8.0, 0.0, 0.0),
        ("RShoX", 0.0, 15.5, 0.0),
        (90.0, 0.0, 0.0, -90.0),
    )
    length_unit_m: float = INCH


MAN_MODEL = ManModel()


# ---------------------------------------------------------------------------------------------------------
# Seed headline figures (used only for comparison tables in docs/reports, never as results)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SeedFigures:
    horizontal_walk_error_max_m: float = 20.0 * MM  # 6.3
    vertical_walk_error_max_m: float = 3.0 * MM  # 7.3
    vertical_walk_effort_max: float = 0.15
    vertical_step_error_max_m: float = 10.0 * MM  # 7.3 / 10.5
    vertical_step_effort_max: float = 0.40
    platform_walk_error_max_m: float = 200.0 * MM  # 5.3
    joint_error_max_m: float = 20.0 * MM  # abstract
    subject_error_max_m: float = 140.0 * MM  # abstract
    coupled_platform_error_m: float = 179.0 * MM  # 8.2
    simplified_platform_error_m: float = 93.0 * MM
    inverted_platform_error_m: float = 83.0 * MM
    alignment_step_dev_max_m: float = 3.0 * MM  # 8.3
    axis_deviation_max_m: float = 2.5 * MM
    extra: dict = field(default_factory=dict)


SEED = SeedFigures()


def channel_top_speed_mps(model: ChannelModel, volts: float = SATURATION_V) -> float:
    """Steady-state speed of ``x'' + b x' = C u`` at constant input ``volts``: v = C u / b (m/s)."""
    return model.c_si * volts / model.b

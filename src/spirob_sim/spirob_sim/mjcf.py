"""MJCF of the planar two-cable SpiRob, generated from spirob_description.

Layout (all lengths m, the robot's mid-plane is z = 0, frame ``spirob_base`` = MuJoCo world):
- the fixed base unit is geometry of the world body (x in [-base_length, 0]);
- link i is body ``link_i`` with origin at joint i and x along the link; its hinge
  ``joint_i`` turns about z. An explicit <inertial> at (link_center_offset_i, 0, 0) carries
  the description's mass and inertia, so MuJoCo's ``xipos`` equals FK(q);
- each link also has a slide joint ``lift_i`` along z so that it can rest on the floor under
  gravity: the floor contact then carries the link's own weight and surface friction acts
  on it (z never enters the planar kinematics);
- two spatial tendons ``tendon_1`` (+y) / ``tendon_2`` (-y) through the description's sites;
  a pull-only motor per tendon (gear -1: ctrl = tension >= 0 shortens the cable);
- joint stiffness toward q_ref (springref), damping, friction loss, soft limits; optional
  fixed tendons ``coupling_i`` (q_i - q_{i+1}) with the elastic-layer stiffness;
- an orthographic top-down camera ``top`` with exactly the CameraCalibration, and white,
  self-lit marker discs on a dark body and floor for the OpenCV marker pipeline.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spirob_description import NominalMechanics, RobotDescription, TendonRouting, default_robot
from spirob_description.camera import CameraCalibration

CAMERA_NAME = "top"


@dataclass(frozen=True)
class MjcfOptions:
    """Numerical settings of the model (not mechanics: those come from NominalMechanics).

    Args:
        timestep_s: MuJoCo step; the simulator takes ``substeps`` of them per sample.
        limit_solref: joint-limit constraint (timeconst s, damping ratio). The tip links are
            light (< 1 g) and see up to tension_max_n through their cable, so the limit must be
            stiff: timeconst near 2 timesteps.
        limit_solimp: (dmin, dmax, width rad, midpoint, power); dmax close to 1 keeps the
            penetration under full tension below 0.5 deg.
        surface_contacts: rest the links on a floor (gravity, contacts, surface friction).
        contact_radius_m: radius of the collision sphere under each link centre.
        lift_damping: damping of the z slides (N s/m), only to calm the initial drop.
        lift_armature_kg: inertia added to the z slides. A taut cable between links at
            slightly different heights is a stiff string (T / segment ~ 1e4 N/m at 40 N) on a
            < 1 g link; the armature keeps that vertical mode slow enough for the timestep.
            Statics (normal force = the link's weight) do not depend on it.
        joint_armature_kgm2: rotor-like inertia added to every hinge. The tip links weigh
            < 1 g (I ~ 1e-8 kg m^2) while their cables pull newtons; a small armature keeps
            the limit constraints and the tip from chattering. Their motion is overdamped
            (damping / stiffness ~ 0.2 s), so the added fast time constant (armature /
            damping, <= 6 ms) stays below the 1/60 s sampling interval.
        integrator: MuJoCo integrator; implicitfast treats the (large, tapered) joint damping
            implicitly, which the light tip links need.
    """

    timestep_s: float = 1.0 / 60.0 / 16.0
    limit_solref: tuple[float, float] = (0.0026, 1.0)
    limit_solimp: tuple[float, float, float, float, float] = (0.99, 0.9999, 0.002, 0.5, 2.0)
    surface_contacts: bool = True
    contact_radius_m: float = 0.002
    lift_damping: float = 0.5
    lift_armature_kg: float = 0.05
    joint_armature_kgm2: float = 1e-5
    integrator: str = "implicitfast"
    marker_rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    body_rgba: tuple[float, float, float, float] = (0.22, 0.24, 0.30, 1.0)
    floor_rgba: tuple[float, float, float, float] = (0.08, 0.08, 0.09, 1.0)

    def __post_init__(self) -> None:
        if not self.timestep_s > 0:
            raise ValueError(f"timestep_s must be > 0, got {self.timestep_s}")
        if self.limit_solref[0] < 2 * self.timestep_s:
            raise ValueError(f"limit_solref timeconst {self.limit_solref[0]} must be >= 2 timesteps "
                             f"({2 * self.timestep_s:.5f} s) for a stable limit")
        if not 0 < self.limit_solimp[0] <= self.limit_solimp[1] < 1:
            raise ValueError(f"limit_solimp needs 0 < dmin <= dmax < 1, got {self.limit_solimp}")
        if self.integrator not in ("Euler", "implicit", "implicitfast", "RK4"):
            raise ValueError(f"unknown MuJoCo integrator {self.integrator!r}")


def _f(values) -> str:
    """MJCF number list with full float64 precision (repr round-trips exactly)."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


@dataclass
class _Xml:
    lines: list[str] = field(default_factory=list)
    depth: int = 0

    def open(self, tag: str, **attrs) -> None:
        self.lines.append("  " * self.depth + f"<{tag}{_attrs(attrs)}>")
        self.depth += 1

    def close(self, tag: str) -> None:
        self.depth -= 1
        self.lines.append("  " * self.depth + f"</{tag}>")

    def leaf(self, tag: str, **attrs) -> None:
        self.lines.append("  " * self.depth + f"<{tag}{_attrs(attrs)}/>")

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def _attrs(attrs: dict) -> str:
    return "".join(f' {k.rstrip("_")}="{v}"' for k, v in attrs.items() if v is not None)


def trapezoid_vertices(length_m: float, proximal_width_m: float, distal_width_m: float,
                       thickness_m: float, x0_m: float = 0.0) -> np.ndarray:
    """Corners (8, 3) of a unit's trapezoid prism, x from ``x0_m`` along the axis, z centred."""
    w0, w1, h = proximal_width_m / 2, distal_width_m / 2, thickness_m / 2
    xy = [(x0_m, -w0), (x0_m + length_m, -w1), (x0_m + length_m, w1), (x0_m, w0)]
    return np.array([(x, y, z) for z in (-h, h) for x, y in xy])


def link_inertia_diag(robot: RobotDescription, i: int) -> tuple[float, float, float]:
    """(Ixx, Iyy, Izz) of link i (0-based) about its centre. Only Izz (the description's value)
    acts on the hinge; Ixx, Iyy are a thin plate's, chosen to satisfy MuJoCo's triangle rule."""
    izz = float(robot.link_inertias_kgm2[i])
    t = float(robot.design.get("thickness_m", 0.01))
    side = izz / 2 + float(robot.link_masses_kg[i]) * t * t / 12
    return side, side, izz


def build_mjcf(robot: RobotDescription | None = None, mechanics: NominalMechanics | None = None,
               camera: CameraCalibration | None = None, options: MjcfOptions | None = None) -> str:
    """The MJCF string of the robot with nominal mechanics (scenarios edit the compiled model)."""
    robot = robot or default_robot()
    mechanics = mechanics or NominalMechanics.load()
    camera = camera or CameraCalibration.load()
    options = options or MjcfOptions()
    routing = TendonRouting(robot)
    n = robot.n_joints
    thickness = float(robot.design.get("thickness_m", 0.01))
    stiffness = mechanics.joint_stiffness(robot)
    damping = mechanics.joint_damping(robot)
    frictionloss = mechanics.joint_frictionloss(robot)
    q_ref = mechanics.q_ref(robot)
    marker_height = 2e-4

    x = _Xml()
    x.open("mujoco", model="spirob")
    x.leaf("compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    x.leaf("option", timestep=repr(options.timestep_s), integrator=options.integrator,
           gravity="0 0 -9.81" if options.surface_contacts else "0 0 0", cone="pyramidal")
    x.open("visual")
    x.leaf("global", offwidth=str(camera.width_px), offheight=str(camera.height_px))
    x.leaf("quality", shadowsize="0", offsamples="0")
    x.leaf("headlight", ambient="0.55 0.55 0.55", diffuse="0.35 0.35 0.35", specular="0 0 0")
    x.leaf("map", znear="0.01", zfar="50")
    x.close("visual")
    x.open("asset")
    x.leaf("material", name="marker", rgba=_f(options.marker_rgba), emission="1", specular="0")
    x.leaf("material", name="body", rgba=_f(options.body_rgba), specular="0")
    x.leaf("material", name="floor", rgba=_f(options.floor_rgba), specular="0")
    x.leaf("mesh", name="base_mesh", vertex=_f(trapezoid_vertices(
        robot.base_length_m, robot.base_width_m, robot.link_widths_m[0, 0], thickness, -robot.base_length_m).ravel()))
    for i in range(n):
        x.leaf("mesh", name=f"link_{i + 1}_mesh", vertex=_f(trapezoid_vertices(
            robot.link_lengths_m[i], *robot.link_widths_m[i], thickness).ravel()))
    x.close("asset")
    x.open("default")
    x.leaf("geom", contype="0", conaffinity="0", group="1")
    x.close("default")

    x.open("worldbody")
    if options.surface_contacts:
        x.leaf("geom", name="floor", type="plane", size="2 2 0.1", pos=f"0 0 {-thickness / 2!r}",
               material="floor", contype="1", conaffinity="1", condim="3",
               friction=f"{mechanics.surface_friction!r} 0.005 0.0001", group="0")
    else:
        x.leaf("geom", name="floor", type="plane", size="2 2 0.1", pos=f"0 0 {-thickness / 2 - 1e-3!r}",
               material="floor", group="0")
    center, (right, up) = camera.image_center_base(), camera.image_axes_in_base()
    x.leaf("camera", name=CAMERA_NAME, mode="fixed", projection="orthographic",
           fovy=_f(camera.view_height_m()), pos=f"{_f(center)} 1.0",
           xyaxes=f"{_f(right)} 0 {_f(up)} 0")
    x.leaf("geom", name="base_unit", type="mesh", mesh="base_mesh", material="body")
    for k in range(2):
        for j, (body, xy) in enumerate(routing.sites(k)):
            if body == 0:
                x.leaf("site", name=f"tendon_{k + 1}_site_{j}", pos=f"{_f(xy)} 0", size="0.0005")
    marker_of = {link: off for link, off in zip(robot.marker_links, robot.marker_offsets_m)}
    for i in range(n):
        link = i + 1
        pos = "0 0 0" if i == 0 else f"{_f(robot.link_lengths_m[i - 1])} 0 0"
        x.open("body", name=f"link_{link}", pos=pos)
        if options.surface_contacts:
            x.leaf("joint", name=f"lift_{link}", type="slide", axis="0 0 1", damping=repr(options.lift_damping),
                   armature=repr(options.lift_armature_kg))
        x.leaf("joint", name=robot.joint_names[i], type="hinge", axis="0 0 1",
               range=_f(robot.joint_limits_rad[i]), stiffness=repr(float(stiffness[i])),
               springref=repr(float(q_ref[i])), damping=repr(float(damping[i])),
               frictionloss=repr(float(frictionloss[i])), armature=repr(options.joint_armature_kgm2),
               solreflimit=_f(options.limit_solref),
               solimplimit=_f(options.limit_solimp))
        x.leaf("inertial", pos=f"{_f(robot.link_center_offsets_m[i])} 0 0",
               mass=repr(float(robot.link_masses_kg[i])), diaginertia=_f(link_inertia_diag(robot, i)))
        x.leaf("geom", name=f"link_{link}_shape", type="mesh", mesh=f"link_{link}_mesh", material="body")
        if options.surface_contacts:
            r = options.contact_radius_m
            x.leaf("geom", name=f"link_{link}_contact", type="sphere", size=repr(r),
                   pos=f"{_f(robot.link_center_offsets_m[i])} 0 {_f(-thickness / 2 + r)}", contype="1",
                   conaffinity="0", condim="3", friction=f"{mechanics.surface_friction!r} 0.005 0.0001",
                   group="3", rgba="0 0 0 0")
        if link in marker_of:
            x.leaf("geom", name=f"marker_{link}", type="cylinder", material="marker",
                   size=_f([camera.marker_radius_m, marker_height / 2]),
                   pos=f"{_f(marker_of[link])} 0 {_f(thickness / 2 + marker_height / 2)}")
            x.leaf("site", name=f"marker_{link}", pos=f"{_f(marker_of[link])} 0 0", size="0.0005")
        for k in range(2):
            for j, (body, xy) in enumerate(routing.sites(k)):
                if body == link:
                    x.leaf("site", name=f"tendon_{k + 1}_site_{j}", pos=f"{_f(xy)} 0", size="0.0005")
    for i in range(n):
        x.close("body")
    x.close("worldbody")

    x.open("tendon")
    for k in range(2):
        x.open("spatial", name=f"tendon_{k + 1}", frictionloss=repr(mechanics.tendon_frictionloss_n), width="0.0005")
        for j in range(len(routing.sites(k))):
            x.leaf("site", site=f"tendon_{k + 1}_site_{j}")
        x.close("spatial")
    coupling = mechanics.coupling_stiffness(robot)
    for i in range(n - 1):
        if coupling[i] > 0:
            x.open("fixed", name=f"coupling_{i + 1}", stiffness=repr(float(coupling[i])), springlength="0")
            x.leaf("joint", joint=robot.joint_names[i], coef="1")
            x.leaf("joint", joint=robot.joint_names[i + 1], coef="-1")
            x.close("fixed")
    x.close("tendon")

    x.open("actuator")
    for k in range(2):
        x.leaf("motor", name=f"tension_{k + 1}", tendon=f"tendon_{k + 1}", gear="-1",
               ctrlrange=f"0 {mechanics.tension_max_n!r}")
    x.close("actuator")
    x.close("mujoco")
    return x.text()

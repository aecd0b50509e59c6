"""MeshCat scenes of a :class:`~tfs_kin.robots.Robot`, for a live viewer or a standalone HTML file.

The scene tree is ``/meshcat/<prefix>/<joint name>/<geometry name>``: every geometry object of the robot's
visual ``GeometryModel`` hangs under the node of its parent joint with its (constant) joint-relative placement,
so showing a configuration q only sets one transform per joint, ``data.oMi[j]`` (and an animation has one track
per joint, not per shape).

Why not ``pinocchio.visualize.MeshcatVisualizer``: it draws into a live viewer only and has no hook to record an
animation; the studies need the same scene both live and in static HTML with animation tracks, so the (short)
conversion of boxes and cylinders to MeshCat objects is done here.

Standalone HTML without a server: :class:`RecordingWindow` stands in for meshcat's ZMQ window. It keeps the
commands a ``meshcat.Visualizer`` sends in meshcat's own scene tree (``meshcat.servers.tree``) and renders them
with meshcat's viewer bundle (``main.min.js``, inlined) exactly as ``Visualizer.static_html()`` does through a
server.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command  # imported quietly by tfs_kin.viz

from ..errors import InputError, ModelError
from ..validation import finite_array

try:  # the C implementation is ~10x faster on long animations; meshcat's pure-Python one is the fallback
    import msgpack as _msgpack

    def _ext(obj):
        if isinstance(obj, umsgpack.Ext):  # meshcat packs numpy arrays (points, meshes) as extension types
            return _msgpack.ExtType(obj.type, obj.data)
        raise TypeError(f"cannot serialise {type(obj).__name__} for MeshCat")

    def _packb(data) -> bytes:
        return _msgpack.packb(data, use_bin_type=True, default=_ext)
except ImportError:  # pragma: no cover - msgpack is optional
    _packb = umsgpack.packb

_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""

#: rotation that turns a MeshCat cylinder (axis along its y) into a URDF/coal cylinder (axis along z)
_CYLINDER_Y_TO_Z = pin.utils.rotate("x", np.pi / 2.0)


def rgb_hex(color: Sequence[float]) -> int:
    """0xRRGGBB integer of an RGB(A) colour with components in [0, 1]."""
    c = np.clip(np.asarray(color, dtype=float)[:3], 0.0, 1.0)
    r, g, b = (int(round(255 * x)) for x in c)
    return (r << 16) | (g << 8) | b


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that records the scene instead of talking to a server.

    ``meshcat.Visualizer(window=RecordingWindow())`` accepts every scene command; :meth:`get_scene` (what
    ``Visualizer.static_html()`` calls) returns a self-contained HTML page (viewer JavaScript inline, no
    network access needed).
    """

    web_url = None

    def __init__(self, title: str = "tfs-kin"):
        self.tree = SceneTree()
        self.title = title

    def send(self, command) -> None:
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        blob = _packb(data)
        node = find_node(self.tree, path)
        kind = data["type"]
        if kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ModelError(f"a static MeshCat scene cannot record {kind!r} commands")

    def get_scene(self) -> str:
        commands = []
        for node in walk(self.tree):
            blobs = [node.object, *node.properties, node.transform, node.animation]
            commands.extend(create_command(b) for b in blobs if b is not None)
        viewer_js = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        return _HTML.format(title=self.title, viewer_js=viewer_js, commands="".join(commands))

    def open(self):  # pragma: no cover - nothing to open without a server
        return self

    def wait(self):  # pragma: no cover
        return "ok"

    def close(self) -> None:
        return None


def static_visualizer(title: str = "tfs-kin") -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` that records into a :class:`RecordingWindow` (no server, no network)."""
    return meshcat.Visualizer(window=RecordingWindow(title))


def _material(color: Sequence[float]) -> mg.MeshLambertMaterial:
    opacity = float(color[3]) if len(color) > 3 else 1.0
    return mg.MeshLambertMaterial(color=rgb_hex(color), opacity=opacity)


def _meshcat_geometry(obj: pin.GeometryObject):
    """(meshcat geometry, 4x4 correction) of a coal Box / Cylinder / Sphere; ModelError for other shapes."""
    geo = obj.geometry
    kind = type(geo).__name__
    if kind == "Box":
        return mg.Box(list(2.0 * np.asarray(geo.halfSide))), np.eye(4)
    if kind == "Cylinder":
        fix = np.eye(4)
        fix[:3, :3] = _CYLINDER_Y_TO_Z
        return mg.Cylinder(2.0 * float(geo.halfLength), float(geo.radius)), fix
    if kind == "Sphere":
        return mg.Sphere(float(geo.radius)), np.eye(4)
    raise ModelError(f"geometry {obj.name!r}: only boxes, cylinders and spheres are drawn, not {kind}")


@dataclass
class RobotScene:
    """A robot drawn in a MeshCat visualizer: call :meth:`display` to show a configuration.

    ``vis`` is the visualizer, ``prefix`` the scene node of the robot, ``joint_nodes`` maps the joint index of
    every joint that carries geometry to its node name.
    """

    robot: object
    vis: meshcat.Visualizer
    prefix: str
    joint_nodes: dict[int, str] = field(default_factory=dict)

    def joint_transforms(self, q) -> dict[str, np.ndarray]:
        """Node path (relative to the visualizer) -> 4x4 world transform of each joint node at ``q``."""
        model, data = self.robot.model, self.robot.data
        qa = finite_array(q, "q", (model.nq,))
        pin.forwardKinematics(model, data, qa)
        return {f"{self.prefix}/{name}": data.oMi[j].homogeneous for j, name in self.joint_nodes.items()}

    def display(self, q) -> None:
        """Show configuration ``q`` (nq,)."""
        for path, T in self.joint_transforms(q).items():
            self.vis[path].set_transform(T)


def add_robot(vis: meshcat.Visualizer, robot, prefix: str | None = None, q=None, color=None) -> RobotScene:
    """Draw ``robot``'s visual geometry (boxes, cylinders) into ``vis`` under ``prefix`` (default its name).

    Colours come from the URDF materials (``GeometryObject.meshColor``) unless ``color`` (RGB(A) in [0, 1])
    overrides them. The robot is shown at ``q`` (default ``robot.neutral()``). Returns a :class:`RobotScene`.
    """
    prefix = prefix or robot.name
    scene = RobotScene(robot, vis, prefix)
    for obj in robot.visual_model.geometryObjects:
        geometry, fix = _meshcat_geometry(obj)
        joint = int(obj.parentJoint)
        node = scene.joint_nodes.setdefault(joint, robot.model.names[joint])
        target = vis[f"{prefix}/{node}/{obj.name}"]
        target.set_object(geometry, _material(color if color is not None else obj.meshColor))
        target.set_transform(obj.placement.homogeneous @ fix)
    scene.display(robot.neutral() if q is None else q)
    return scene


# ---------------------------------------------------------------------------------------------------------
# extra objects: points and line segments (subject skeleton, target, beam)
# ---------------------------------------------------------------------------------------------------------
def _segment_transform(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(4x4 transform, scale (3,)) that maps a unit cylinder along y, centred at 0, onto segment a -> b."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (a + b)
    if length > 1e-12:
        # rotation taking +y to d/|d| (pin.Quaternion.FromTwoVectors, robust near antiparallel vectors)
        T[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d / length).matrix()
    return T, np.array([1.0, max(length, 1e-9), 1.0])


def add_points(vis: meshcat.Visualizer, name: str, points, color=(1.0, 0.8, 0.0), radius: float = 0.02) -> list[str]:
    """Draw points (n, 3) in m as spheres of ``radius`` under node ``name``; returns the node paths."""
    pts = finite_array(points, f"{name} points", (None, 3))
    paths = []
    for i, p in enumerate(pts):
        path = f"{name}/{i}"
        vis[path].set_object(mg.Sphere(radius), _material(color))
        T = np.eye(4)
        T[:3, 3] = p
        vis[path].set_transform(T)
        paths.append(path)
    return paths


def add_segments(
    vis: meshcat.Visualizer, name: str, starts, ends, color=(0.9, 0.9, 0.2), radius: float = 0.008
) -> list[str]:
    """Draw line segments starts[i] -> ends[i] ((k, 3) each, m) as thin cylinders; returns the node paths."""
    a = finite_array(starts, f"{name} starts", (None, 3))
    b = finite_array(ends, f"{name} ends", (a.shape[0], 3))
    paths = []
    for i in range(a.shape[0]):
        path = f"{name}/{i}"
        vis[path].set_object(mg.Cylinder(1.0, radius), _material(color))
        T, scale = _segment_transform(a[i], b[i])
        vis[path].set_transform(T)
        vis[path].set_property("scale", scale.tolist())
        paths.append(path)
    return paths


def add_polyline(
    vis: meshcat.Visualizer, name: str, points, color=(0.9, 0.9, 0.2), radius: float = 0.008, closed=False
) -> list[str]:
    """Draw a polyline through ``points`` (m, 3) (closed: back to the first point); returns the node paths."""
    pts = finite_array(points, f"{name} points", (None, 3))
    if pts.shape[0] < 2:
        raise InputError(f"{name}: a polyline needs at least 2 points, got {pts.shape[0]}")
    ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
    starts = pts if closed else pts[:-1]
    return add_segments(vis, name, starts, ends, color, radius)


def add_frame_axes(vis: meshcat.Visualizer, name: str, placement, length: float = 0.15) -> None:
    """Draw a frame triad (x red, y green, z blue) of ``placement`` (pin.SE3 or 4x4)."""
    T = placement.homogeneous if isinstance(placement, pin.SE3) else finite_array(placement, name, (4, 4))
    o = T[:3, 3]
    for k, c in enumerate(((1.0, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.3, 1.0))):
        add_segments(vis, f"{name}/{'xyz'[k]}", [o], [o + length * T[:3, k]], c, 0.1 * length)


def set_camera(vis: meshcat.Visualizer, position, target=(0.0, 0.0, 0.0)) -> None:
    """Place the default camera at ``position`` (world, z up, m) looking at ``target``."""
    p = finite_array(position, "camera position", (3,))
    t = finite_array(target, "camera target", (3,))
    # MeshCat's camera lives in a y-up frame: (x, y, z)_world -> (x, z, -y)_camera
    vis["/Cameras/default/rotated/<object>"].set_property("position", [p[0] - t[0], p[2] - t[2], -(p[1] - t[1])])
    T = np.eye(4)
    T[:3, 3] = t
    vis["/Cameras/default"].set_transform(T)

"""One generated URDF: the Franka Panda with its gripper replaced by the compliant finger.

The Panda comes from the installed ``example-robot-data``; its ``package://``
mesh URIs are resolved to absolute paths of that installation when the file is
generated, so nothing machine-specific is committed and both pybullet and
Pinocchio load the same file. The gripper (``panda_hand``, its TCP frame and
the two fingers) is removed; the finger's proximal link is fixed to the
flange ``panda_link8``.

Generated files live in a cache directory (``$SPACE_SWEEPING_CACHE``, else
``$XDG_CACHE_HOME/space-sweeping``, else ``~/.cache/space-sweeping``), named by
a hash of the finger description and the Panda's source, and are written
atomically, so concurrent processes can share them.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robots.exceptions import RobotsError
from robots.finger import FingerSpec
from robots.shapes import Box, Capsule, Cylinder, Mesh, Shape, Sphere

#: Arm joints in chain order, as named in the URDF.
ARM_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
#: Rigid arm links (with collision geometry), base first.
ARM_LINKS: tuple[str, ...] = tuple(f"panda_link{i}" for i in range(8))
#: The flange the finger is mounted on.
FLANGE_LINK = "panda_link8"
#: Massless-in-spirit link between the two compliant axes (no geometry).
KNUCKLE_LINK = "finger_knuckle"

_PANDA_URDF = "panda_description/urdf/panda.urdf"
_REMOVED_LINKS = {"panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"}
_GENERATOR_VERSION = 1


class UrdfError(RobotsError):
    """The robot description could not be found or generated."""


def panda_source_urdf() -> Path:
    """Path of the installed example-robot-data Panda URDF (with gripper)."""
    try:
        import example_robot_data
    except ImportError as exc:  # pragma: no cover - dependency of the project
        raise UrdfError("example-robot-data is not installed (pip install example-robot-data)") \
            from exc
    path = Path(example_robot_data.getModelPath(_PANDA_URDF)) / _PANDA_URDF
    if not path.is_file():
        raise UrdfError(f"example-robot-data has no Panda URDF at {path}")
    return path


def cache_dir() -> Path:
    """Directory for generated files (created on demand)."""
    env = os.environ.get("SPACE_SWEEPING_CACHE")
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "space-sweeping"
    base.mkdir(parents=True, exist_ok=True)
    return base


def panda_finger_urdf(spec: FingerSpec | None = None, directory: Path | None = None) -> Path:
    """Generate (or reuse) the Panda + finger URDF and return its path.

    Args:
        spec: the finger; default :class:`FingerSpec`.
        directory: where to write; default :func:`cache_dir`.

    """
    spec = FingerSpec() if spec is None else spec
    source = panda_source_urdf()
    key = json.dumps(
        {"v": _GENERATOR_VERSION, "src": str(source), "finger": spec.describe()}, sort_keys=True
    )
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    out_dir = cache_dir() if directory is None else Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"panda_finger_{digest}.urdf"
    if path.is_file():
        return path
    text = _build(spec, source, out_dir, digest)
    _atomic_write(path, text)
    return path


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def package_root(source: Path) -> Path:
    """The folder that holds the packages a ``package://PKG/...`` URI of ``source`` names.

    example-robot-data installs its URDFs at ``<share>/example-robot-data/robots/<robot>/urdf/``;
    a URI ``package://PKG/REL`` is the file ``<share>/PKG/REL``. Pinocchio is given this
    folder as its package directory, so both read the same files.
    """
    return source.parents[4]


def resolve_uri(uri: str, source: Path) -> Path:
    """Absolute path of a mesh URI (``package://PKG/REL`` or relative) of the URDF ``source``.

    Raises:
        UrdfError: the URI does not name an existing file.
    """
    if uri.startswith("package://"):
        pkg, _, rel = uri[len("package://") :].partition("/")
        resolved = package_root(source) / pkg / rel
    else:
        resolved = (source.parent / uri).resolve()
    if not resolved.is_file():
        raise UrdfError(f"mesh {uri!r} of {source} does not resolve to a file ({resolved})")
    return resolved


def _build(spec: FingerSpec, source: Path, out_dir: Path, digest: str) -> str:
    try:
        tree = ET.parse(source)
    except ET.ParseError as exc:
        raise UrdfError(f"cannot parse {source}: {exc}") from exc
    robot = tree.getroot()
    robot.set("name", "panda_finger")
    for elem in list(robot):
        if elem.tag == "link" and elem.get("name") in _REMOVED_LINKS:
            robot.remove(elem)
        elif elem.tag == "joint":
            child = elem.find("child")
            if child is not None and child.get("link") in _REMOVED_LINKS:
                robot.remove(elem)
    for mesh in robot.iter("mesh"):
        mesh.set("filename", str(resolve_uri(mesh.get("filename", ""), source)))

    prox, dist = spec.PROXIMAL, spec.DISTAL
    robot.append(_link(prox, spec.proximal, spec.proximal_pose, spec.proximal_mass,
                       out_dir, f"{digest}_proximal"))
    robot.append(_fixed_joint("finger_mount", FLANGE_LINK, prox))
    knuckle = ET.Element("link", name=KNUCKLE_LINK)
    knuckle.append(_inertial(np.zeros(3), 1e-4, np.eye(3) * 1e-9))
    robot.append(knuckle)
    robot.append(_revolute(spec.JOINTS[0], prox, KNUCKLE_LINK, spec.joint_offset, (1, 0, 0),
                           spec.joint_limits[0]))
    robot.append(_link(dist, spec.distal, spec.distal_pose, spec.distal_mass,
                       out_dir, f"{digest}_distal"))
    robot.append(_revolute(spec.JOINTS[1], KNUCKLE_LINK, dist, (0, 0, 0), (0, 1, 0),
                           spec.joint_limits[1]))
    ET.indent(tree)
    header = "<?xml version=\"1.0\" ?>\n<!-- Generated by robots.urdf; do not edit. -->\n"
    return header + ET.tostring(robot, encoding="unicode") + "\n"


def _fmt(values: NDArray | tuple[float, ...]) -> str:
    return " ".join(f"{float(v):.17g}" for v in values)


def _rpy(R: NDArray) -> NDArray[np.float64]:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    pitch = np.arcsin(-np.clip(R[2, 0], -1.0, 1.0))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        roll = np.arctan2(R[2, 1], R[2, 2])
        yaw = np.arctan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = np.arctan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])


def _origin(T: NDArray) -> ET.Element:
    return ET.Element("origin", xyz=_fmt(T[:3, 3]), rpy=_fmt(_rpy(T[:3, :3])))


def _inertial(com: NDArray, mass: float, inertia: NDArray) -> ET.Element:
    el = ET.Element("inertial")
    el.append(ET.Element("origin", xyz=_fmt(com), rpy="0 0 0"))
    el.append(ET.Element("mass", value=f"{mass:.17g}"))
    names = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
             "izz": (2, 2)}
    el.append(ET.Element("inertia", {k: f"{inertia[i, j]:.17g}" for k, (i, j) in names.items()}))
    return el


def _geometry(shape: Shape, out_dir: Path, stem: str) -> ET.Element:
    geom = ET.Element("geometry")
    if isinstance(shape, Box):
        geom.append(ET.Element("box", size=_fmt(shape.size)))
    elif isinstance(shape, Cylinder):
        geom.append(ET.Element("cylinder", radius=f"{shape.radius:.17g}",
                               length=f"{shape.height:.17g}"))
    elif isinstance(shape, Sphere):
        geom.append(ET.Element("sphere", radius=f"{shape.radius:.17g}"))
    elif isinstance(shape, Capsule):
        geom.append(ET.Element("capsule", radius=f"{shape.radius:.17g}",
                               length=f"{shape.length:.17g}"))
    elif isinstance(shape, Mesh):
        tm = shape.to_trimesh()
        if not tm.is_convex:
            raise UrdfError(
                f"finger link mesh {shape.source or stem} is not convex: a moving link collides "
                "as its convex hull in pybullet, which would disagree with the sweeper"
            )
        mesh_path = out_dir / f"finger_{stem}.obj"
        tm.export(mesh_path)
        geom.append(ET.Element("mesh", filename=str(mesh_path)))
    else:
        raise UrdfError(f"finger link shape {type(shape).__name__} has no URDF form")
    return geom


def _link(name: str, shape: Shape, pose: NDArray, mass: float, out_dir: Path,
          stem: str) -> ET.Element:
    link = ET.Element("link", name=name)
    tm = shape.to_trimesh()
    R = pose[:3, :3]
    com = pose[:3, :3] @ np.asarray(tm.center_mass) + pose[:3, 3]
    inertia = R @ (np.asarray(tm.moment_inertia) * (mass / tm.mass)) @ R.T
    if isinstance(shape, Box):  # exact, rather than trimesh's triangulated estimate
        sx, sy, sz = shape.size
        inertia = R @ np.diag([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2]) * mass / 12 @ R.T
        com = pose[:3, 3].copy()
    link.append(_inertial(com, mass, inertia))
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        el.append(_origin(pose))
        el.append(_geometry(shape, out_dir, stem))
        if tag == "visual":
            mat = ET.SubElement(el, "material", name=f"{name}_color")
            ET.SubElement(mat, "color", rgba="0.9 0.5 0.1 1" if "distal" in name else
                          "0.3 0.3 0.3 1")
    return link


def _fixed_joint(name: str, parent: str, child: str) -> ET.Element:
    j = ET.Element("joint", name=name, type="fixed")
    j.append(ET.Element("origin", xyz="0 0 0", rpy="0 0 0"))
    j.append(ET.Element("parent", link=parent))
    j.append(ET.Element("child", link=child))
    return j


def _revolute(name: str, parent: str, child: str, xyz: tuple[float, ...],
              axis: tuple[float, ...], limits: tuple[float, float]) -> ET.Element:
    j = ET.Element("joint", name=name, type="revolute")
    j.append(ET.Element("origin", xyz=_fmt(xyz), rpy="0 0 0"))
    j.append(ET.Element("parent", link=parent))
    j.append(ET.Element("child", link=child))
    j.append(ET.Element("axis", xyz=_fmt(axis)))
    # Effort and velocity bounds are generous: the joint is passive (motors off in sim).
    j.append(ET.Element("limit", lower=f"{limits[0]:.17g}", upper=f"{limits[1]:.17g}",
                        effort="10", velocity="100"))
    return j

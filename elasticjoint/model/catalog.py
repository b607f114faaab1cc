"""Catalogue of the robots elasticjoint knows by name.

Each entry says where the robot's URDF is, which directories resolve its
``package://`` mesh URIs, where its elastic-parameter sidecar (TOML, see
:mod:`elasticjoint.model.sidecar`) lives, which joints stay active and which are
locked, and which frames serve as base and default tool tip.

Two sources of files:

* ``elbow3r`` is bundled: its URDF and TOML live in this repository's
  ``robots/`` directory, installed as the package ``elasticjoint.robots``
  (:func:`robots_directory`).
* ``panda``, ``ur5`` and ``xarm7`` use the URDFs and meshes of the
  ``example-robot-data`` distribution (PyPI ``example-robot-data``, which
  installs them under ``cmeel.prefix/share/example-robot-data/robots``; a
  conda or robotpkg install under ``<prefix>/share/example-robot-data`` is
  found as well). Their sidecars are bundled in ``robots/``.

Any other arm loads from its files: ``load_robot("my_arm.toml")`` (a sidecar
naming its URDF), ``load_robot("my_arm.urdf")`` (with ``my_arm.toml`` beside
it) or :meth:`ElasticRobot.from_urdf(path, sidecar=..., package_dirs=...)
<elasticjoint.model.robot.ElasticRobot.from_urdf>`. For instance the Kinova Jaco 2 of
example-robot-data (``kinova_description/robots/kinova.urdf``, three URDF
``continuous`` joints) with ``continuous_joints="revolute"``.

The URDFs of example-robot-data name meshes as
``package://example-robot-data/robots/<pkg>_description/meshes/...``. Pinocchio
resolves ``package://X/rest`` by trying ``<dir>/X/rest`` for each ``dir`` in
``package_dirs``, so the ``share`` directory (the parent of
``example-robot-data``) resolves them; the ``robots`` directory is passed as
well so that the ROS-style form ``package://<pkg>_description/...`` resolves
too. :meth:`RobotDescription.filename_handler` gives the same resolution to
``yourdfpy``.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType

from ..errors import ModelError

__all__ = ["RobotDescription", "available_robots", "describe_robot"]

_ERD = "example-robot-data"
_ERD_INSTALL_HINT = (
    "install it with `pip install example-robot-data` "
    "(or `conda install -c conda-forge example-robot-data`)"
)


@dataclass(frozen=True)
class RobotDescription:
    """Where a robot's files are and how its model is to be reduced.

    Attributes:
        name: the catalogue name (``"panda"``...).
        urdf_path: absolute path of the URDF file.
        package_dirs: directories that resolve the URDF's ``package://`` URIs
            (pass them to Pinocchio's ``buildGeomFromUrdf`` or
            ``RobotWrapper.BuildFromURDF``).
        sidecar_path: the elastic-parameters TOML file, or None.
        arm_joints: the joints that stay active, in chain order (base to tip).
        locked_joints: joint name -> position at which it is locked
            [rad or m], to be removed with ``pinocchio.buildReducedModel``.
        tip_frame: the frame used as tool tip by default.
        base_frame: the frame of the robot's base (its mounting).
    """

    name: str
    urdf_path: Path
    package_dirs: tuple[str, ...]
    sidecar_path: Path | None
    arm_joints: tuple[str, ...]
    locked_joints: Mapping[str, float] = field(hash=False)
    tip_frame: str
    base_frame: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "urdf_path", Path(self.urdf_path))
        object.__setattr__(self, "package_dirs", tuple(str(d) for d in self.package_dirs))
        if self.sidecar_path is not None:
            object.__setattr__(self, "sidecar_path", Path(self.sidecar_path))
        object.__setattr__(self, "arm_joints", tuple(self.arm_joints))
        object.__setattr__(
            self,
            "locked_joints",
            MappingProxyType({str(k): float(v) for k, v in dict(self.locked_joints).items()}),
        )

    def filename_handler(self) -> Callable[..., str]:
        """A ``yourdfpy`` filename handler resolving this robot's mesh URIs.

        Use as ``yourdfpy.URDF.load(str(d.urdf_path),
        filename_handler=d.filename_handler())``.
        """
        return make_filename_handler(self.package_dirs, self.urdf_path.parent)

    def resolve(self, uri: str) -> Path:
        """The file a URI of this robot's URDF names (see :func:`resolve_resource`)."""
        return resolve_resource(uri, self.package_dirs, self.urdf_path.parent)


@dataclass(frozen=True)
class _Entry:
    source: str  # "bundled" or "example-robot-data"
    urdf: str  # bundled: file name in robots/; erd: path below .../robots/
    sidecar: str | None  # file name in robots/
    arm_joints: tuple[str, ...]
    locked_joints: tuple[tuple[str, float], ...]
    tip_frame: str
    base_frame: str


_CATALOG: dict[str, _Entry] = {
    "elbow3r": _Entry(
        source="bundled",
        urdf="elbow3r.urdf",
        sidecar="elbow3r.toml",
        arm_joints=("joint1", "joint2", "joint3"),
        locked_joints=(),
        tip_frame="tool_tip",
        base_frame="base_link",
    ),
    "panda": _Entry(
        source=_ERD,
        urdf="panda_description/urdf/panda.urdf",
        sidecar="panda.toml",
        arm_joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
        locked_joints=(("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)),
        tip_frame="panda_hand_tcp",
        base_frame="panda_link0",
    ),
    "ur5": _Entry(
        source=_ERD,
        urdf="ur_description/urdf/ur5_robot.urdf",
        sidecar="ur5.toml",
        arm_joints=(
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint",
        ),
        locked_joints=(),
        tip_frame="tool0",
        base_frame="base_link",
    ),
    "xarm7": _Entry(
        source=_ERD,
        urdf="xarm_description/urdf/xarm7.urdf",
        sidecar="xarm7.toml",
        arm_joints=tuple(f"joint{i}" for i in range(1, 8)),
        locked_joints=(),
        tip_frame="link_eef",
        base_frame="link_base",
    ),
}


def available_robots() -> tuple[str, ...]:
    """The names :func:`describe_robot` accepts, sorted."""
    return tuple(sorted(_CATALOG))


def robots_directory() -> Path:
    """The directory of the bundled robot files (URDF and TOML sidecars).

    It is the package ``elasticjoint.robots`` when installed (``robots/``
    inside the installed package), else the ``robots/`` directory of a source
    checkout (an editable install).
    """
    package = Path(__file__).resolve().parent.parent  # elasticjoint/
    candidates = [package / "robots"]
    try:  # a namespace package: its __path__ lists its directories
        import elasticjoint.robots as bundled

        candidates += [Path(p) for p in getattr(bundled, "__path__", ())]
    except ImportError:
        pass
    candidates.append(package.parent / "robots")  # the checkout's robots/ beside the package
    for path in candidates:
        if (path / "elbow3r.urdf").is_file():
            return path
    return candidates[-1]


@lru_cache(maxsize=1)
def _erd_robots_dir_cached() -> Path | None:
    marker = "share/example-robot-data/robots/"
    try:
        dist = importlib.metadata.distribution(_ERD)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        for f in dist.files or ():
            posix = f.as_posix()
            i = posix.find(marker)
            if i >= 0 and posix.endswith(".urdf"):
                robots = Path(str(dist.locate_file(posix[: i + len(marker)])))
                if robots.is_dir():
                    return robots.resolve()
    # conda-forge / robotpkg layout: <prefix>/share/example-robot-data/robots
    for prefix in dict.fromkeys((sys.prefix, os.environ.get("CONDA_PREFIX", ""))):
        if prefix:
            robots = Path(prefix) / "share" / "example-robot-data" / "robots"
            if robots.is_dir():
                return robots.resolve()
    return None


def example_robot_data_directory() -> Path:
    """The ``robots`` directory of the installed example-robot-data.

    Raises:
        ModelError: the package is not installed (the message says how).
    """
    robots = _erd_robots_dir_cached()
    if robots is None:
        raise ModelError(
            f"the {_ERD} robot files are not installed: {_ERD_INSTALL_HINT}", source=_ERD
        )
    return robots


def describe_robot(name: str) -> RobotDescription:
    """The description of a catalogued robot.

    Raises:
        ModelError: the name is unknown (the message lists the available
            names), or the robot's files are missing (the message says what to
            install).
    """
    entry = _CATALOG.get(name) if isinstance(name, str) else None
    if entry is None:
        raise ModelError(
            f"unknown robot {name!r}; available robots: {', '.join(available_robots())}",
            source=name,
        )
    bundled = robots_directory()
    sidecar = bundled / entry.sidecar if entry.sidecar is not None else None
    if entry.source == "bundled":
        urdf = bundled / entry.urdf
        package_dirs: tuple[str, ...] = (str(bundled),)
        if not urdf.is_file():
            raise ModelError(
                f"robot {name!r}: bundled URDF {urdf} is missing; reinstall elasticjoint",
                source=str(urdf),
            )
    else:
        try:
            robots = example_robot_data_directory()
        except ModelError as exc:
            raise ModelError(
                f"robot {name!r} needs the {_ERD} package, which is not installed: "
                f"{_ERD_INSTALL_HINT}",
                source=name,
            ) from exc
        urdf = robots / entry.urdf
        if not urdf.is_file():
            raise ModelError(
                f"robot {name!r}: {urdf} is missing from the installed {_ERD}; "
                f"install a version that ships it (`pip install -U example-robot-data`)",
                source=str(urdf),
            )
        # share/ resolves package://example-robot-data/robots/..., robots/
        # resolves package://<pkg>_description/...
        package_dirs = (str(robots.parent.parent), str(robots))
    return RobotDescription(
        name=name,
        urdf_path=urdf,
        package_dirs=package_dirs,
        sidecar_path=sidecar,
        arm_joints=entry.arm_joints,
        locked_joints=dict(entry.locked_joints),
        tip_frame=entry.tip_frame,
        base_frame=entry.base_frame,
    )


def resolve_resource(
    uri: str, package_dirs: Iterable[str | os.PathLike[str]] = (), base_dir: str | Path = "."
) -> Path:
    """The file a URDF resource URI names.

    ``package://X/rest`` is looked for as ``<dir>/X/rest`` for each ``dir`` in
    ``package_dirs`` (as Pinocchio does), then as ``<dir>/rest``;
    ``file://`` URIs and absolute paths are taken as they are; relative paths
    are relative to ``base_dir`` (the URDF's directory).

    Raises:
        ModelError: a ``package://`` URI no directory resolves (the message
            lists the directories tried).
    """
    dirs = [Path(d) for d in package_dirs]
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        candidates = [d / rest for d in dirs]
        pkg, _, sub = rest.partition("/")
        if sub:
            candidates += [d / sub for d in dirs if d.name == pkg]
        for c in candidates:
            if c.exists():
                return c
        tried = ", ".join(str(d) for d in dirs) or "(none)"
        raise ModelError(f"cannot resolve {uri!r}; package_dirs tried: {tried}", source=uri)
    if uri.startswith("file://"):
        return Path(uri[len("file://") :])
    p = Path(uri)
    return p if p.is_absolute() else Path(base_dir) / p


def make_filename_handler(
    package_dirs: Iterable[str | os.PathLike[str]], base_dir: str | Path = "."
) -> Callable[..., str]:
    """A ``yourdfpy`` filename handler (``f(fname) -> str``) using
    :func:`resolve_resource`. An unresolvable URI is returned unchanged, so
    that yourdfpy reports the missing mesh itself."""
    dirs = tuple(str(d) for d in package_dirs)
    base = str(base_dir)

    def handler(fname: str) -> str:
        try:
            return str(resolve_resource(fname, dirs, base))
        except ModelError:
            return fname

    return handler

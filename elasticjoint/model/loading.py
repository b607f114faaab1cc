"""Loading a robot by catalogue name or from files: :func:`load_robot`."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

from ..errors import ModelError, ParameterError
from .robot import ElasticRobot

__all__ = ["load_robot"]


def load_robot(name: str | Path, **overrides: Any) -> ElasticRobot:
    """Load a robot by catalogue name, or from a sidecar TOML or URDF file.

    * A name: ``"elbow3r"`` is the report's 3R elbow (B = diag(0.45, 0.3037,
      0.1199) kg m^2, K_J = 9000 Nm/rad, D_v = 0.8 Nms/rad, gravity 9.81 m/s^2
      along -z); ``"panda"``, ``"ur5"`` and ``"xarm7"`` are arms shipped by
      example-robot-data with bundled sidecars (see
      :func:`elasticjoint.model.catalog.available_robots`; the Panda's fingers are
      locked closed).
    * A path to a sidecar TOML (``*.toml``): its ``[robot] urdf`` (relative to
      the TOML, absolute, or ``package://``, resolved through ``package_dirs``
      and the example-robot-data directories) and its per-joint parameters.
    * A path to a URDF (``*.urdf``): with the sidecar ``<stem>.toml`` beside
      it, or the parameters given as keyword arguments.

    Keyword arguments override the sidecar's values, with the names of
    :meth:`ElasticRobot.from_urdf`, e.g. ``load_robot("panda",
    motor_friction=None, joint_damping=0.0)``.

    Raises:
        ModelError: the name is unknown and is not a file (the message lists the
            available robots), or the files do not match (see ``from_urdf``).
    """
    from .catalog import available_robots, describe_robot, example_robot_data_directory

    allowed = set(inspect.signature(ElasticRobot.from_urdf).parameters) - {"path", "cls"}
    unknown = sorted(set(overrides) - allowed)
    if unknown:
        raise ParameterError(
            "load_robot", unknown, f"unknown keyword(s); the parameters of ElasticRobot.from_urdf: {sorted(allowed)}"
        )

    as_path = Path(name).expanduser() if isinstance(name, (str, Path)) else None
    is_file_like = as_path is not None and (
        isinstance(name, Path) or as_path.suffix.lower() in (".toml", ".urdf") or as_path.is_file()
    )
    if is_file_like and (not isinstance(name, str) or name not in available_robots()):
        assert as_path is not None
        if not as_path.is_file():
            raise ModelError(
                f"robot file not found: {str(as_path)!r} (a robot is a catalogue name, one of "
                f"{', '.join(available_robots())}, or a path to a sidecar .toml or a .urdf)",
                str(as_path),
            )
        if as_path.suffix.lower() == ".toml":
            from .sidecar import load_sidecar

            side = load_sidecar(as_path)
            dirs = [str(d) for d in overrides.pop("package_dirs", ())]
            dirs.append(str(side.path.parent))
            try:
                erd = example_robot_data_directory()
                dirs += [str(erd.parent.parent), str(erd)]
            except ModelError:
                pass
            urdf = side.urdf_path(dirs)
            kwargs: dict[str, Any] = {"package_dirs": tuple(dirs), "name": side.path.stem, "sidecar": side}
            kwargs.update(overrides)
            return ElasticRobot.from_urdf(urdf, **kwargs)
        return ElasticRobot.from_urdf(as_path, **{"name": as_path.stem, **overrides})

    if not isinstance(name, str) or name not in available_robots():
        raise ModelError(
            f"unknown robot {name!r}; available robots: {', '.join(available_robots())} "
            "(or pass the path of a sidecar .toml or of a .urdf file)",
            source=name,
        )
    desc = describe_robot(name)
    kwargs = {
        "tip_frame": desc.tip_frame,
        "locked_joints": dict(desc.locked_joints),
        "package_dirs": desc.package_dirs,
        "name": desc.name,
    }
    if desc.sidecar_path is not None:
        kwargs["sidecar"] = desc.sidecar_path
    kwargs.update(overrides)
    return ElasticRobot.from_urdf(desc.urdf_path, **kwargs)

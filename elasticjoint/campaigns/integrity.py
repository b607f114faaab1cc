"""What keeps a campaign's directory one campaign: a lock, the record of what it depends on, checked chunks.

* :func:`campaign_lock`: one process at a time writes a campaign directory. The lock is an
  exclusive ``flock`` on ``DIR/.campaign/lock``, held while :func:`~.runner.run_campaign` runs;
  a second process fails at once, naming the directory and the pid the lock file records. The
  kernel releases the lock of a process that dies (killed, crashed), so a lock left behind
  never blocks. (On a network file system ``flock`` is only as good as the server's locks.)
* :func:`campaign_record`: what a campaign's numbers depend on, kept in ``DIR/campaign.json``:
  the settings, the package's and Pinocchio's versions, the calibration file's content, and
  the robot's identity (:func:`robot_identity`: the SHA-256 of its URDF text, its sidecar's
  text, its collision meshes and its Pinocchio model, and its effective elastic parameters).
  :func:`record_changes` names what differs between two records (``before -> after``); a
  resume with anything changed is refused.
* :func:`write_checked` / :func:`read_checked`: every chunk file is written atomically with a
  SHA-256 beside it (``.NAME.sha256``, the format of ``sha256sum``); a chunk whose bytes do
  not match is refused, naming the file, before it is read as numbers.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import os
import socket
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError, ParameterError

__all__ = [
    "LOCK_FILE",
    "campaign_lock",
    "campaign_record",
    "robot_identity",
    "record_changes",
    "write_checked",
    "read_checked",
    "checksum_path",
]

#: The lock file, relative to the campaign's directory.
LOCK_FILE = Path(".campaign") / "lock"


# ------------------------------------------------------------------ the lock
def _holder(fd: int) -> str:
    """Who holds the lock, as its lock file says."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode("utf-8"))
        return f"pid {int(info['pid'])} on host {info.get('host', '?')}, since {info.get('since', '?')}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process whose pid the lock file does not record yet"


@contextmanager
def campaign_lock(out: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the campaign directory ``out`` for this process (created if missing); yield the lock file.

    Raises:
        ParameterError: another process holds it (the message names the directory and its pid).
    """
    out = Path(out)
    path = out / LOCK_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            _lock(fd)
        except OSError as exc:
            raise ParameterError(
                "out", str(out),
                f"is being written by another campaign process ({_holder(fd)}; lock {str(path)!r}): "
                "wait for it to finish, or give another directory",
            ) from exc
        stamp = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": stamp}) + "\n").encode())
        yield path
    finally:
        os.close(fd)  # releases the lock (the kernel does it too when the process dies)


def _lock(fd: int) -> None:
    """An exclusive lock on ``fd``, without waiting; OSError if another open file holds it."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        import msvcrt

        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        return
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


# ------------------------------------------------------------------ what a campaign depends on
def _sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _sha256_file(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _plain(value: Any) -> Any:
    """Plain JSON data of a parameter: numbers, lists, dicts; a friction model as its type and fields."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__,
                **{f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}}
    if isinstance(value, np.ndarray):
        return [_plain(x) for x in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_plain(x) for x in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else str(float(value))  # "inf": campaign.json stays JSON
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    return value


def _collision_meshes(robot: Any) -> dict[str, str]:
    """path -> SHA-256 of the mesh files of the robot's collision geometry (where contacts are drawn)."""
    import pinocchio as pin

    if robot.urdf_path is None:
        return {}
    try:
        geom = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.GeometryType.COLLISION,
                                     package_dirs=list(robot.package_dirs) or None)
    except (RuntimeError, ValueError):  # the surfaces' own loader says what is wrong, later
        return {}
    files = sorted({str(g.meshPath) for g in geom.geometryObjects if g.meshPath and Path(g.meshPath).is_file()})
    return {f: _sha256_file(f) for f in files}


def robot_identity(robot: Any) -> dict[str, Any]:
    """What the robot is made of: its files' content and its effective parameters, with their digest.

    Keys: ``name``; ``urdf`` and ``sidecar`` (``{"path", "sha256"}`` of the file's text, or None);
    ``collision_meshes`` (path -> SHA-256); ``model_sha256`` (of Pinocchio's ``model.saveToString()``:
    inertias, limits, gravity as loaded); ``parameters`` (motor inertia ``B``, stiffness ``K_J``,
    damping ``D_J``, motor and link friction, torque and effort limits, gravity, tip frame, locked
    joints, joint names); ``sha256``: the digest of all of it but the paths.
    """
    files = {}
    for key, path in (("urdf", robot.urdf_path), ("sidecar", robot.sidecar_path)):
        files[key] = None if path is None else {"path": str(path), "sha256": _sha256_file(path)}
    params = {
        "joint_names": list(robot.joint_names),
        "motor_inertia": _plain(robot.motor_inertia),
        "joint_stiffness": _plain(robot.joint_stiffness),
        "joint_damping": _plain(robot.joint_damping),
        "motor_friction": _plain(robot.motor_friction),
        "link_friction": _plain(robot.link_friction),
        "torque_limit": None if robot.torque_limit is None else _plain(robot.torque_limit),
        "effort_limit": _plain(np.asarray(robot.model.effortLimit, dtype=float)),
        "gravity": _plain(np.asarray(robot.model.gravity.linear, dtype=float)),
        "tip_frame": robot.tip_frame,
        "locked_joints": _plain(robot.locked_joints),
    }
    meshes = _collision_meshes(robot)
    out: dict[str, Any] = {
        "name": robot.name,
        **files,
        "collision_meshes": meshes,
        "model_sha256": _sha256_bytes(robot.model.saveToString().encode("utf-8")),
        "parameters": json.loads(json.dumps(params)),
    }
    content = {
        "name": out["name"],
        "urdf": files["urdf"] and files["urdf"]["sha256"],
        "sidecar": files["sidecar"] and files["sidecar"]["sha256"],
        "collision_meshes": sorted(meshes.values()),
        "model_sha256": out["model_sha256"],
        "parameters": out["parameters"],
    }
    out["sha256"] = _sha256_bytes(json.dumps(content, sort_keys=True).encode("utf-8"))
    return out


def _version(package: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:  # pragma: no cover - run from a source tree that is not installed
        return "unknown"


def campaign_record(config: Any, calibration_file: str | None, robot: dict[str, Any]) -> dict[str, Any]:
    """``campaign.json``: the settings and what the numbers depend on (see the module docstring);
    ``robot`` is the robot's :func:`robot_identity`."""
    import pinocchio as pin

    return {
        "config": config.to_dict(),
        "calibration_file": calibration_file,
        "depends": {
            "elasticjoint": _version("elasticjoint"),
            "pinocchio": str(pin.__version__),
            "calibration_sha256": None if calibration_file is None else _sha256_file(calibration_file),
            "robot": robot,
        },
    }


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list) and all(isinstance(x, (int, float)) for x in value):
        return "[" + ", ".join(_short(x) for x in value) + "]"
    if isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value):
        return value[:12]  # a SHA-256
    return json.dumps(value) if isinstance(value, (dict, list)) else repr(value) if isinstance(value, str) else str(value)


def record_changes(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """What differs between two ``campaign.json`` records, one ``what: before -> after`` line each."""
    out: list[str] = []
    oc, nc = old.get("config") or {}, new.get("config") or {}
    for k in [*nc, *(k for k in oc if k not in nc)]:
        if oc.get(k) != nc.get(k):
            out.append(f"setting {k}: {_short(oc.get(k))} -> {_short(nc.get(k))}")
    if old.get("calibration_file") != new.get("calibration_file"):
        out.append(f"calibration file: {_short(old.get('calibration_file'))} -> {_short(new.get('calibration_file'))}")
    od, nd = old.get("depends"), new.get("depends") or {}
    if od is None:
        out.append("what it depends on: not recorded (a campaign.json written before the robot's content "
                   "was recorded) -> recorded")
        return out
    for k in ("elasticjoint", "pinocchio"):
        if od.get(k) != nd.get(k):
            out.append(f"{k} version: {od.get(k)} -> {nd.get(k)}")
    if od.get("calibration_sha256") != nd.get("calibration_sha256") and old.get("calibration_file") == new.get("calibration_file"):
        out.append(f"calibration file {new.get('calibration_file')!r} content (sha256): "
                   f"{_short(od.get('calibration_sha256'))} -> {_short(nd.get('calibration_sha256'))}")
    orb, nrb = od.get("robot") or {}, nd.get("robot") or {}
    if orb.get("name") != nrb.get("name"):
        out.append(f"robot name: {_short(orb.get('name'))} -> {_short(nrb.get('name'))}")
    for k, what in (("urdf", "URDF"), ("sidecar", "sidecar")):
        a, b = orb.get(k) or {}, nrb.get(k) or {}
        if a.get("sha256") != b.get("sha256"):
            out.append(f"robot {what} {b.get('path') or a.get('path')!r} content (sha256): "
                       f"{_short(a.get('sha256'))} -> {_short(b.get('sha256'))}")
    om, nm = orb.get("collision_meshes") or {}, nrb.get("collision_meshes") or {}
    if sorted(om.values()) != sorted(nm.values()):
        for path in sorted(set(om) | set(nm)):
            if om.get(path) != nm.get(path):
                out.append(f"robot collision mesh {path!r} (sha256): {_short(om.get(path))} -> {_short(nm.get(path))}")
    op, np_ = orb.get("parameters") or {}, nrb.get("parameters") or {}
    for k in sorted(set(op) | set(np_)):
        if op.get(k) != np_.get(k):
            out.append(f"robot {k}: {_short(op.get(k))} -> {_short(np_.get(k))}")
    if orb.get("model_sha256") != nrb.get("model_sha256"):
        out.append(f"robot Pinocchio model (model.saveToString(), sha256): "
                   f"{_short(orb.get('model_sha256'))} -> {_short(nrb.get('model_sha256'))}")
    if not out and orb.get("sha256") != nrb.get("sha256"):
        out.append(f"robot content (sha256): {_short(orb.get('sha256'))} -> {_short(nrb.get('sha256'))}")
    return out


# ------------------------------------------------------------------ checked chunk files
def checksum_path(path: str | os.PathLike[str]) -> Path:
    """The checksum file of a chunk: ``.NAME.sha256`` beside it (hidden: a Parquet dataset skips it)."""
    p = Path(path)
    return p.with_name(f".{p.name}.sha256")


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp")


def write_checked(path: str | os.PathLike[str], write: Callable[[Path], None]) -> None:
    """Write ``path`` atomically (``write`` fills a temporary file, renamed into place) with its checksum.

    The checksum lands first: a process killed between the two renames leaves no chunk (it is
    computed again), never a chunk without its checksum.
    """
    path = Path(path)
    tmp = _tmp(path)
    write(tmp)
    digest = _sha256_file(tmp)
    ck = checksum_path(path)
    ck_tmp = _tmp(ck)
    ck_tmp.write_text(f"{digest}  {path.name}\n")
    os.replace(ck_tmp, ck)
    os.replace(tmp, path)


def _refused(path: Path, why: str) -> LogError:
    return LogError(f"{why}; delete it to recompute it (the campaign resumes without it)", path)


def read_checked(path: str | os.PathLike[str]) -> bytes:
    """The bytes of a chunk file, after checking them against the checksum written with them.

    Raises:
        LogError: no checksum, or bytes that do not match it (a corrupted or truncated file); the
            message names the file and says to delete it to recompute it.
    """
    path = Path(path)
    data = path.read_bytes()
    ck = checksum_path(path)
    try:
        want = ck.read_text().split()[0]
    except (OSError, IndexError):
        raise _refused(path, f"this campaign file has no checksum ({ck.name} is missing or empty), so its "
                             "content cannot be trusted") from None
    got = _sha256_bytes(data)
    if got != want:
        raise _refused(path, f"this campaign file is corrupted: the SHA-256 of its {len(data)} bytes is {got[:12]}..., "
                             f"not the {want[:12]}... recorded when it was written ({ck.name})")
    return data


def refused_content(path: str | os.PathLike[str], why: str) -> LogError:
    """The error for a chunk whose checksum holds but whose content is not what this campaign expects."""
    return _refused(Path(path), why)


def remove_stale_temporaries(*folders: Path) -> None:
    """Remove the temporary files a killed process left (only while holding the lock)."""
    for folder in folders:
        if folder.is_dir():
            for p in {*folder.glob("*.tmp"), *folder.glob(".*.tmp")}:
                if p.is_file():
                    p.unlink(missing_ok=True)

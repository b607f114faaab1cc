"""Meshcat objects that meshcat-python lacks: camera-facing discs and sprites, text textures,
materials given by their Three.js fields, meshes drawn over everything else."""

from __future__ import annotations

from typing import Any

import numpy as np

from .common import meshcat_module


class FacingDisc:
    """A flat disc facing the camera (a Three.js CircleGeometry lies in its xy plane)."""

    def __init__(self, radius: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.radius = radius

    def intrinsic_transform(self) -> np.ndarray:
        return np.eye(4)

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault("geometries", []).append(
            {"uuid": self.uuid, "type": "CircleGeometry", "radius": self.radius, "segments": 40}
        )
        return self.uuid


class _RawSetObject:
    """A set_object command for an object that lowers itself (sprites, meshes with a render order)."""

    def __init__(self, obj: Any, path: Any) -> None:
        self.obj = obj
        self.path = path

    def lower(self) -> dict:
        return {"type": "set_object", "object": self.obj.lower(), "path": self.path.lower()}


def set_raw(vis: Any, path: str, obj: Any) -> None:
    node = vis[path]
    node.window.send(_RawSetObject(obj, node.path))


class RawMaterial:
    """A Three.js material given by its JSON fields (for depthTest and SpriteMaterial)."""

    field = "materials"

    def __init__(self, type_: str, texture: Any = None, **props: Any) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.type = type_
        self.texture = texture
        self.props = props

    def lower_in_object(self, object_data: dict) -> str:
        data = {"uuid": self.uuid, "type": self.type, **self.props}
        if self.texture is not None:
            data["map"] = self.texture.lower_in_object(object_data)
        object_data.setdefault(self.field, []).append(data)
        return self.uuid


class OnTop:
    """A mesh drawn over everything else (HUD), with a render order."""

    def __init__(self, geometry: Any, material: Any, order: int = 10) -> None:
        mg = meshcat_module().geometry
        self.inner = mg.Mesh(geometry, material)
        self.order = order

    def lower(self) -> dict:
        data = self.inner.lower()
        data["object"]["renderOrder"] = self.order
        return data


class _Sprite:
    """A Three.js Sprite (always faces the camera) with a material, ``width`` wide."""

    def __init__(self, material: Any, width: float, height: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.material = material
        self.scale = (width, height)

    def lower(self) -> dict:
        data: dict[str, Any] = {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "textures": [],
            "object": {
                "uuid": self.uuid,
                "type": "Sprite",
                "material": self.material.uuid,
                "matrix": [self.scale[0], 0, 0, 0, 0, self.scale[1], 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
                "renderOrder": 20,
            },
        }
        self.material.lower_in_object(data)
        return data


class _TextTexture:
    """Meshcat's ``_text`` texture: the text drawn in black on a 256 x 256 canvas."""

    field = "textures"

    def __init__(self, text: str, font_size: int = 64, font_face: str = "sans-serif") -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.text = text
        self.font_size = font_size
        self.font_face = font_face

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault(self.field, []).append(
            {
                "uuid": self.uuid,
                "type": "_text",
                "text": self.text,
                "font_size": self.font_size,
                "font_face": self.font_face,
            }
        )
        return self.uuid


def text_width(text: str, font_size: int) -> float:
    """Rough width of ``text`` in canvas pixels (sans-serif), at most the canvas' 256."""
    wide = sum(0.72 if c.isupper() else 0.3 if c in " il|()." else 0.56 for c in text)
    return min(256.0, wide * font_size)


def text_sprite(text: str, width: float, font_size: int = 64) -> _Sprite:
    tex = _TextTexture(text, font_size, "sans-serif")
    mat = RawMaterial("SpriteMaterial", texture=tex, transparent=True, depthTest=False, depthWrite=False)
    return _Sprite(mat, width, width)

"""Stage "relight": new lights for a rendered hologram view from its depth buffer (Sect. 5.3.1).

Input ``view``: a node with ``image`` (h, w, 3) and ``depth`` (h, w) (metres along the
optical axis, inf = empty) and the camera in its attrs (``focal_length_px``, ``position``,
``look_at``, ``focus_distance``: what ``phase_depth`` writes). The colour buffer is the
albedo, normals come from the back-projected depth, and point and directional lights are
evaluated per pixel. Outputs ``image`` (h, w, 3) and ``normal`` (h, w, 3) (world frame, NaN
where unknown); empty pixels stay black.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.inverse_ops.normals import METHODS, back_project, estimate_normals, shade


@dataclass(frozen=True)
class Params:
    """Normal estimator, ambient term, lights (positions in metres, world frame) and specular."""

    normals: str = "plane9"
    ambient: tuple = (0.1, 0.1, 0.1)
    lights: tuple = ()
    specular: float = 0.0
    shininess: float = 32.0

    def __post_init__(self):
        if self.normals not in METHODS:
            raise ValueError(f"relight.normals={self.normals!r} must be one of {METHODS}")
        object.__setattr__(self, "ambient", tuple(float(a) for a in self.ambient))
        if len(self.ambient) != 3:
            raise ValueError(f"relight.ambient={list(self.ambient)} must be [r, g, b]")
        lights = tuple(dict(light) for light in self.lights)
        for light in lights:
            kind = light.get("type")
            key = {"point": "position", "directional": "direction"}.get(kind)
            if key is None or len(light.get(key, ())) != 3:
                raise ValueError(f"relight.lights: {light} must be {{type: point, position: [x, y, z]}} or "
                                 "{type: directional, direction: [dx, dy, dz]} (optional color: [r, g, b])")
        object.__setattr__(self, "lights", lights)
        if self.specular < 0 or self.shininess <= 0:
            raise ValueError(f"relight: specular={self.specular} must be >= 0 and shininess={self.shininess} > 0")


def _camera(attrs):
    if "focal_length_px" not in attrs:
        raise ValueError("relight: the view's attrs have no focal_length_px; feed it a phase_depth node "
                         "(or a node whose attrs give the camera)")
    position = tuple(float(v) for v in attrs.get("position", (0.0, 0.0)))
    return dict(focal_length_px=float(attrs["focal_length_px"]), position=position,
                look_at=tuple(attrs.get("look_at", ())) or None,
                focus_distance=float(attrs.get("focus_distance", 1.0)))


def plan(inputs, params) -> Plan:
    view = inputs["view"]
    h, w = view.arrays["depth"].shape
    _camera(view.attrs)
    attrs = dict(view.attrs)
    attrs.update(relight={"normals": params.normals, "lights": [dict(x) for x in params.lights],
                          "ambient": list(params.ambient)})
    return Plan(arrays={"image": ArraySpec((h, w, 3), "float32", (h, w, 3), kind="image"),
                        "normal": ArraySpec((h, w, 3), "float32", (h, w, 3), kind="data")}, attrs=attrs)


def kernel(tile, inputs, params):
    view = inputs["view"]
    cam = _camera(view.attrs)
    depth = np.asarray(view.arrays["depth"][...], np.float64)
    albedo = np.asarray(view.arrays["image"][...], np.float64)
    points = back_project(depth, **cam)
    camera = (cam["position"][0], cam["position"][1], 0.0)
    normals = estimate_normals(points, params.normals, camera)
    image = shade(albedo, points, normals, camera=camera, lights=params.lights, ambient=params.ambient,
                  specular=params.specular, shininess=params.shininess)
    image[~np.isfinite(depth)] = 0.0
    return {"image": image.astype(np.float32), "normal": normals.astype(np.float32)}


STAGE = Stage(
    name="relight",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("view"),),
    description="Relight a hologram view from its depth buffer: normals (cross / plane fit 5-9-13) + lights",
)

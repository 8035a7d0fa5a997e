"""Stage "phase_depth": a rendered hologram view with its depth buffer (thesis Sect. 4.4.3).

Input ``hologram``: a node with ``field`` [k, c, y, x], at least two of whose
wavelengths form a close pair lambda_2 = epsilon lambda_1 (Eq. 4.11/4.14); the k
axis holds random-phase iterations (and speckle sets) of the same scene.

The view is rendered at both wavelengths by the wave camera of the inverse
mapping (aperture centred at ``position``, thin lens focused at
``focus_distance``, apodization, Fourier transform, Eq. 4.6 mapping). Per pixel
the distance comes from the phase difference (Eq. 4.13, the lens case), taken
from the iteration of largest |U_1| (the thesis's argument for interfering
sources), turned into depth along the optical axis and masked where the
opacity (rendered intensity relative to the view's brightest pixels) is below
``opacity_threshold``.

Outputs: ``image`` (h, w, 3) float32 intensity (mean over iterations, sets
summed), ``depth`` (h, w) float32 metres (inf where masked), ``opacity``
(h, w) float32 in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.inverse_ops.geometry import samples_for
from stages.inverse_ops.phase import check_depth_range, depth_along_axis, distance_from_phase, keep_at_max_modulus
from stages.inverse_ops.stft import APODIZATIONS
from stages.inverse_ops.views import camera_view


@dataclass(frozen=True)
class Params:
    """Camera and depth settings (SI units)."""

    position: tuple = (0.0, 0.0)
    look_at: tuple = ()
    focus_distance: float = 0.0
    aperture: float = 0.0
    resolution: tuple = (64, 64)
    focal_length_px: float = 0.0
    channels: tuple = (0, 1)
    depth_range: tuple = ()
    opacity_threshold: float = 0.1
    apodization: str = "cosine"
    amplitude: str = "auto"

    def __post_init__(self):
        for name in ("position", "look_at", "resolution", "channels", "depth_range"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.apodization not in APODIZATIONS:
            raise ValueError(f"phase_depth.apodization={self.apodization!r} must be one of {APODIZATIONS}")
        if len(self.channels) != 2 or self.channels[0] == self.channels[1]:
            raise ValueError(f"phase_depth.channels={list(self.channels)} must name two different wavelength channels")
        if not 0 <= self.opacity_threshold < 1:
            raise ValueError(f"phase_depth.opacity_threshold={self.opacity_threshold} must be in [0, 1)")


@dataclass(frozen=True)
class Camera:
    pitch: float
    wavelengths: tuple
    focus_distance: float
    focal_length_px: float
    samples: int
    look_at: tuple
    amplitude: str


def resolve(attrs, shape, params) -> Camera:
    """Camera geometry from the params and the hologram attrs; bad requests raise ValueError."""
    pitch = float(attrs["pitch"])
    lams = [float(x) for x in attrs["wavelengths"]]
    i, j = params.channels
    if max(i, j) >= len(lams):
        raise ValueError(f"phase_depth.channels={list(params.channels)}: the hologram has only {len(lams)} wavelengths")
    pair = (lams[i], lams[j])
    f = float(params.focus_distance or attrs.get("focus_distance", 0.0))
    if not f > 0:
        raise ValueError("phase_depth.focus_distance: set the lens focus (m); the hologram attrs have none")
    extent = min(shape) * pitch
    f_px = float(params.focal_length_px or attrs.get("focal_length_px", 0.0))
    if not f_px > 0:
        raise ValueError("phase_depth.focal_length_px: set the camera's focal length in pixels")
    aperture = float(params.aperture) if params.aperture else min(max(pair) * f_px, extent)
    if aperture > extent * (1 + 1e-9):
        raise ValueError(f"phase_depth.aperture={aperture * 1e3:.4g} mm is larger than the hologram "
                         f"({extent * 1e3:.4g} mm across); the largest possible is {extent * 1e3:.4g} mm")
    if params.depth_range:
        near, far = (float(z) for z in params.depth_range)
        if not 0 < near <= far:
            raise ValueError(f"phase_depth.depth_range={list(params.depth_range)} must be 0 < near <= far (m)")
        check_depth_range(pair, (near, far), f)
    h, w = params.resolution
    limit = min(pair) / (2 * pitch)
    if max(h, w) / (2 * f_px) >= limit:
        raise ValueError(f"phase_depth: a {h}x{w} view at focal_length_px={f_px:g} needs direction cosines up to "
                         f"{max(h, w) / (2 * f_px):.4g} but the hologram carries at most lambda/(2p)={limit:.4g}; "
                         f"raise focal_length_px above {max(h, w) / (2 * limit):.4g}")
    look_at = params.look_at if params.look_at else params.position
    amplitude = params.amplitude
    if amplitude == "auto":
        amplitude = str(attrs.get("amplitude", "unit" if "source_solid_angle" in attrs else "thesis"))
    return Camera(pitch, pair, f, f_px, min(samples_for(aperture, pitch), min(shape) - min(shape) % 2),
                  tuple(look_at), amplitude)


def render_with_depth(field, cam, params, sets=1):
    """(image (h, w) intensity, depth (h, w) m, opacity (h, w)) from fields [k, 2, y, x]."""
    renders = []
    for ci, lam in enumerate(cam.wavelengths):
        img, alpha, beta = camera_view(field[:, ci], pitch=cam.pitch, wavelength=lam, position=params.position,
                                       look_at=cam.look_at, resolution=params.resolution,
                                       focal_length_px=cam.focal_length_px, focus_distance=cam.focus_distance,
                                       aperture_samples=cam.samples, apodization=params.apodization,
                                       amplitude=cam.amplitude)
        renders.append(img)
    u1, u2 = renders
    distance = distance_from_phase(u1, u2, wavelengths=cam.wavelengths, focal_length=cam.focus_distance)
    best, modulus = keep_at_max_modulus(distance, np.abs(u1))
    intensity = (np.abs(u1) ** 2).sum(axis=0) / max(field.shape[0] // max(sets, 1), 1)
    reference = np.percentile(modulus, 99) if modulus.size else 0.0
    opacity = np.clip(modulus / reference, 0, 1) if reference > 0 else np.zeros_like(modulus)
    depth = depth_along_axis(best, alpha, beta)
    depth = np.where(opacity >= params.opacity_threshold, depth, np.inf)
    return intensity.astype(np.float32), depth.astype(np.float32), opacity.astype(np.float32)


def plan(inputs, params) -> Plan:
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    cam = resolve(holo.attrs, field.shape[-2:], params)
    h, w = params.resolution
    attrs = {"resolution": [h, w], "focal_length_px": cam.focal_length_px, "focus_distance": cam.focus_distance,
             "position": list(params.position), "look_at": list(cam.look_at), "wavelengths": list(cam.wavelengths),
             "aperture": cam.samples * cam.pitch, "principal_point": [(w - 1) / 2, (h - 1) / 2],
             "iterations": int(field.shape[0]), "depth": "along the optical axis (-z), metres; inf = masked"}
    return Plan(arrays={
        "image": ArraySpec((h, w, 3), "float32", (h, w, 3), kind="image"),
        "depth": ArraySpec((h, w), "float32", (h, w), kind="depth", fill_value=float("inf")),
        "opacity": ArraySpec((h, w), "float32", (h, w), kind="data"),
    }, attrs=attrs)


def kernel(tile, inputs, params):
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    cam = resolve(holo.attrs, field.shape[-2:], params)
    i, j = params.channels
    data = np.stack([field[:, i], field[:, j]], axis=1)
    intensity, depth, opacity = render_with_depth(data, cam, params, sets=int(holo.attrs.get("sets", 1)))
    return {"image": np.repeat(intensity[..., None], 3, axis=-1), "depth": depth, "opacity": opacity}


STAGE = Stage(
    name="phase_depth",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("hologram"),),
    description="Hologram view + depth buffer from the two-wavelength phase difference (Sect. 4.4.3)",
)

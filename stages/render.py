"""The wave camera: images from stored holograms (thesis Sect. 4.2 steps 2-4, Sect. 4.4.1-4.4.5).

hologram node -> (reconstruction U = R' (H - mean H) for a real hologram, or the complex
field as is) -> field on the camera aperture (crop / parallel propagation / tilted plane) ->
aperture, apodization, thin lens -> FFT -> pixels (Eq. 4.6) -> colour from the wavelengths
with the chromatic focal shift -> speckle composition over hologram sets and iterations
-> optional low-pass + downsample. Output ``image`` (h, w, 3) float32 linear, kind "image".
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.holo.pose import camera_pose, max_pixel_sine
from stages.holo.reconstruct import reconstruct
from stages.holo.wavecam import APERTURE_SHAPES, APODIZATIONS, form_image, pupil
from stages.optics.sampling import crop_or_pad
from stages.optics.tilted import propagate_tilted
from stages.optics.window import propagate_window
from stages.speckle import compose

COMPOSITIONS = ("mean", "max")


@dataclass(frozen=True)
class Params:
    """Camera of the render stage (lengths in metres; empty / 0 = taken from the hologram)."""

    view: tuple = ()
    position: tuple = (0.0, 0.0, 0.0)
    look_at: tuple = (0.0, 0.0, -1.0)
    up: tuple = (0.0, 1.0, 0.0)
    focus_distance: float = 0.0
    aperture: float = 0.0
    aperture_shape: str = "circular"
    apodization: str = "cosine"
    resolution: tuple = ()
    focal_length_px: float = 0.0
    principal_point: tuple = ()
    sensor_shift: bool = False
    chromatic: bool = True
    composition: str = "mean"
    supersample: int = 1

    def __post_init__(self):
        for name in ("view", "position", "look_at", "up", "resolution", "principal_point"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for name, value, allowed in (("aperture_shape", self.aperture_shape, APERTURE_SHAPES),
                                     ("apodization", self.apodization, APODIZATIONS),
                                     ("composition", self.composition, COMPOSITIONS)):
            if value not in allowed:
                raise ValueError(f"{name}: {value!r} must be one of {allowed}")
        if self.view and len(self.view) != 2:
            raise ValueError(f"view: {list(self.view)} must be [v, u] (view-grid coordinates) or empty")
        if int(self.supersample) < 1:
            raise ValueError(f"supersample: {self.supersample} must be >= 1")
        for name in ("focus_distance", "aperture", "focal_length_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: {getattr(self, name)} must be >= 0 (0 = from the hologram)")


@dataclass(frozen=True)
class Camera:
    """A render camera with every default resolved (see :func:`resolve_camera`)."""

    pose: object
    focus_distance: float
    aperture: float
    resolution: tuple
    focal_length_px: float
    principal_point: tuple


def resolve_camera(attrs, params):
    """Fill the camera's defaults from the hologram attrs and validate it against the hologram.

    Raises
    ------
    CameraPlacementError
        Camera behind the hologram plane or facing away.
    ValueError
        Aperture larger than the hologram; field of view beyond what the pitch samples
        (sin theta > lambda / (2 d), App. A.4); a default that the hologram cannot supply.
    """
    pitch = float(attrs["pitch"])
    ny, nx = attrs["shape"]

    def need(key, what):
        if key not in attrs:
            raise ValueError(f"{what}: 0 / empty means 'from the hologram', but its attrs have no {key!r}; "
                             f"set {what} explicitly")
        return attrs[key]

    if params.view:
        nv, nu = need("grid", "view")
        b = float(need("baseline", "view"))
        v, u = (float(c) for c in params.view)
        x, y = (u - (nu - 1) / 2) * b, -(v - (nv - 1) / 2) * b
        pose = camera_pose((x, y, 0.0), (x, y, -1.0), (0.0, 1.0, 0.0))
    else:
        pose = camera_pose(params.position, params.look_at, params.up)

    aperture = params.aperture or float(need("baseline", "aperture"))
    extent = min(ny, nx) * pitch
    if aperture > extent * (1 + 1e-9):
        raise ValueError(f"aperture: {aperture:.4g} m is larger than the hologram ({ny} x {nx} samples of "
                         f"{pitch:.4g} m = {extent:.4g} m on its short side); use an aperture <= {extent:.4g} m")
    resolution = tuple(int(n) for n in (params.resolution or need("resolution", "resolution")))
    f_px = params.focal_length_px
    if not f_px:
        f_lf = float(need("focal_length_px", "focal_length_px"))
        f_px = f_lf * resolution[0] / float(attrs["resolution"][0]) if "resolution" in attrs else f_lf
    focus = params.focus_distance or float(need("focus_distance", "focus_distance"))
    h, w = resolution
    if params.principal_point:
        pp = tuple(float(c) for c in params.principal_point)
    elif params.sensor_shift or params.view:
        zf = float(need("focus_distance", "sensor_shift"))
        pp = ((w - 1) / 2 + f_px * pose.position[0] / zf, (h - 1) / 2 - f_px * pose.position[1] / zf)
    else:
        pp = ((w - 1) / 2, (h - 1) / 2)
    limit = min(attrs["wavelengths"]) / (2 * pitch)
    sin_img = max_pixel_sine(resolution, f_px, pp)
    if sin_img > limit * (1 + 1e-6):
        raise ValueError(f"focal_length_px: {f_px:.4g} px with resolution {resolution} sees directions up to "
                         f"sin = {sin_img:.3f}, beyond the hologram's band lambda_min / (2 d) = {limit:.3f} "
                         "(App. A.4); use a longer focal length or fewer pixels")
    return Camera(pose, float(focus), float(aperture), resolution, float(f_px), pp)


def _source(inputs):
    node = inputs["hologram"]
    if "field" in node.arrays:
        return node, node.arrays["field"], False
    if "hologram" in node.arrays:
        return node, node.arrays["hologram"], True
    raise ValueError("hologram: the input node has neither a complex 'field' nor a real 'hologram' array")


def plan(inputs, params):
    """One tile: ``image`` (h, w, 3) float32."""
    node, arr, _ = _source(inputs)
    cam = resolve_camera(node.attrs, params)
    h, w = cam.resolution
    attrs = {"position": list(cam.pose.position), "forward": list(cam.pose.forward), "up": list(cam.pose.up),
             "focus_distance": cam.focus_distance, "aperture": cam.aperture, "focal_length_px": cam.focal_length_px,
             "principal_point": list(cam.principal_point), "resolution": [h, w],
             "wavelengths": list(node.attrs["wavelengths"]), "kind": "wave camera (Sect. 4.4)"}
    return Plan({"image": ArraySpec((h, w, 3), "float32", (h, w, 3), kind="image")}, tiles=(), attrs=attrs)


def channel_focal_lengths(wavelengths, focus, chromatic):
    """Focal length per wavelength: f_c = f lambda_c / lambda_ref (Sect. 4.4.2), lambda_ref the middle one."""
    wl = np.asarray(wavelengths, np.float64)
    if not chromatic:
        return np.full(wl.shape, focus)
    return focus * wl / wl[len(wl) // 2]


def aperture_field(read, shape, pitch, wavelength, pose, n, sin_max):
    """The field on the camera's (n, n) aperture grid, in its local frame (Sect. 4.2 step 3).

    A parallel camera takes the window of the parallel plane at its distance
    (:func:`~stages.optics.window.propagate_window`, reading the hologram region from which
    light within the imaged angle ``sin_max`` reaches the aperture). A tilted camera takes that
    plane's field on a 2n window (so the tilted aperture's depth excursion stays inside it) and
    rotates its angular spectrum onto the aperture plane (Eq. 3.14, linear interpolation as in
    the thesis, backward waves zeroed, :func:`~stages.optics.tilted.propagate_tilted`).
    """
    z = float(pose.position[2])
    reach = (math.ceil(z * sin_max / math.sqrt(max(1 - sin_max ** 2, 1e-12)) / pitch) + 1) * pitch
    size = n if pose.parallel else 2 * n
    field = propagate_window(read, shape, pitch=pitch, wavelength=wavelength, distance=z,
                             center=tuple(pose.position[:2]), size=size, reach=reach if z else 0.0)
    if pose.parallel:
        return field
    tilted = propagate_tilted(field, pitch=pitch, wavelength=wavelength, rotation=pose.rotation().T, order=1)
    return crop_or_pad(tilted, (n, n))


def render_image(node, arr, is_real, cam, params):
    """The composed intensity image (h, w, c) of every hologram k and wavelength c."""
    attrs = node.attrs
    pitch = float(attrs["pitch"])
    wavelengths = list(attrs["wavelengths"])
    ss = int(params.supersample)
    h, w = cam.resolution
    res = (h * ss, w * ss)
    pp = (cam.principal_point[0] * ss + (ss - 1) / 2, cam.principal_point[1] * ss + (ss - 1) / 2)
    f_px = cam.focal_length_px * ss
    # Solid angle per source in normalised image coordinates (the light field's rays are uniform
    # in tan(theta), as are the pixels): one source per light-field pixel.
    solid = float(attrs.get("source_solid_angle", 1.0 / cam.focal_length_px ** 2))
    sin_max = max_pixel_sine(res, f_px, pp)
    n = int(np.ceil(cam.aperture / pitch))
    n += n % 2
    shape = tuple(attrs.get("shape", arr.shape[-2:]))
    focal = channel_focal_lengths(wavelengths, cam.focus_distance, params.chromatic)
    lead = arr.shape[:-2]
    n_k = int(np.prod(lead[:-1])) if len(lead) >= 2 else 1
    images = np.zeros((n_k, len(wavelengths)) + res, np.float32)
    for c, lam in enumerate(wavelengths):
        quadrant, w2 = pupil(n, pitch=pitch, wavelength=lam, focal_length=focal[c], aperture=cam.aperture,
                             shape=params.aperture_shape, apodization=params.apodization)
        for k in range(n_k):
            def read(rows, cols, k=k, c=c, lam=lam):
                index = (k, c) if len(lead) == 2 else ((c,) if len(lead) == 1 else ())
                block = np.asarray(arr[index + (rows, cols)])
                if block.base is not None:   # a view of the caller's array: the image formation overwrites it
                    block = block.copy()
                if is_real:
                    block = reconstruct(block, attrs=attrs, wavelength=lam, rows=rows, cols=cols, shape=shape)
                return block
            field = aperture_field(read, shape, pitch, lam, cam.pose, n, sin_max)
            images[k, c] = form_image(field, quadrant, w2, pitch=pitch, wavelength=lam, resolution=res,
                                      principal_point=pp, focal_length_px=f_px, solid_angle=solid, overwrite=True)
    sets = int(attrs.get("sets", 1))
    iterations = int(attrs.get("iterations", n_k // sets if sets else 1))
    if sets * iterations != n_k:
        sets, iterations = n_k, 1
    img = compose(images, sets=sets, iterations=iterations, composition=params.composition)
    if ss > 1:
        img = img.reshape(img.shape[0], h, ss, w, ss).mean(axis=(2, 4))
    return np.moveaxis(img, 0, -1)


def kernel(tile, inputs, params):
    """Render the whole image (one tile)."""
    node, arr, is_real = _source(inputs)
    cam = resolve_camera(node.attrs, params)
    img = render_image(node, arr, is_real, cam, params)
    if img.shape[-1] == 1:
        img = np.repeat(img, 3, axis=-1)
    elif img.shape[-1] != 3:
        img = np.repeat(img.mean(axis=-1, keepdims=True), 3, axis=-1)
    return {"image": np.clip(img, 0.0, 1.0).astype(np.float32)}


STAGE = Stage(
    name="render",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("hologram"),),
    description="wave camera: image of a hologram seen by a thin-lens camera anywhere in front of it (Sect. 4.4)",
)

"""Stage "inverse": the inverse mapping M^-1, hologram -> light field (thesis Sect. 6.5-6.6).

Input ``hologram``: attrs ``pitch``, ``wavelengths``, ``shape``, ``z`` = 0 and
the light-field geometry it was made from (``grid``, ``resolution``,
``baseline``, ``focal_length_px``, ``focus_distance``, ``disparity_range``);
array ``field`` complex [k, c, y, x]. Optional input ``depth``: a node with a
``depth`` array (e.g. the ``phase_depth`` stage's depth buffer) whose finite
values give the scene's depth extent for the depth-of-field fit.

Output: ``lightfield`` [v, u, t, s, c] float32 with the team's light-field
attrs, tiled over view rows; speckle sets add in intensity.

Notes
-----
From directional bins to pixels (Eq. 4.6, :mod:`stages.inverse_ops.mapping`): each bin's
energy goes to the pixels its direction falls in, with area weights that add up to one per
bin, so the views conserve the sources' energy whatever the number of bins per pixel. The
former mapping (a triangle low-pass of the centre pixel's width in bins, then a bilinear read
at each pixel, times the analytic bins-per-pixel Jacobian) was no partition of unity where the
width differs: towards the oblique borders of the wide views of the round-trip benchmark a
pixel spans cos^3 fewer bins (2.2 instead of 4), so the fixed triangle reached 1.8 px and
counted the light twice over (a single in-focus source at the far border of an outer view kept
34 % of its energy on its pixel and 75 % in the image; now 97 % and 99 %, with the zero padding
that puts >= 4 bins on every pixel). Together with the
single axial lens, which leaves points seen at theta off the axis defocused by
a (1 - cos^3 theta) / Z_f (zone lenses now), this made the outer rows and columns 15-25 % too
dark and blurred the views (round trip, GT depth, 2 sets, snap off, oversampling 4:
24.2 dB -> 37.4 dB mean PSNR; flat fields now come back within 2 %, borders included).

Aperture: the default stays one tile (a = b). Measured on that round trip (same hologram,
3 zones, no padding): a = 0.75 b 35.4 dB, 0.875 b 37.1, b 36.3, 1.1 b 34.0, 1.2 b 31.0 dB. Beyond
b the aperture takes in the neighbouring tiles' sources (other views' rays); below it the
diffraction spot grows as b / a while the defocus blur, a |d| / b px at disparity d, shrinks.
The best width depends on the scene's disparities (a rule minimising the RMS of both blurs,
sigma_defocus = 0.18 a |d| / b px for the cosine window and sigma_diffraction = lambda f_px / (2 a)
px, gives 0.84 b at the background's |d| = 0.97 but 0.62 b at the range's largest |d| = 1.8,
which measures worse), so no other default is justified by this one scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stages.contract import ArraySpec, Input, Plan, Stage
from stages.inverse_ops.geometry import (aperture_for_depth_of_field, aperture_for_resolution,
                                         pixel_directions, samples_for, view_centres)
from stages.inverse_ops.mapping import padding_for, probe_centres, zones_for
from stages.inverse_ops.stft import APODIZATIONS, aperture_origin
from stages.inverse_ops.views import lightfield_views

#: Auto apertures grow past the resolution aperture by at most this factor (the
#: extra bins are averaged away as speckle, Sect. 6.3.2; cost grows with its square).
MAX_APERTURE_GROWTH = 2.0

#: How ``aperture = 0`` is chosen. "depth_of_field": the thesis's rule (resolution aperture
#: grown up to the depth-of-field fit, App. A); "tile": one forward-mapping tile T_uv (the
#: baseline), which sees exactly its view's sources; "auto": "tile" for a hologram made by the
#: ``hologram`` stage (attr ``overlap``), else "depth_of_field". Measured on the Lambertian
#: 9x9 round trip (2 sets, GT depth, the former pixel mapping, snapped sources at oversampling 2):
#: tile 23.0 dB vs depth_of_field 16.9 dB mean PSNR -- at one
#: bin per pixel the neighbouring pixels' sources interfere (speckle), two bins per pixel and
#: the low-pass average it out, and the extra defocus costs less than that.
APERTURE_RULES = ("auto", "depth_of_field", "tile")


@dataclass(frozen=True)
class Params:
    """Parameters of the inverse mapping (SI units; 0 or empty means "from the input")."""

    aperture: float = 0.0
    aperture_rule: str = "auto"
    angular_resolution: float = 0.0
    depth_range: tuple = ()
    apodization: str = "cosine"
    grid: tuple = ()
    resolution: tuple = ()
    baseline: float = 0.0
    focal_length_px: float = 0.0
    focus_distance: float = 0.0
    amplitude: str = "auto"
    edge_correction: bool = True
    lens_zones: int = 0
    padding: int = 0
    view_rows_per_tile: int = 1

    def __post_init__(self):
        for name in ("depth_range", "grid", "resolution"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.apodization not in APODIZATIONS:
            raise ValueError(f"inverse.apodization={self.apodization!r} must be one of {APODIZATIONS}")
        if self.aperture_rule not in APERTURE_RULES:
            raise ValueError(f"inverse.aperture_rule={self.aperture_rule!r} must be one of {APERTURE_RULES}")
        if self.amplitude not in ("auto", "thesis", "unit"):
            raise ValueError(f"inverse.amplitude={self.amplitude!r} must be 'auto', 'thesis' or 'unit'")
        if int(self.lens_zones) != self.lens_zones or self.lens_zones < 0:
            raise ValueError(f"inverse.lens_zones={self.lens_zones!r} must be an integer >= 0 (0 = automatic)")
        if int(self.padding) != self.padding or self.padding < 0:
            raise ValueError(f"inverse.padding={self.padding!r} must be an integer >= 0 (0 = automatic)")
        if self.view_rows_per_tile < 1:
            raise ValueError(f"inverse.view_rows_per_tile={self.view_rows_per_tile} must be >= 1")


@dataclass(frozen=True)
class Geometry:
    """Everything the kernel needs, resolved from the hologram attrs and the params."""

    pitch: float
    wavelengths: tuple
    shape: tuple
    grid: tuple
    resolution: tuple
    baseline: float
    focal_length_px: float
    focus_distance: float
    disparity_range: tuple
    angular_resolution: float
    aperture: float
    samples: int
    depth_range: tuple
    amplitude: str


def _from(attrs, params, name, cast=float):
    value = getattr(params, name)
    if value not in (0, 0.0, ()):
        return value
    if name not in attrs:
        raise ValueError(f"inverse.{name}: the hologram attrs have no {name!r}; set params.{name}")
    return cast(attrs[name]) if cast is not tuple else tuple(attrs[name])


def depth_range_of(attrs, params, depth_node=None):
    """(near, far) scene depth in metres: params, else the depth input, else the attrs' disparity range."""
    if params.depth_range:
        near, far = (float(z) for z in params.depth_range)
        if not 0 < near <= far:
            raise ValueError(f"inverse.depth_range={list(params.depth_range)} must be 0 < near <= far (metres)")
        return near, far
    if depth_node is not None:
        z = np.asarray(depth_node.arrays["depth"][...], dtype=np.float64)
        z = z[np.isfinite(z) & (z > 0)]
        if z.size:
            return float(z.min()), float(z.max())
    if "disparity_range" in attrs and "focal_length_px" in attrs and "baseline" in attrs:
        f_b = float(attrs["focal_length_px"]) * float(attrs["baseline"])
        zf = float(attrs["focus_distance"])
        inv = [d / f_b + 1.0 / zf for d in attrs["disparity_range"]]
        near = 1.0 / max(inv)
        far = 1.0 / min(inv) if min(inv) > 0 else math.inf
        return near, far
    return None


def resolve(attrs, params, depth_node=None) -> Geometry:
    """Resolve and check the geometry; every impossible request is a ValueError saying what is possible."""
    pitch = float(attrs["pitch"])
    wavelengths = tuple(float(w) for w in attrs["wavelengths"])
    shape = tuple(int(n) for n in attrs.get("shape", ()))
    grid = tuple(int(n) for n in _from(attrs, params, "grid", tuple))
    resolution = tuple(int(n) for n in _from(attrs, params, "resolution", tuple))
    baseline = _from(attrs, params, "baseline")
    f_px = _from(attrs, params, "focal_length_px")
    z_f = _from(attrs, params, "focus_distance")
    lam = max(wavelengths)
    extent = min(shape) * pitch
    finest = math.asin(min(1.0, lam / extent))
    if params.angular_resolution:
        dalpha = float(params.angular_resolution)
        if dalpha < finest:
            raise ValueError(
                f"inverse.angular_resolution={dalpha:.4g} rad is finer than this hologram allows: "
                f"with lambda={lam * 1e9:.1f} nm and its extent {extent * 1e3:.4g} mm the finest is "
                f"arcsin(lambda/a)={finest:.4g} rad; ask for at least that, or use a larger hologram")
    else:
        dalpha = math.atan(1.0 / f_px)
        if dalpha < finest:
            raise ValueError(
                f"the light field asks for {dalpha:.4g} rad per pixel (focal_length_px={f_px:g}) but the "
                f"hologram ({extent * 1e3:.4g} mm at lambda={lam * 1e9:.1f} nm) resolves at best {finest:.4g} rad: "
                f"set focal_length_px <= {1 / math.tan(finest):.4g} or angular_resolution >= {finest:.4g}")
    depth_range = depth_range_of(attrs, params, depth_node)
    if params.aperture:
        aperture = float(params.aperture)
    elif params.aperture_rule == "tile" or (params.aperture_rule == "auto" and "overlap" in attrs):
        aperture = min(baseline, extent)
    else:
        aperture = aperture_for_resolution(lam, dalpha)
        if depth_range is not None:
            a_dof, _ = aperture_for_depth_of_field(lam, angular_resolution=dalpha, focus_distance=z_f,
                                                       depth_range=depth_range)
            aperture = min(a_dof, MAX_APERTURE_GROWTH * aperture)
        aperture = min(aperture, extent)
    if aperture > extent:
        raise ValueError(
            f"inverse.aperture={aperture * 1e3:.4g} mm is larger than the hologram "
            f"({shape[0]} x {shape[1]} samples of {pitch * 1e6:.4g} um = {extent * 1e3:.4g} mm across); "
            f"the largest possible aperture is {extent * 1e3:.4g} mm")
    samples = min(samples_for(aperture, pitch), min(shape) - min(shape) % 2)
    _check_field_of_view(grid, baseline, resolution, f_px, z_f, pitch, lam)
    _check_views_on_hologram(grid, baseline, shape, pitch)
    amplitude = params.amplitude if params.amplitude != "auto" else amplitude_convention(attrs)
    return Geometry(pitch, wavelengths, shape, grid, resolution, baseline, f_px, z_f,
                    tuple(attrs.get("disparity_range", (0.0, 0.0))), dalpha, samples * pitch, samples,
                    depth_range or (), amplitude)


def amplitude_convention(attrs):
    """The hologram's source amplitude convention: its ``amplitude`` attr, else "thesis".

    The ``hologram`` stage (forward mapping) writes ``amplitude: unit``: each source is
    scaled by its distance so the wave reaches its tile with modulus sqrt(I). Nodes of that
    stage's version 1 lack the attr and are recognised by ``source_solid_angle``. Any other
    hologram (e.g. a CGH of point sources, A0 = sqrt(I), Sect. 4.4.2): "thesis".
    """
    if "amplitude" in attrs:
        return str(attrs["amplitude"])
    return "unit" if "source_solid_angle" in attrs else "thesis"


def _check_views_on_hologram(grid, baseline, shape, pitch):
    ys, xs = view_centres(grid, baseline)
    half = (shape[0] * pitch / 2, shape[1] * pitch / 2)
    if abs(xs[0]) > half[1] * (1 + 1e-9) or abs(ys[0]) > half[0] * (1 + 1e-9):
        raise ValueError(
            f"the views span x = +-{abs(xs[0]) * 1e3:.4g} mm, y = +-{abs(ys[0]) * 1e3:.4g} mm but the hologram only "
            f"+-{half[1] * 1e3:.4g} x +-{half[0] * 1e3:.4g} mm: use baseline <= "
            f"{2 * min(half[1] / max(len(xs) - 1, 1), half[0] / max(len(ys) - 1, 1)) * 1e3:.4g} mm or fewer views")


def _check_field_of_view(grid, baseline, resolution, f_px, z_f, pitch, lam):
    ys, xs = view_centres(grid, baseline)
    limit = lam / (2 * pitch)
    worst = 0.0
    for cx in (xs[0], xs[-1]):
        for cy in (ys[0], ys[-1]):
            a, b, _ = pixel_directions(resolution, focal_length_px=f_px, focus_distance=z_f, centre=(cx, cy))
            corners = (slice(None, None, max(resolution[0] - 1, 1)), slice(None, None, max(resolution[1] - 1, 1)))
            worst = max(worst, float(np.abs(a[corners]).max()), float(np.abs(b[corners]).max()))
    if worst >= limit:
        raise ValueError(
            f"the light field's outer pixels need direction cosines up to {worst:.4g}, but a hologram of pitch "
            f"{pitch * 1e6:.4g} um at lambda={lam * 1e9:.1f} nm carries at most lambda/(2p)={limit:.4g} "
            f"(field of view {2 * math.degrees(math.asin(limit)):.3g} deg, App. A.4): lower the resolution, "
            f"raise focal_length_px or use a hologram of finer pitch")


def lens_zones_of(g, params):
    """Zone lenses per axis: ``params.lens_zones``, else the fewest that keep every view's residual
    aberration under :data:`stages.inverse_ops.mapping.ABERRATION_TOLERANCE` px (same for all tiles)."""
    if params.lens_zones:
        return int(params.lens_zones)
    ys, xs = view_centres(g.grid, g.baseline)
    return zones_for(aperture=g.aperture, resolution=g.resolution, focal_length_px=g.focal_length_px,
                     focus_distance=g.focus_distance, centres=probe_centres(ys, xs), apodization=params.apodization)


def paddings_of(g, params):
    """FFT zero-padding factor per wavelength (1 where views read the spectrum by interpolation)."""
    ys, xs = view_centres(g.grid, g.baseline)
    out = []
    for lam in g.wavelengths:
        if g.samples * g.pitch / (lam * g.focal_length_px) <= 1.5:
            out.append(1)
        elif params.padding:
            out.append(int(params.padding))
        else:
            out.append(padding_for(g.samples, pitch=g.pitch, wavelength=lam, resolution=g.resolution,
                                   focal_length_px=g.focal_length_px, focus_distance=g.focus_distance,
                                   centres=probe_centres(ys, xs)))
    return out


def plan(inputs, params) -> Plan:
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    attrs = dict(holo.attrs)
    attrs.setdefault("shape", list(field.shape[-2:]))
    if len(field.shape) != 4:
        raise ValueError(f"hologram field must be [k, c, y, x]; got shape {tuple(field.shape)}")
    g = resolve(attrs, params, inputs.get("depth"))
    if len(g.wavelengths) != field.shape[1]:
        raise ValueError(f"hologram attrs list {len(g.wavelengths)} wavelengths but field has {field.shape[1]} channels")
    nv, nu = g.grid
    h, w = g.resolution
    c = len(g.wavelengths)
    rows = min(params.view_rows_per_tile, nv)
    lf_attrs = {
        "grid": [nv, nu], "resolution": [h, w], "baseline": g.baseline, "focal_length_px": g.focal_length_px,
        "focus_distance": g.focus_distance, "disparity_range": list(g.disparity_range), "channels": c,
        "wavelengths": list(g.wavelengths), "aperture": g.aperture, "aperture_samples": g.samples,
        "angular_resolution": g.angular_resolution, "depth_range": list(g.depth_range),
        "speckle_sets": int(field.shape[0]), "apodization": params.apodization, "amplitude": g.amplitude,
        "edge_correction": params.edge_correction, "lens_zones": lens_zones_of(g, params),
        "padding": paddings_of(g, params),
    }
    spec = ArraySpec(shape=(nv, nu, h, w, c), dtype="float32", chunks=(rows, nu, h, w, c), kind="image",
                     tile_axes=(0,))
    return Plan(arrays={"lightfield": spec}, tiles=(math.ceil(nv / rows),), attrs=lf_attrs)


def kernel(tile, inputs, params):
    holo = inputs["hologram"]
    field = holo.arrays["field"]
    attrs = dict(holo.attrs)
    attrs.setdefault("shape", list(field.shape[-2:]))
    g = resolve(attrs, params, inputs.get("depth"))
    v_slice = tile.regions["lightfield"][0]
    v_rows = list(range(v_slice.start, v_slice.stop))
    ys, _ = view_centres(g.grid, g.baseline)
    starts = [aperture_origin((0.0, ys[v]), g.samples, pitch=g.pitch, shape=g.shape)[0][0] for v in v_rows]
    r0, r1 = max(min(starts), 0), min(max(starts) + g.samples, g.shape[0])
    out = np.zeros(tile.shape("lightfield"), dtype=np.float32)
    zones = lens_zones_of(g, params)
    paddings = paddings_of(g, params)
    for ci, lam in enumerate(g.wavelengths):
        slab = field[:, ci, r0:r1, :] if r1 > r0 else np.zeros((field.shape[0], 0, g.shape[1]), np.complex64)
        out[..., ci] = lightfield_views(
            slab, pitch=g.pitch, wavelength=lam, hologram_shape=g.shape, grid=g.grid, baseline=g.baseline,
            resolution=g.resolution, focal_length_px=g.focal_length_px, focus_distance=g.focus_distance,
            aperture_samples=g.samples, view_rows=v_rows, row_offset=r0, apodization=params.apodization,
            amplitude=g.amplitude, edge_correction=params.edge_correction, lens_zones=zones,
            padding=paddings[ci])
    return {"lightfield": out}


STAGE = Stage(
    name="inverse",
    version="1",
    params=Params,
    plan=plan,
    kernel=kernel,
    inputs=(Input("hologram"), Input("depth", optional=True)),
    description="Inverse mapping M^-1: hologram -> two-plane light field by lens-corrected STFT (Sect. 6.5-6.6)",
)

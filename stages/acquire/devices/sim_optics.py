"""The simulator's optics: what the ToF camera, the flash and the colour camera see.

One synthetic 3-D scene (ray cast by :mod:`stages.scene`) is observed by
three devices of a :class:`~stages.acquire.devices.rig.Rig`:

* the ToF camera: exact depth along its axis and the amplitude of its own
  infrared emitter (inverse square of the distance, Lambertian cosine), then
  the noise of Eq. 7.1–7.3 with low-amplitude outliers
  (:func:`stages.acquire.tof_noise.simulate_tof`);
* the flash: a point source at the projector's centre whose intensity in the
  direction of LCD pixel (t, s) is ``flash_intensity * power * mask[t, s]``,
  irradiance ``I cos(theta) / r**2`` with a shadow ray towards the flash;
* the colour camera: radiance ``albedo * (ambient + E_flash)`` (the
  :mod:`stages.scene.lights` units), exposure ``t_exp * ambient + flash``
  (the 1.2 ms flash burst is shorter than any exposure, Sect. 7.7), relative
  to the sensor's saturation level.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .rig import Rig

#: Exposure time (s) at which ``ambient`` is given (1/60 s).
REFERENCE_EXPOSURE = 1.0 / 60.0
#: ToF integration time (s) at which ``tof_amplitude_at_1m`` is given.
REFERENCE_TOF_EXPOSURE = 0.005


class SimulatedOptics:
    """Images of one scene as the rig's devices record them.

    Parameters
    ----------
    scene : stages.scene.render.Scene
        The geometry and albedo (its own lights are ignored).
    rig : Rig
    ambient : float
        Ambient irradiance at the reference exposure 1/60 s, in saturation
        units: a white surface under ambient light alone reaches ``ambient``
        of full scale at 1/60 s.
    flash_intensity : float
        Full-power flash intensity: a white surface facing the flash at 1 m
        reaches this fraction of full scale.
    tof_amplitude_at_1m : float
        ToF amplitude (electrons) of a white surface facing it at 1 m at the
        reference integration time 5 ms.
    response_gamma : float
        PNG response curve ``z = min(1, E) ** (1 / response_gamma)``.
    """

    def __init__(self, scene, *, rig: Rig = Rig(), ambient: float = 0.02, flash_intensity: float = 4.0,
                 tof_amplitude_at_1m: float = 2000.0, response_gamma: float = 2.2):
        for name, v in (("ambient", ambient), ("flash_intensity", flash_intensity),
                        ("tof_amplitude_at_1m", tof_amplitude_at_1m), ("response_gamma", response_gamma)):
            if not (np.isfinite(v) and v >= 0) or (name == "response_gamma" and v <= 0):
                raise ValueError(f"{name} = {v!r} must be a finite number >= 0 (> 0 for response_gamma)")
        self.scene, self.rig = scene, rig
        self.ambient, self.flash_intensity = float(ambient), float(flash_intensity)
        self.tof_amplitude_at_1m, self.response_gamma = float(tof_amplitude_at_1m), float(response_gamma)
        self._geometry = lru_cache(maxsize=64)(self._geometry_uncached)

    # --- ToF camera -------------------------------------------------------------------------

    def tof_truth(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact ToF depth (m, inf on a miss) and noise-free amplitude at 5 ms, (h, w) float32."""
        from stages.acquire.tof_noise import expected_amplitude

        cam = self.rig.camera("tof")
        g = self._geometry(cam)
        ray = g["position"] - np.asarray(cam.position)
        dist = np.linalg.norm(ray, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = -np.einsum("...i,...i->...", g["normal"], ray / dist[..., None])
        cos = np.where(g["hit"], cos, 0.0)
        albedo = g["albedo"].mean(axis=-1)
        amp = expected_amplitude(np.where(g["hit"], dist, np.inf), albedo=albedo, cos_incidence=cos,
                                 amplitude_at_1m=self.tof_amplitude_at_1m)
        return g["depth"], amp

    def tof_frame(self, *, rng, modulation_frequency: float = 20e6, exposure: float = 0.005):
        """One noisy ToF frame: (depth m, amplitude electrons), (h, w) float32.

        Amplitude grows linearly with the integration time ``exposure`` (s).
        """
        from stages.acquire.tof_noise import simulate_tof

        depth, amp = self.tof_truth()
        amp = amp * np.float32(exposure / REFERENCE_TOF_EXPOSURE)
        return simulate_tof(depth, amp, rng=rng, modulation_frequency=modulation_frequency)

    # --- flash and colour camera ----------------------------------------------------------

    def flash_irradiance(self, points, normals, mask=None, *, power: float = 1.0) -> np.ndarray:
        """Flash irradiance at surface points (N, 3) with unit normals (N, 3), saturation units.

        ``mask`` (LCD transmission in [0, 1], shape ``rig.flash_resolution`` or
        that plus 3 colour channels) is sampled at the nearest LCD pixel the
        point projects to; ``None`` is an unmasked (plain) flash. Points outside
        the projector's view or in shadow receive nothing. Returns (N,) for a
        grey mask, (N, 3) for a colour one.
        """
        from stages.scene.render import SHADOW_BIAS, intersect

        cam = self.rig.camera("flash")
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        ok = np.all(np.isfinite(points), axis=1)
        colour = mask is not None and np.ndim(mask) == 3
        out = np.zeros((len(points), 3) if colour else len(points))
        if not ok.any():
            return out
        p, n = points[ok], normals[ok]
        to = np.asarray(cam.position) - p
        r = np.linalg.norm(to, axis=1)
        l = to / r[:, None]
        cos = np.clip(np.einsum("ij,ij->i", n, l), 0.0, None)
        t, s, z = cam.project(p)
        h, w = cam.resolution
        ti, si = np.rint(t).astype(np.int64), np.rint(s).astype(np.int64)
        inside = (z > 0) & (ti >= 0) & (ti < h) & (si >= 0) & (si < w)
        if mask is None:
            trans = inside.astype(np.float64)
        else:
            mask = np.asarray(mask, dtype=np.float64)
            if mask.shape[:2] != (h, w) or mask.ndim not in (2, 3):
                raise ValueError(f"flash mask shape {mask.shape} must be the LCD's {(h, w)} (+ 3 colours)")
            trans = np.zeros((len(p),) + mask.shape[2:])
            trans[inside] = np.clip(mask[ti[inside], si[inside]], 0.0, 1.0)
        if trans.ndim == 1:
            trans = trans[:, None]
        lit = np.any(trans > 0, axis=1) & (cos > 0)
        if lit.any():
            t_hit, _, _ = intersect(self.scene, p[lit] + 1e3 * SHADOW_BIAS * n[lit], l[lit])
            shadow = np.zeros(len(p), dtype=bool)
            shadow[lit] = t_hit < r[lit] * (1 - 1e-6)
            trans = np.where(shadow[:, None], 0.0, trans)
        e = self.flash_intensity * float(power) * trans * (cos / r**2)[:, None]
        out[ok] = e if colour else e[:, 0]
        return out

    def colour_exposure(self, camera, *, exposure: float = REFERENCE_EXPOSURE, flash_mask=None,
                        flash_power: float = 1.0, flash: bool = True) -> np.ndarray:
        """Sensor exposure relative to saturation, (h, w, 3) float32 (> 1 saturates).

        Parameters
        ----------
        camera : PinholeCamera
            The colour camera at its gantry position.
        exposure : float
            Exposure time (s); scales the ambient part only.
        flash_mask : ndarray or None
            LCD transmission (h, w) or colour (h, w, 3); ``None`` with ``flash``
            True is the plain flash.
        flash : bool
            Whether the flash fires during the exposure.
        """
        g = self._geometry(camera)
        shape = g["hit"].shape
        e = np.full(shape + (1,), self.ambient * exposure / REFERENCE_EXPOSURE)
        if flash:
            f = self.flash_irradiance(g["position"].reshape(-1, 3), g["normal"].reshape(-1, 3),
                                      flash_mask, power=flash_power)
            e = e + f.reshape(shape + (-1,))
        return (g["albedo"] * e).astype(np.float32)

    def response(self, exposure) -> np.ndarray:
        """Camera response of the PNG path: ``min(1, E) ** (1 / gamma)`` (saturation at 1)."""
        return np.clip(exposure, 0.0, 1.0) ** (1.0 / self.response_gamma)

    def _geometry_uncached(self, camera) -> dict:
        """Exact per-pixel geometry of ``camera``'s view (no shading: the devices shade)."""
        from stages.scene.render import trace

        h, w = camera.resolution
        g = trace(self.scene, camera.position, camera.rays().reshape(-1, 3), shading=False)
        hit = (g["index"] >= 0).reshape(h, w)
        # a ray direction has unit component along the optical axis: t is the depth
        depth = np.where(hit, g["t"].reshape(h, w), np.inf).astype(np.float32)
        return {"depth": depth, "position": g["position"].reshape(h, w, 3), "normal": g["normal"].reshape(h, w, 3),
                "albedo": g["albedo"].reshape(h, w, 3).astype(np.float32), "hit": hit}

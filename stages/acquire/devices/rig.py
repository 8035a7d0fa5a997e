"""Nominal geometry of the flash rig: colour camera, ToF camera and flash unit (SAFU).

The simulator renders with exactly this geometry, so it is also the exact
calibration of a simulated capture (a measured calibration node replaces it
for real hardware). World frame of the team brief: the colour camera's
centre of projection at the origin, scene at z < 0, every device looking
along −z with up +y, parallel optical axes.
"""

from __future__ import annotations

from dataclasses import dataclass

@dataclass(frozen=True)
class Rig:
    """Where the devices sit and how they see, metres and pixels.

    Parameters
    ----------
    flash_position : (x, y, z)
        Centre of projection of the SAFU's lens (the flash's point source),
        mounted above the camera like a hot-shoe flash (thesis Sect. 7.3.1).
    tof_position : (x, y, z)
        The ToF camera's centre, beside the projector lens (their axes as close
        as possible, Sect. 7.3.1).
    tof_resolution, flash_resolution : (h, w)
        176x144 ToF frames (Swissranger), 1024x768 LCD mask (SANYO PLC-XW50).
    tof_focal_length_px, flash_focal_length_px : float
        Focal lengths in pixels (principal points at the image centres):
        about 50 deg horizontal field for the ToF, 48 deg for the projector
        (the values of :func:`stages.acquire.calibration.default_calibration`).
    """

    flash_position: tuple = (0.0, 0.10, 0.0)
    tof_position: tuple = (0.04, 0.10, 0.0)
    tof_resolution: tuple = (144, 176)
    tof_focal_length_px: float = 190.0
    flash_resolution: tuple = (768, 1024)
    flash_focal_length_px: float = 1150.0

    def camera(self, which: str, *, position=None, focal_length_px=None, resolution=None,
               principal_point=None):
        """A :class:`stages.scene.camera.PinholeCamera` for ``which`` in {"tof", "flash", "camera"}.

        ``position``, ``focal_length_px``, ``resolution`` and ``principal_point``
        default to the rig's values (the colour camera has none: pass them).
        """
        from stages.scene.camera import PinholeCamera

        if which == "tof":
            pos, f, res = self.tof_position, self.tof_focal_length_px, self.tof_resolution
        elif which == "flash":
            pos, f, res = self.flash_position, self.flash_focal_length_px, self.flash_resolution
        elif which == "camera":
            pos, f, res = (0.0, 0.0, 0.0), None, None
        else:
            raise ValueError(f"which = {which!r} must be one of 'tof', 'flash', 'camera'")
        pos = position if position is not None else pos
        f = focal_length_px if focal_length_px is not None else f
        res = resolution if resolution is not None else res
        if f is None or res is None:
            raise ValueError("the colour camera needs focal_length_px and resolution")
        pos = tuple(float(c) for c in pos)
        return PinholeCamera(position=pos, look_at=(pos[0], pos[1], pos[2] - 1.0), up=(0.0, 1.0, 0.0),
                             focal_length_px=float(f), resolution=tuple(int(n) for n in res),
                             principal_point=principal_point)

    def as_attrs(self) -> dict:
        """JSON-ready description (stored in the capture node's attrs)."""
        return {k: (list(v) if isinstance(v, tuple) else float(v)) for k, v in self.__dict__.items()}

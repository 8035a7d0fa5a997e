"""Kernels of the hologram, speckle and render stages (thesis Sect. 4.2, 4.4, 6.3.2, 6.4).

Modules
-------
pointsum     exact point-source sum (numba float32, accurate phase split) and numpy reference
sources      one point source per light-field ray, placed at the ray's depth (Sect. 6.3.2)
tiles        hologram geometry, tile footprints T_uv and linear overlap blending (Fig. 6.8)
layered      depth-layered evaluator (wavefront recording planes + angular spectrum)
pose         camera pose, visibility checks, pixel direction cosines (Eq. 4.6)
reconstruct  wavefield from a real hologram: reference wave, DC suppression (Eq. 4.4)
wavecam      the wave camera's image formation (Sect. 4.4.1): pupil from stages.optics.camera,
             FFT, pixel-area integration and sampling of the spectrum

Propagation to the camera (parallel window, tilted plane) is stages.optics (window, tilted).
"""

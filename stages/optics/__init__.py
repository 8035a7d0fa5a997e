"""Scalar wave optics kernels (thesis ch. 3, Sect. 4.4.1, Appendix A): pure numpy/scipy.

Modules
-------
waves       grid coordinates, spherical and plane waves, float32-accurate phase (Sect. 3.3.2)
propagate   propagate(): rs | asm | fourier_shift | fresnel between parallel planes (Sect. 3.3.5-3.3.6)
tilted      propagate_tilted(): rotation of the angular spectrum onto tilted planes (Eq. 3.14)
window      propagate_window(): a window of a large plane, reading only the region that reaches it
transfer    the transfer functions, built in float64 and cached
cache       TRANSFER_CACHE: bounded (LRU by bytes), thread-safe
sampling    padding, band limits, sampling checks (SamplingError), resampling of Fig. 3.6
camera      thin lens, apertures, apodization, Eq. 4.6 directions <-> pixels, render_aperture
limits      circle of confusion, depth of field, defocus OTF, angular sampling, FoV, speckle (App. A)
"""

"""Kernels of the inverse mapping and of the operations on a stored hologram.

``geometry``  light-field camera geometry as direction cosines; aperture sizing (App. A)
``stft``      windowed, lens-corrected local spectra of a hologram (Eq. 6.5-6.7), radiometry
``mapping``   directional bins -> view pixels (Eq. 4.6), energy-conserving; zone lenses; border fold
``views``     light-field views (M^-1) and single complex camera views from those spectra
``phase``     depth from the two-wavelength phase difference (Sect. 4.4.3)
``quantize``  non-linear (Lloyd-Max) quantization of complex samples (Sect. 6.4)
``normals``   normals from a depth buffer and local lighting (Sect. 5.3.1)
"""

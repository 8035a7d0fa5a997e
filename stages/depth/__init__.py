"""Depth fields from light fields by EPI shears (thesis Sect. 6.3.1).

Modules: ``epi`` (4D epipolar volume and shears), ``criteria`` (FMC, variance),
``grey`` (first-principal-component grey conversion), ``occlusion`` (claimed
rays, hole filling), ``sweep`` (numba kernels), ``reconstruct`` (one-pass
Algorithm 1 and the two-pass algorithm), ``structure_tensor`` (baseline),
``metrics`` (HCI scores), ``conversion`` (disparity → depth, Eq. 6.3).
"""

from .conversion import depth_to_disparity, disparity_to_depth, focal_length_from_fov
from .criteria import fmc_weight, frequency_minimization_criterion, variance_criterion
from .reconstruct import estimate, estimate_region
from .grey import principal_axis, to_grey
from .structure_tensor import structure_tensor_disparity

__all__ = ["depth_to_disparity", "disparity_to_depth", "estimate", "estimate_region", "fmc_weight",
           "focal_length_from_fov", "frequency_minimization_criterion", "principal_axis",
           "structure_tensor_disparity", "to_grey", "variance_criterion"]

"""One synthetic-scene model and a ray caster giving images and exact depth for any pinhole camera.

Used by the synthetic light-field source, the device simulator and the CGH scenes alike.

Modules: :mod:`~stages.scene.geometry` (Plane, Sphere, Mesh), :mod:`~stages.scene.materials`
(textures, Material), :mod:`~stages.scene.lights`, :mod:`~stages.scene.camera`,
``stages.scene.render`` (Scene, ``intersect``, ``trace``, ``render``; the package name
``render`` is the function), :mod:`~stages.scene.raycast` (compiled kernels),
:mod:`~stages.scene.lightfield` (camera grid, ``render_lightfield``) and
:mod:`~stages.scene.scenes` (named scenes).
"""

from stages.scene.camera import PinholeCamera
from stages.scene.geometry import Mesh, Plane, Sphere
from stages.scene.lightfield import (LightFieldRender, default_setup, depth_to_disparity, render_lightfield,
                                     view_camera)
from stages.scene.lights import DirectionalLight, PointLight
from stages.scene.materials import Checker, Constant, Material, Noise, Stripes
from stages.scene.render import RenderResult, Scene, render
from stages.scene import scenes

__all__ = ["Checker", "Constant", "DirectionalLight", "LightFieldRender", "Material", "Mesh", "Noise",
           "PinholeCamera", "Plane", "PointLight", "RenderResult", "Scene", "Sphere", "Stripes",
           "default_setup", "depth_to_disparity", "render", "render_lightfield", "scenes", "view_camera"]

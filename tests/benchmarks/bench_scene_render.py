"""Light-field render times of the named scenes, against the targets and a pure-numpy caster.

Run: ``python tests/benchmarks/bench_scene_render.py [--quick]``

Prints wall and CPU seconds (the machine is shared, so CPU time is the
steadier figure) for a 9×9-view 128² light field of every named scene
(target: a few seconds) and for the thesis's Fig. 6.12a size, 16×16 views of
384×192 (target: well under a minute). The same-run baseline renders with the
primitives' numpy ``intersect`` methods and the numpy ``shade`` instead of
the compiled kernels.
"""

import importlib
import sys
import time
from contextlib import contextmanager

import numpy as np

from stages.scene import default_setup, render_lightfield, scenes

# The package exports the function ``render``; the module of the same name holds the caster.
render_module = importlib.import_module("stages.scene.render")


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


@contextmanager
def numpy_caster():
    """Swap in nearest/any-hit tests built from each primitive's numpy ``intersect`` (and, via
    ``render(..., numpy=True)``, the numpy ``lights.shade``): the uncompiled definitions."""
    nearest, occluded = render_module.intersect, render_module._occluded

    def intersect(scene, origins, dirs):
        per = [o.intersect(np.asarray(origins, dtype=float), dirs) for o in scene.objects]
        t = np.stack([p[0] for p in per])
        index = np.where(np.isfinite(t.min(axis=0)), t.argmin(axis=0), -1)
        aux = next((p[1] for p in per if p[1] is not None), None)
        return t.min(axis=0), index, aux

    def make_occluded(scene, skip):
        def test(points, to_light, dist):
            return np.stack([o.intersect(points, to_light)[0] < dist for k, o in enumerate(scene.objects)
                             if not (k == skip and getattr(o, "convex", False))]).any(axis=0)
        return test

    render_module.intersect, render_module._occluded = intersect, make_occluded
    try:
        yield
    finally:
        render_module.intersect, render_module._occluded = nearest, occluded


def render(name, grid, res, supersample=1, numpy=False):
    sc = scenes.get(name)
    if numpy:
        object.__setattr__(sc, "_lights", None)  # the numpy shading path
    b, f, zf = default_setup(sc, res)
    return render_lightfield(sc, grid=grid, baseline=b, focal_length_px=f, resolution=res, focus_distance=zf,
                             supersample=supersample)


def main(quick=False):
    render("lambertian", (1, 1), (16, 16))  # compile / load the numba cache
    print(f"{'scene':<11} {'grid':>6} {'pixels':>8} {'ss':>2} {'wall s':>7} {'cpu s':>6}  disparity range (px/step)")
    for name in scenes.names():
        for ss in ((1,) if quick else (1, 2)):
            lf, wall, cpu = timed(lambda: render(name, (9, 9), (128, 128), ss))
            lo, hi = lf.attrs["disparity_range"]
            print(f"{name:<11} {'9x9':>6} {'128x128':>8} {ss:>2} {wall:7.2f} {cpu:6.2f}  [{lo:+.3f}, {hi:+.3f}]"
                  f"  depth {np.nanmin(lf.depth):.2f}-{np.nanmax(lf.depth):.2f} m")
    with numpy_caster():
        _, wall, cpu = timed(lambda: render("specular", (9, 9), (128, 128), numpy=True))
    print(f"baseline: specular 9x9 128x128 with the numpy caster and shader: wall {wall:.2f} s, cpu {cpu:.2f} s "
          "(target for the figures above: a few seconds)")
    if not quick:
        for name in ("lambertian", "specular"):
            _, wall, cpu = timed(lambda: render(name, (16, 16), (192, 384)))
            print(f"{name:<11} {'16x16':>6} {'384x192':>8} {1:>2} {wall:7.2f} {cpu:6.2f}  (target: well under 60 s)")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)

"""Depth fields from light fields: the one-pass and two-pass algorithms of Sect. 6.3.1.

:func:`estimate` is the public entry on an in-memory light field;
:func:`estimate_region` computes the depth field of one (t, s) tile from a
view loader, reading only the tile plus the margin the shears need, and is
what the ``depth_field`` stage's kernel calls.
"""

from __future__ import annotations

import numpy as np

from .criteria import APODIZATIONS, CRITERIA, apodization_window, lowest_ring
from .epi import margin, view_centre
from .grey import principal_axis, to_grey
from .occlusion import claim_nearest_first, claim_rays, no_claims, window_max
from .sweep import leaving_planes, needed_points, parabola_offset, readout, sweep, sweep_unmasked


#: Radius (px) around a sample's position within which a claimed ray removes it.
REACH = 1.0
#: A ray is owned by a nearer point when that point's disparity exceeds a candidate's by more than
#: this (pixels per view step); see :func:`~stages.depth.occlusion.claim_nearest_first`. Measured on
#: the "thin" scene (9x9 of 128², 64 shears, confidence 0.3): 0.05 / 0.1 / 0.2 gave FMC BadPix(0.07)
#: within 1 point of each other; 0.1 is about two shear steps there.
CLAIM_TOLERANCE = 0.1


def disparities(disparity_range, steps) -> np.ndarray:
    """Trial disparities, nearest first: ``steps`` values from max to min of the range."""
    dmin, dmax = check_range(disparity_range)
    if not isinstance(steps, (int, np.integer)) or isinstance(steps, bool) or steps < 2:
        raise ValueError(f"steps={steps!r} must be an integer >= 2 (the number of shears)")
    return np.linspace(dmax, dmin, int(steps))


def check_range(disparity_range) -> tuple[float, float]:
    """(dmin, dmax) from a 2-sequence, or ValueError naming the parameter."""
    try:
        dmin, dmax = (float(x) for x in disparity_range)
    except (TypeError, ValueError):
        raise ValueError(f"disparity_range={disparity_range!r} must be two numbers [dmin, dmax] "
                         "in pixels per view step") from None
    if not (np.isfinite(dmin) and np.isfinite(dmax)) or not dmin < dmax:
        raise ValueError(f"disparity_range={[dmin, dmax]} is empty: give [dmin, dmax] with dmin < dmax "
                         "(pixels per view step, positive nearer than the focus plane)")
    return dmin, dmax


def refine_minimum(cost, ds):
    """Per point of a cost volume (steps, ...): refined arg-min disparity, minimum and mean cost."""
    k = np.argmin(cost, axis=0)
    steps = cost.shape[0]
    step = (ds[0] - ds[-1]) / (steps - 1)
    c0 = np.take_along_axis(cost, k[None], 0)[0].astype(np.float64)
    cm = np.take_along_axis(cost, np.clip(k - 1, 0, steps - 1)[None], 0)[0].astype(np.float64)
    cp = np.take_along_axis(cost, np.clip(k + 1, 0, steps - 1)[None], 0)[0].astype(np.float64)
    den = cm - 2 * c0 + cp
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where((k > 0) & (k < steps - 1) & (den > 0), 0.5 * (cm - cp) / den, 0.0)
    off = np.clip(np.nan_to_num(off), -0.5, 0.5)
    return ds[k] - off * step, c0, cost.mean(axis=0, dtype=np.float64)


def _check_options(criterion, passes, apodization, fmc_gain, confidence, window, min_visible,
                   one_pass_confidence=0.02):
    if criterion not in CRITERIA:
        raise ValueError(f"criterion={criterion!r} must be one of {CRITERIA}")
    if apodization not in APODIZATIONS:
        raise ValueError(f"apodization={apodization!r} must be one of {APODIZATIONS}")
    if not isinstance(passes, (int, np.integer)) or isinstance(passes, bool) or passes < 1:
        raise ValueError(f"passes={passes!r} must be an integer >= 1 (1: Algorithm 1, 2: two-pass)")
    if not (np.isfinite(fmc_gain) and fmc_gain >= 0):
        raise ValueError(f"fmc_gain={fmc_gain!r} must be a finite number >= 0")
    for name, value in (("confidence", confidence), ("one_pass_confidence", one_pass_confidence)):
        if not 0 < value <= 1:
            raise ValueError(f"{name}={value!r} must be in (0, 1] (ratio of minimum to mean cost)")
    if not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window={window!r} must be an integer >= 1 (shear steps, Algorithm 1's w)")
    if not 0 < min_visible <= 1:
        raise ValueError(f"min_visible={min_visible!r} must be in (0, 1]")


def region_margin(disparity_range, grid, passes) -> int:
    """Pixels of context a tile needs on each side: its C-volume margin plus one shear."""
    m = margin(disparity_range, grid)
    return (2 * max(passes, 2) - 1) * m + m


def estimate_region(load, *, grid, size, region, axis, disparity_range, steps, criterion="fmc",
                    passes=2, occlusion=True, fmc_gain=1.0, apodization="none", confidence=0.3,
                    window=3, variance_threshold=1e-6, min_visible=0.1, one_pass_confidence=0.02):
    """Depth field of all views on one (t, s) region of the image.

    Parameters
    ----------
    load : callable ``load(v, u, t_lo, t_hi, s_lo, s_hi) -> ndarray (t_hi − t_lo, s_hi − s_lo, c)``
        Reads one view's pixels inside the image.
    grid : (nv, nu); size : (h, w)
        Views and pixels of the light field.
    region : (t0, t1, s0, s1)
        The tile (image rows t0..t1−1, columns s0..s1−1) to return.
    axis : ndarray (c,)
        Grey axis (:func:`~stages.depth.grey.principal_axis`), the same for all tiles.
    Other parameters
        As :func:`estimate`.

    Returns
    -------
    disparity : float32 ndarray (nv, nu, t1 − t0, s1 − s0)
        Pixels per view step, HCI sign.

    Notes
    -----
    Costs and claims live on the tile widened by (2·max(passes, 2) − 1)
    shear margins m. Whether a candidate settles depends on the nearer
    candidates whose rays meet its own (within about m pixels), and theirs
    on nearer ones again (:func:`~stages.depth.occlusion.claim_nearest_first`).
    A chain of such decisions reaching farther than the widening can make
    a tile's pixels near its border settle differently from the untiled
    run; it needs several depth layers each occluding the next within a
    few margins of the border (the tiled-equals-untiled test, two layers,
    is exact). The default tile (512 px) makes the benchmarks' light
    fields one tile.
    """
    _check_options(criterion, passes, apodization, fmc_gain, confidence, window, min_visible, one_pass_confidence)
    ds = disparities(disparity_range, steps)
    nv, nu = grid
    h, w = size
    vc, uc = view_centre(grid)
    t0, t1, s0, s1 = region
    m = margin(disparity_range, grid)
    ext = (2 * max(passes, 2) - 1) * m
    # Centre-grid region G on which costs and claims live, clipped to the image.
    g = (max(0, t0 - ext), min(h, t1 + ext), max(0, s0 - ext), min(w, s1 + ext))
    grey, g_t0, g_s0 = _load_grey(load, grid, size, g, m, axis)
    shape = (len(ds), g[1] - g[0], g[3] - g[2])
    fv = apodization_window(nv, apodization)
    fu = apodization_window(nu, apodization)
    inv_lam1 = 1.0 / lowest_ring(grid)
    fmc = criterion == "fmc"
    half = 0.5 * (ds[0] - ds[-1]) / (len(ds) - 1)
    claims = no_claims((nv, nu, shape[1], shape[2]))
    cost = np.empty(shape, np.float32)
    var = np.empty(shape, np.float32)
    common = (grey, g_t0, g_s0, g[0], g[2])
    crit = (vc, uc, fv, fu, float(fmc_gain), inv_lam1, fmc)
    dummy = np.empty((1, 1, 1), np.float32)
    nowhere = np.zeros((1, 1, 1), bool)
    dummy4 = np.empty((1, 1, 1, 1), np.float32)

    def run(dlist, use_claims, base, out, vout, need=nowhere, reach=REACH, wmax=None):
        if not use_claims and base is None:
            sweep_unmasked(*common, dlist, *crit, out, vout)
            return
        sweep(*common, dlist, *crit, claims, g[0], g[2], h, w, half, reach, use_claims, float(min_visible),
              base if base is not None else dummy, base is not None, need, out, vout,
              dummy4 if wmax is None else wmax, wmax is not None and reach == 1.0)

    wmax = None
    if passes == 1:
        _one_pass(run, ds, cost, var, claims, g, grid, size, occlusion, one_pass_confidence, window,
                  variance_threshold)
    else:
        run(ds, False, None, cost, var)
        # Planes of points near the image edge lose the samples that leave the image; nothing is
        # claimed yet, so only the image bounds are checked (reach < 0).
        need = np.empty(shape, bool)
        leaving_planes(need, g[0], g[2], ds, vc, uc, h, w)
        if need.any():
            run(ds, True, cost, cost, var, need, reach=-1.0)  # in place: a plane reads only its own base
        settled = np.zeros(shape[1:], bool)
        for _ in range(passes - 1):
            d_star, cmin, cmean = refine_minimum(cost, ds)
            candidate = ~settled & (cmean > 0) & (cmin <= confidence * cmean)
            new = claim_nearest_first(claims, g[0], g[2], np.where(candidate, d_star, np.nan), g[0], g[2], vc, uc,
                                      h, w, CLAIM_TOLERANCE, REACH)
            settled |= new
            if not occlusion:
                break
            # Only the planes that matter are re-evaluated with the claimed rays removed: those of
            # unsettled points and those the read-out of unclaimed rays of the tile consults.
            need[:] = True
            if passes == 2:
                need[:, settled] = False
                needed_points(need, g[0], g[2], ds, vc, uc, h, w, claims, g[0], g[2], t0, s0, t1 - t0, s1 - s0)
            if wmax is None:
                wmax = np.empty_like(claims)
            window_max(claims, wmax)
            run(ds, True, cost, cost, var, need, wmax=wmax)
    del grey, var, wmax
    out = np.empty((nv, nu, t1 - t0, s1 - s0), np.float32)
    readout(cost, g[0], g[2], ds, vc, uc, h, w, claims, g[0], g[2], t0, s0, out)
    return out


def _one_pass(run, ds, cost, var, claims, g, grid, size, occlusion, confidence, window, variance_threshold):
    """Algorithm 1: sweep nearest to farthest, settle a point once its minimum held for ``window`` steps."""
    vc, uc = view_centre(grid)
    h, w = size
    steps = len(ds)
    shape = cost.shape[1:]
    best = np.full(shape, np.inf)
    kbest = np.zeros(shape, int)
    total = np.zeros(shape)
    settled = np.zeros(shape, bool)
    step = (ds[0] - ds[-1]) / (steps - 1)
    for k in range(steps):
        run(ds[k:k + 1], bool(occlusion), None, cost[k:k + 1], var[k:k + 1])
        ck = cost[k].astype(np.float64)
        better = ck < best
        best[better] = ck[better]
        kbest[better] = k
        total += ck
        free = ~settled
        flat = free & (var[k] < variance_threshold)
        held = free & ~flat & (k - kbest >= window) & (best * (k + 1) <= confidence * total) & (total > 0)
        if not (flat.any() or held.any()):
            continue
        d_new = np.full(shape, np.nan)
        d_new[flat] = ds[k]
        a, b = np.nonzero(held)
        kb = kbest[a, b]
        off = np.array([parabola_offset(cost[i - 1, x, y], cost[i, x, y], cost[i + 1, x, y]) if i > 0 else 0.0
                        for i, x, y in zip(kb, a, b)])
        d_new[a, b] = ds[kb] - off * step
        claim_rays(claims, g[0], g[2], d_new, g[0], g[2], vc, uc, h, w)
        settled |= flat | held


def _load_grey(load, grid, size, g, m, axis):
    """Grey views over region ``g`` widened by ``m`` on every side, edges repeated beyond the image."""
    nv, nu = grid
    h, w = size
    a0, a1, b0, b1 = g[0] - m, g[1] + m, g[2] - m, g[3] + m
    lo_t, hi_t, lo_s, hi_s = max(0, a0), min(h, a1), max(0, b0), min(w, b1)
    grey = np.empty((nv, nu, a1 - a0, b1 - b0), np.float32)
    it, jt, is_, js = lo_t - a0, hi_t - a0, lo_s - b0, hi_s - b0
    for v in range(nv):
        for u in range(nu):
            block = grey[v, u]
            block[it:jt, is_:js] = to_grey(load(v, u, lo_t, hi_t, lo_s, hi_s), axis)
            block[:it, is_:js] = block[it, is_:js]
            block[jt:, is_:js] = block[jt - 1, is_:js]
            block[:, :is_] = block[:, is_:is_ + 1]
            block[:, js:] = block[:, js - 1:js]
    return grey, a0, b0


def estimate(lf, *, disparity_range, steps, criterion="fmc", passes=2, occlusion=True, fmc_gain=1.0,
             apodization="none", confidence=0.3, window=3, variance_threshold=1e-6, min_visible=0.1,
             one_pass_confidence=0.02):
    """Depth field D[v, u, t, s] of a light field by EPI shears (thesis Sect. 6.3.1).

    Parameters
    ----------
    lf : ndarray, shape (nv, nu, h, w, c) or (nv, nu, h, w)
        Light field (HCI order), linear values; colour is reduced to grey
        along the first principal component of the centre view's colours.
    disparity_range : (float, float)
        [dmin, dmax] in pixels per view step (HCI sign), bounding the scene.
    steps : int ≥ 2
        Number of shears, from dmax (nearest) to dmin (farthest).
    criterion : {"fmc", "variance"}
        Frequency minimization criterion (Eq. 6.1) or plane variance.
    passes : int ≥ 1
        1: Algorithm 1 (one pass); 2: the two-pass algorithm; more: repeat
        the second pass with the points settled so far.
    occlusion : bool
        Remove rays claimed by nearer settled points from later shears.
    fmc_gain : float ≥ 0
        γ of the FMC weight w(P) = 1 + γ(λ(P)/λ₁ − 1) (:func:`~stages.depth.criteria.fmc_weight`).
    apodization : {"none", "hann"}
        f_apod over the views.
    confidence : float in (0, 1]
        Two-pass algorithm: a point is a candidate to settle when its minimum
        cost ≤ confidence × its mean cost over the shears; candidates claim
        their rays nearest first, and one whose rays a nearer point already
        owns is not settled (:func:`~stages.depth.occlusion.claim_nearest_first`).
    one_pass_confidence : float in (0, 1]
        Algorithm 1: a held minimum settles when it is ≤ one_pass_confidence ×
        the mean cost over the shears swept so far.
    window : int
        Algorithm 1's w: steps a minimum must hold.
    variance_threshold : float
        Algorithm 1's shortcut: a plane with variance below it (grey units²)
        is taken at once.
    min_visible : float in (0, 1]
        Fewest rays (fraction) a plane may keep after removals to be tested
        with them removed.

    Returns
    -------
    disparity : ndarray, shape (nv, nu, h, w), float32
        Pixels per view step: a point at centre pixel (t_c, s_c) with
        disparity d is seen in view (v, u) at (t_c + d(vc − v), s_c + d(uc − u)).

    Notes
    -----
    Thesis Sect. 6.3.1 and Algorithm 1. The criterion is evaluated on the
    centre view's grid of shear planes; every settled point assigns its
    disparity to its rays in all views ("assign prev. s_xy to pixels of
    p_s"), and every other ray takes the minimum of the cost of the planes
    through it (read bilinearly from the grid). Two additions beyond the
    text, as a careful engineer would make them: the minimum is refined
    between shears by a parabola through its neighbours; settling is judged
    relative to the point's own mean cost (the thesis leaves the threshold
    open); samples are interpolated by cubic convolution; and samples that
    leave the image are treated like claimed rays (removed and filled)
    rather than repeated from the edge.

    Settling in the two-pass algorithm follows the text's order ("from the
    smallest shear, corresponding to the closest point"): the candidates
    (minimum ≤ ``confidence`` × mean) claim their rays nearest first, and a
    candidate one of whose rays (within 1 px) a nearer settled point already
    owns is not settled: it is occluded in that view, its first-pass
    minimum mixes the occluder in, and its claim would take the occluder's
    rays. It is re-evaluated in the second pass with those rays removed.
    Without that test, thin occluders fail twice: their mixed (part
    occluder, part background) pixels rarely reach a strict ratio, so they
    claim nothing, and background points beside them whose plane at a
    too-near shear slips past the occluder settle there and claim the
    background's rays. Measured on the "thin" scene (9×9 of 128², 64 shears,
    FMC): with the ratio alone 58 % of the bar pixels settled (the 1–2 px
    bars and wires almost none) and 17.5 % of the wall pixels settled at a
    wrong disparity; the nearest-first test is what makes a looser ratio
    (0.3 instead of 0.02) safe. Figures before/after: ``bench_depth_quality``.
    """
    lf = np.asarray(lf)
    if lf.ndim == 4:
        lf = lf[..., None]
    if lf.ndim != 5:
        raise ValueError(f"lf has shape {lf.shape}: expected LF[v, u, t, s, c] (rank 5) or LF[v, u, t, s]")
    nv, nu, h, w, _ = lf.shape
    if nv * nu < 2:
        raise ValueError(f"lf has {nv}x{nu} views: a depth field needs at least 2 views")
    axis = principal_axis(lf[nv // 2, nu // 2])
    return estimate_region(
        lambda v, u, a, b, c, d: lf[v, u, a:b, c:d], grid=(nv, nu), size=(h, w), region=(0, h, 0, w),
        axis=axis, disparity_range=disparity_range, steps=steps, criterion=criterion, passes=passes,
        occlusion=occlusion, fmc_gain=fmc_gain, apodization=apodization, confidence=confidence,
        window=window, variance_threshold=variance_threshold, min_visible=min_visible,
        one_pass_confidence=one_pass_confidence)

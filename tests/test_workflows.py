"""The shipped workflows: every one validates, and the demo and depth workflows really run."""

from pathlib import Path

import numpy as np
import pytest

import pipeline
from pipeline.workflow import load
from stages.acquire.lightfield import read_hci, write_hci
from stages.imageio import read_image, read_pfm
from stages.scene import default_setup, render_lightfield, scenes

ROOT = Path(__file__).resolve().parent.parent
WORKFLOWS = sorted((ROOT / "workflows").glob("*.yaml"))


def test_the_workflows_are_there():
    assert {"demo.yaml", "depth.yaml", "hologram.yaml"} <= {p.name for p in WORKFLOWS}


@pytest.mark.parametrize("path", WORKFLOWS, ids=lambda p: p.name)
def test_every_workflow_validates(path):
    wf = load(path)
    assert wf.stages, path


def test_demo_runs_end_to_end_and_writes_images(tmp_path, monkeypatch):
    # The demo as shipped, shrunk only in size so the test stays quick (the README's command
    # runs it at full size); a second run computes nothing.
    monkeypatch.chdir(tmp_path)
    small = ["capture.grid=[3, 3]", "capture.resolution=[24, 24]", "capture.focal_length_px=21",
             "view_centre.view=[1, 1]", "view_novel.view=[0.5, 1.5]"]
    run = pipeline.run(ROOT / "workflows" / "demo.yaml", overrides=small, progress=False)
    for name in ("capture_centre.png", "flash_mask.png", "disparity_centre.png", "hologram_phase.png",
                 "render_centre.png", "render_novel.png", "inverse_centre.png"):
        image = read_image(tmp_path / "out" / "demo" / name)
        assert image.size and np.isfinite(image).all() and image.max() > 0, name
    back = read_hci(tmp_path / "out" / "demo" / "inverse_lightfield")
    assert back.lightfield.shape[:2] == (3, 3)
    again = pipeline.run(ROOT / "workflows" / "demo.yaml", overrides=small, progress=False)
    assert sum(again.computed_tiles.values()) == 0
    assert again["view_novel"].key == run["view_novel"].key


def _two_planes_hci_folder(path, *, grid, resolution):
    """The "two_planes" scene rendered as an HCI-layout folder at ``path``; returns the render."""
    scene = scenes.get("two_planes")
    baseline, f_px, z_f = default_setup(scene, resolution)
    lfr = render_lightfield(scene, grid=grid, baseline=baseline, focal_length_px=f_px,
                            resolution=resolution, focus_distance=z_f, supersample=2)
    write_hci(path, lfr.lightfield, lfr.attrs)
    return lfr


def test_hologram_workflow_goes_round_trip_from_an_hci_folder(tmp_path, monkeypatch):
    # hologram.yaml on a tiny HCI folder: views at an input, a novel and a front position, and
    # the inverse mapping's HCI folder, which read_hci reads back close to the input.
    monkeypatch.chdir(tmp_path)
    lfr = _two_planes_hci_folder(tmp_path / "lightfield", grid=(3, 3), resolution=(16, 16))
    pipeline.run(ROOT / "workflows" / "hologram.yaml", progress=False,
                 overrides=["depth.steps=16", "holo.sets=2", "view_input.view=[1, 1]", "view_novel.view=[0.5, 1.5]",
                            "holo.chunk=256", "holo_exact.chunk=256"])
    for name in ("view_input.png", "view_novel.png", "view_front_10cm.png"):
        image = read_image(tmp_path / "out" / "hologram" / name)
        assert np.isfinite(image).all() and image.max() > 0, name
    back = read_hci(tmp_path / "out" / "hologram" / "inverse_lightfield")
    assert back.lightfield.shape == lfr.lightfield.shape
    inner = (slice(None), slice(None), slice(2, -2), slice(2, -2))
    # 8-bit sRGB round trip of two textured planes through estimated depth at the workflow's
    # oversampling 2 and 16 x 16 views: measured 21.5 dB (bench_roundtrip: 37 dB at oversampling
    # 4 and 32 x 32 views); a view mapped to the wrong place or brightness reads < 15 dB
    err = np.mean((back.lightfield[inner] - read_hci(tmp_path / "lightfield").lightfield[inner]) ** 2)
    assert 10 * np.log10(1 / err) > 19


def test_depth_workflow_reads_an_hci_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    lfr = _two_planes_hci_folder(tmp_path / "lightfield", grid=(9, 9), resolution=(32, 32))
    pipeline.run(ROOT / "workflows" / "depth.yaml", overrides=["depth.steps=32"], progress=False)
    disparity = read_pfm(tmp_path / "out" / "depth" / "disparity_centre.pfm")
    truth = lfr.disparity[4, 4]
    inner = (slice(4, -4), slice(4, -4))
    # two textured planes at +-1.8 px (8-bit sRGB views): the median pixel is within 0.05 px and
    # most are within 0.1 px (the misses sit at the occlusion edge, a wide band at 32 x 32)
    error = np.abs(disparity[inner] - truth[inner])
    assert np.ptp(truth) > 3.0
    assert np.median(error) < 0.05 and np.mean(error < 0.1) > 0.6

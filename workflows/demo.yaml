# The main job: the whole design-card chain on the bundled device simulator.
#
#   holoflow run workflows/demo.yaml
#
# acquire   a 5x5 light field of a synthetic scene, captured by the simulated colour camera
#           under the spatially adaptive flash (ToF depth -> filtered -> reprojected -> mask),
#           over Modbus TCP from a simulator this stage starts on a free port (thesis ch. 7)
# depth     the depth field of every view by the frequency minimization criterion (Sect. 6.3.1)
# holo      the hologram, tile by tile, split into 2 speckle-reducing sets (Sect. 6.3.2);
#           corresponding sources snapped to one point, so views between the cameras are coherent,
#           and 3x3 sub-tiles per tile that emit what their centre sees (visibility: 3), so that
#           depth edges in views between the cameras are neither dark nor double-exposed
# holo_exact  the same with every source on its own ray (snap: false): what the inverse mapping
#           reads back at the input cameras (snapping would shift odd views by up to half a pixel)
# inverse   the hologram mapped back to a 5x5 light field (Sect. 6.5-6.6)
# views     the wave camera: the centre view and a novel view between the cameras (Sect. 4.4)
#
# Images land in out/demo/ (relative to where you run it); nodes in ./.holoflow.
# Run it again and nothing is recomputed; kill it and run it again and it resumes.
schema_version: 1
description: acquire -> depth field -> hologram sets -> inverse mapping -> render, on the simulator
store: ./.holoflow
stages:
  calibration:
    uses: acquire.calibration
  capture:
    uses: acquire.capture
    inputs: {calibration: calibration}
    params:
      device: simulated
      scene: lambertian
      grid: [5, 5]
      resolution: [48, 48]
      focal_length_px: 42
      baseline: 5 cm
      focus_distance: 2 m
      depth_range: [1 m, 4 m]
      seed: 0
    exports:
      - {array: lightfield, select: [2, 2], to: out/demo/capture_centre.png}
      - {array: mask, to: out/demo/flash_mask.png}
      - {array: tof_depth, to: out/demo/tof_depth.png, colormap: true}
  depth:
    uses: depth_field
    inputs: {lightfield: capture}
    params: {steps: 32}
    exports:
      - {array: disparity, select: [2, 2], to: out/demo/disparity_centre.png, colormap: true}
      - {array: disparity, select: [2, 2], to: out/demo/disparity_centre.pfm}
  holo:
    uses: hologram
    inputs: {lightfield: capture, depth: depth}
    params: {sets: 2, visibility: 3}
    exports:
      - {array: field, select: [0, 1], to: out/demo/hologram_amplitude.png, part: amplitude, normalize: true}
      - {array: field, select: [0, 1], to: out/demo/hologram_phase.png, part: phase, normalize: true}
  holo_exact:
    uses: hologram
    inputs: {lightfield: capture, depth: depth}
    params: {sets: 2, snap: false}
  inverse:
    uses: inverse
    inputs: {hologram: holo_exact}
    exports:
      - {array: lightfield, select: [2, 2], to: out/demo/inverse_centre.png}
      - {array: lightfield, to: out/demo/inverse_lightfield, format: hci}
  view_centre:
    uses: render
    inputs: {hologram: holo}
    params: {view: [2, 2]}
    exports:
      - {array: image, to: out/demo/render_centre.png}
      - {array: image, to: out/demo/render_centre.exr}
  view_novel:
    uses: render
    inputs: {hologram: holo}
    params: {view: [1.5, 2.5]}
    exports:
      - {array: image, to: out/demo/render_novel.png}

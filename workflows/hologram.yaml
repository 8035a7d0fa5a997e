# Light-field folder -> depth field -> hologram (+ speckle sets) -> wave-camera views, and the
# inverse mapping back to a light field exported as an HCI folder (thesis Sect. 6.3-6.6;
# camera Sect. 4.4).
#
#   holoflow run workflows/hologram.yaml --set lightfield.path=/data/hci/boxes
#
# lightfield.path: an HCI 4D light field benchmark folder or an image folder with its sidecar.
# The hologram's wavelengths and pitch are derived from the light field (three wavelengths in
# the ratio 633:532:450 nm, lambda_red = b / (oversampling f_px)); `holo.sets` hologram sets
# are rendered and summed in intensity. Views: `view: [v, u]` places a sensor-shifted camera
# on the camera grid (fractional = a novel viewpoint); `position`/`look_at` place it anywhere
# in front of the hologram (z >= 0). Images are written as 16-bit PNG and float EXR (linear).
#
# Two holograms: `holo` snaps corresponding sources onto one point (coherent views between the
# cameras) and emits from 3x3 sub-tiles per tile what each one's centre sees (`visibility: 3`:
# no dark or double-exposed bands along depth edges in views between the cameras);
# `holo_exact` keeps every source on its own ray (snap: false), which is what the inverse
# mapping reads back at the input cameras (snapping shifts odd views by up to 1/2 px).
#
# Cost: a 9x9 HCI light field of 512x512 views gives a ~12k x 12k hologram (two of them here);
# the layered evaluator and 1024-sample chunks keep each to one pass over each chunk's ~1e6
# sources.
schema_version: 1
store: ./.holoflow
stages:
  lightfield:
    uses: acquire.lightfield
    params: {path: ./lightfield}
  depth:
    uses: depth_field
    inputs: {lightfield: lightfield}
    params: {steps: 64, criterion: fmc, passes: 2}
  holo:
    uses: hologram
    inputs: {lightfield: lightfield, depth: depth}
    params: {oversampling: 2.0, sets: 4, overlap: 0.25, evaluator: layered, tolerance: 0.01, chunk: 1024,
             visibility: 3}
  view_input:
    uses: render
    inputs: {hologram: holo}
    params: {view: [4, 4]}
    exports:
      - {array: image, to: out/hologram/view_input.png, bits: 16}
      - {array: image, to: out/hologram/view_input.exr}
  view_novel:
    uses: render
    inputs: {hologram: holo}
    params: {view: [3.5, 4.5]}
    exports:
      - {array: image, to: out/hologram/view_novel.png, bits: 16}
      - {array: image, to: out/hologram/view_novel.exr}
  view_front:
    uses: render
    inputs: {hologram: holo}
    params: {position: [0.0, 0.0, 0.1], look_at: [0.0, 0.0, -1.0], supersample: 2}
    exports:
      - {array: image, to: out/hologram/view_front_10cm.png, bits: 16}
  holo_exact:
    uses: hologram
    inputs: {lightfield: lightfield, depth: depth}
    params: {oversampling: 2.0, sets: 2, overlap: 0.25, evaluator: layered, tolerance: 0.01, chunk: 1024, snap: false}
  inverse:
    uses: inverse
    inputs: {hologram: holo_exact}
    exports:
      - {array: lightfield, to: out/hologram/inverse_lightfield, format: hci}

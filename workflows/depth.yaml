# Light-field folder -> depth field (thesis Sect. 6.3.1) -> disparity maps.
#
#   holoflow run workflows/depth.yaml --set lightfield.path=/data/hci/boxes
#
# lightfield.path: an HCI 4D light field benchmark folder (input_Cam000.png ..., parameters.cfg),
# or a folder of images / raw frames with its YAML sidecar (stages/acquire/lightfield.py).
# The disparity range comes from the folder's parameters; override with
# --set depth.disparity_range=[-2,2].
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
    exports:
      - {array: disparity, select: [4, 4], to: out/depth/disparity_centre.pfm}
      - {array: disparity, select: [4, 4], to: out/depth/disparity_centre.png, colormap: true}
      - {array: depth, select: [4, 4], to: out/depth/depth_centre.exr}
      - {array: disparity, to: "out/depth/views/disparity_{0}_{1}.pfm"}

"""Build docs/demo.png, the README's picture, from the demo's exports in out/demo/.

    holoflow run workflows/demo.yaml && python docs/make_figure.py
"""

import sys
from pathlib import Path

import cv2
import numpy as np

from stages.imageio import read_image, write_image

PANELS = [
    ("capture_centre.png", "captured (flash)"),
    ("flash_mask.png", "flash mask"),
    ("disparity_centre.png", "depth field"),
    ("hologram_phase.png", "hologram phase"),
    ("render_centre.png", "wave camera"),
    ("render_novel.png", "novel view"),
    ("inverse_centre.png", "inverse mapping"),
]
SIDE = 192


def panel(path: Path, label: str) -> np.ndarray:
    img = read_image(path)[..., :3]
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    h, w = img.shape[:2]
    scale = SIDE / max(h, w)
    interp = cv2.INTER_NEAREST if scale >= 1 else cv2.INTER_AREA
    img = cv2.resize(img, (round(w * scale), round(h * scale)), interpolation=interp)
    tile = np.zeros((SIDE + 24, SIDE, 3), np.uint8)
    y0, x0 = (SIDE - img.shape[0]) // 2, (SIDE - img.shape[1]) // 2
    tile[y0:y0 + img.shape[0], x0:x0 + img.shape[1]] = np.round(np.clip(img, 0, 1) * 255)
    cv2.putText(tile, label, (4, SIDE + 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return tile


def main(out_dir="out/demo", target="docs/demo.png") -> int:
    out_dir = Path(out_dir)
    tiles = [panel(out_dir / name, label) for name, label in PANELS]
    gap = np.zeros((SIDE + 24, 4, 3), np.uint8)
    row = np.concatenate([t for tile in tiles for t in (tile, gap)][:-1], axis=1)
    write_image(target, row, bits=8)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))

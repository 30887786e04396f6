"""Counts the pixels of an rviz screenshot near the organ model's marker colours (rviz_check).

Only the 3D view is analysed (the window geometry is fixed by config/rviz/organ_model.rviz: the
render panel spans about x in [30 %, 98 %], y in [10 %, 95 %] of the 1280 x 800 screen), so that
the user interface (blue text, icons) cannot pass for an organ.
Layer colours (markers.cpp layerColor): nucleus red, derm green, skin blue, saturated; organ
surfaces (organColor) are pale and translucent over them. Shading changes the values of a colour,
not its hue, so a layer class is "this channel exceeds both others by a margin".
Exit status 0 when the view has been rendered (enough of the background colour 30, 30, 30) and the
skin layer covers at least MIN_PIXELS pixels; prints every count.
"""
import subprocess
import sys

import numpy as np

MIN_PIXELS = 300
MIN_BACKGROUND = 20000


def load_rgb(path):
    size = subprocess.run(["identify", "-format", "%w %h", path], check=True,
                          capture_output=True, text=True).stdout.split()
    w, h = int(size[0]), int(size[1])
    raw = subprocess.run(["convert", path, "-depth", "8", "rgb:-"], check=True,
                         capture_output=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3).astype(np.int32)


def main():
    img = load_rgb(sys.argv[1])
    h, w = img.shape[:2]
    view = img[int(0.10 * h):int(0.95 * h), int(0.30 * w):int(0.98 * w)]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    margin = 50
    classes = {
        "nucleus_red": (r > 100) & (r > g + margin) & (r > b + margin),
        "derm_green": (g > 100) & (g > r + margin) & (g > b + margin),
        "skin_blue": (b > 100) & (b > r + margin) & (b > g + margin),
        "surface_pale": (r > 60) & (g > 60) & (b > 40) & (np.maximum(np.maximum(r, g), b)
                                                          - np.minimum(np.minimum(r, g), b) < 45)
                        & ((r + g + b) > 250),
        "background": (abs(r - 30) < 4) & (abs(g - 30) < 4) & (abs(b - 30) < 4),
    }
    counts = {k: int(v.sum()) for k, v in classes.items()}
    total = view.shape[0] * view.shape[1]
    for k, v in counts.items():
        print("%-14s %8d pixels (%5.2f %% of the 3D view)" % (k, v, 100.0 * v / total))
    rendered = counts["background"] >= MIN_BACKGROUND
    ok = rendered and counts["skin_blue"] >= MIN_PIXELS
    if not rendered:
        print("the 3D view is not rendered yet")
    print("colours present" if ok else "colours MISSING (need >= %d skin pixels)" % MIN_PIXELS)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Counts the pixels of a screenshot near the organ model's marker colours (rviz_check).

Layer colours (markers.cpp layerColor): nucleus red, derm green, skin blue; organ surfaces
(organColor) are translucent over them, so a class is a dominance test on the channels rather than
an exact colour (the shading of the spheres and the blending change the values, not the hue).
Exit status 0 when the skin layer (the visible one from outside) and at least one organ surface
colour cover enough pixels; prints every count.
"""
import subprocess
import sys

import numpy as np

MIN_PIXELS = 300


def load_rgb(path):
    size = subprocess.run(["identify", "-format", "%w %h", path], check=True,
                          capture_output=True, text=True).stdout.split()
    w, h = int(size[0]), int(size[1])
    raw = subprocess.run(["convert", path, "-depth", "8", "rgb:-"], check=True,
                         capture_output=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3).astype(np.int32)


def main():
    img = load_rgb(sys.argv[1])
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    classes = {
        # layer 0 (nucleus) red, layer 1 (derm) green, layer 2 (skin) blue
        "layer0_red": (r > 110) & (r > g + 60) & (r > b + 60),
        "layer1_green": (g > 100) & (g > r + 40) & (g > b + 40),
        "layer2_blue": (b > 110) & (b > r + 40) & (b > g + 20),
        # organ 0 surface (0.95, 0.60, 0.45) and organ 1 (0.60, 0.75, 0.95) over the dark background
        "organ0_surface": (r > 70) & (r > g + 15) & (g > b + 5) & (r < b + 200),
        "organ1_surface": (b > 70) & (b > g + 5) & (g > r + 5),
        "background": (abs(r - 30) < 6) & (abs(g - 30) < 6) & (abs(b - 30) < 6),
    }
    counts = {k: int(v.sum()) for k, v in classes.items()}
    total = img.shape[0] * img.shape[1]
    for k, v in counts.items():
        print("%-16s %8d pixels (%.2f %%)" % (k, v, 100.0 * v / total))
    ok = counts["layer2_blue"] >= MIN_PIXELS and (
        counts["organ0_surface"] >= MIN_PIXELS or counts["organ1_surface"] >= MIN_PIXELS)
    print("colours present" if ok else "colours MISSING (need >= %d pixels)" % MIN_PIXELS)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Counts the pixels of an rviz screenshot near the organ model's marker colours (rviz_check).

    rviz_colours.py [--profile organ_model|phantom] SHOT.png

Only the 3D view is analysed (the window geometry is fixed by the rviz configs: a 1280 x 800
window whose render panel spans about x in [30 %, 98 %], y in [10 %, 95 %] of the screen), so that
the user interface (blue text, icons) cannot pass for an organ.
Layer colours (markers.cpp layerColor): nucleus red, derm green, skin blue, saturated; organ
surfaces (organColor, or the patient config's `surface.color`) are translucent over them. Shading
changes the values of a colour, not its hue, so a layer class is "this channel exceeds both others
by a margin".
Profiles (what must be on screen, besides the rendered background 30, 30, 30 of both configs):
  organ_model  test/ros/sphere_demo.yaml: the skin (blue) particles of the blob and the liver;
  phantom      config/patients/phantom.yaml through launch/phantom.launch (organ surfaces, no
               particle markers): the lungs' pink surfaces (markers.cpp anatomyStyle, seen
               through the faint body: a dull pink, e.g. 101, 80, 79), the dark red of the liver
               (surface colour 0.55, 0.22, 0.18 at alpha 0.85, e.g. 115, 56, 46) and of the
               opaque heart obstacle (e.g. 180, 39, 39), and the tumour's bright yellow (the GTV
               target's surface, e.g. 200, 165, 74).
The minimum counts lie well above what the view shows without any organ marker (the patient axes:
about 350 blue and 270 red pixels; nothing pink or yellow) and below what it shows with them
(measured: organ_model 12746 skin pixels; phantom, docs/screenshot.png: 22382 lung, 15920 red
organ and 327 tumour pixels).
Exit status 0 when every required class has at least its minimum count; prints every count.
"""
import argparse
import subprocess
import sys

import numpy as np

MIN_BACKGROUND = 20000
# profile -> {class: minimum pixels}
PROFILES = {
    "organ_model": {"skin_blue": 3000},
    "phantom": {"lung_pink": 8000, "red_organ": 3000, "tumour_yellow": 100},
}


def load_rgb(path):
    size = subprocess.run(["identify", "-format", "%w %h", path], check=True,
                          capture_output=True, text=True).stdout.split()
    w, h = int(size[0]), int(size[1])
    raw = subprocess.run(["convert", path, "-depth", "8", "rgb:-"], check=True,
                         capture_output=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3).astype(np.int32)


def classify(view):
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    margin = 50
    return {
        "nucleus_red": (r > 100) & (r > g + margin) & (r > b + margin),
        "derm_green": (g > 100) & (g > r + margin) & (g > b + margin),
        "skin_blue": (b > 100) & (b > r + margin) & (b > g + margin),
        "lung_pink": (r > 90) & (r - g >= 12) & (r - g <= 40) & (abs(g - b) <= 12),
        "red_organ": (r > 80) & (r >= np.maximum(g, b) + 45),
        "tumour_yellow": (r > 150) & (g > 110) & (10 * b < 6 * g) & (r >= g),
        "surface_pale": (r > 60) & (g > 60) & (b > 40) & (np.maximum(np.maximum(r, g), b)
                                                          - np.minimum(np.minimum(r, g), b) < 45)
                        & ((r + g + b) > 250),
        "background": (abs(r - 30) < 4) & (abs(g - 30) < 4) & (abs(b - 30) < 4),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=sorted(PROFILES), default="organ_model")
    parser.add_argument("shot")
    args = parser.parse_args()
    img = load_rgb(args.shot)
    h, w = img.shape[:2]
    view = img[int(0.10 * h):int(0.95 * h), int(0.30 * w):int(0.98 * w)]
    counts = {k: int(v.sum()) for k, v in classify(view).items()}
    total = view.shape[0] * view.shape[1]
    for k, v in counts.items():
        print("%-14s %8d pixels (%5.2f %% of the 3D view)" % (k, v, 100.0 * v / total))
    rendered = counts["background"] >= MIN_BACKGROUND
    if not rendered:
        print("the 3D view is not rendered yet (need >= %d background pixels)" % MIN_BACKGROUND)
    missing = [k for k, n in PROFILES[args.profile].items() if counts[k] < n]
    for k in missing:
        print("%s MISSING (need >= %d pixels)" % (k, PROFILES[args.profile][k]))
    ok = rendered and not missing
    print("%s: colours present" % args.profile if ok else "%s: colours MISSING" % args.profile)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Records dlib's own 68-point output on a few images, for tests/detect_dlib_reference.rs.

What it writes (tests/fixtures/detect/):
  astronaut_face.png   crop of scikit-image's `astronaut` (Eileen Collins, a NASA
                       photograph in the public domain), RGB, 200x200
  astronaut_tilted.png the same crop turned by 25 degrees (generated from it), gray
  synthetic_face.png   a face drawn by this script (ellipses, smoothed), gray
  dlib_reference.json  per image and face box: dlib's 68 points (integers, as
                       dlib's Python API returns them), plus the boxes dlib's own
                       HOG detector finds and the SHA-256 of the model used

Set up and run (from the repository root):
  pip install dlib-bin numpy pillow scikit-image
  apt-get install libdlib-data        # /usr/share/dlib/shape_predictor_68_face_landmarks.dat
  python3 tools/record_dlib_reference.py [--model PATH]

Gray images are given to dlib as 2-D uint8 arrays; the RGB crop is given as an
RGB array, for which dlib takes the intensity (r + g + b) / 3 (integer division).
Face boxes are dlib rectangles (left, top, right, bottom), inclusive pixel
coordinates, origin at the top-left pixel's centre, x right, y down.
"""

import argparse
import hashlib
import json
import os

import dlib
import numpy as np
from PIL import Image, ImageDraw, ImageFilter
import skimage.data

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "fixtures", "detect")


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def dlib_gray(rgb):
    return (rgb.astype(np.uint32).sum(axis=2) // 3).astype(np.uint8)


def synthetic_face():
    """A frontal face drawn with ellipses (head, eyes, brows, nose, mouth), smoothed."""
    img = Image.new("L", (200, 200), 40)
    d = ImageDraw.Draw(img)
    d.ellipse((45, 30, 155, 175), fill=190)  # head
    for cx in (75, 125):
        d.ellipse((cx - 14, 78, cx + 14, 92), fill=245)  # eye white
        d.ellipse((cx - 6, 79, cx + 6, 91), fill=35)  # iris
        d.line((cx - 17, 68, cx + 15, 64), fill=70, width=4)  # brow
    d.polygon([(100, 92), (90, 125), (110, 125)], fill=150)  # nose
    d.ellipse((88, 120, 112, 130), fill=110)  # nostrils shadow
    d.chord((75, 135, 125, 160), 0, 180, fill=90)  # mouth
    d.line((75, 145, 125, 145), fill=60, width=3)
    img = img.filter(ImageFilter.GaussianBlur(2.0))
    return np.asarray(img, dtype=np.uint8)


def boxes_around(base, width, height):
    """The detector's box (or a given one) and variants: shifted, scaled, off the edge."""
    l, t, r, b = base
    w = r - l
    out = [base]
    out.append((l + w // 10, t - w // 12, r + w // 10, b - w // 12))
    out.append((l - w // 5, t - w // 5, r + w // 5, b + w // 5))
    out.append((l + w // 8, t + w // 8, r - w // 8, b - w // 8))
    out.append((-w // 3, -w // 4, -w // 3 + w, -w // 4 + w))  # partly outside, top-left
    out.append((width - 2 * w // 3, height - w // 2, width - 2 * w // 3 + w, height - w // 2 + w))
    return [tuple(int(v) for v in box) for box in out]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
    args = ap.parse_args()
    predictor = dlib.shape_predictor(args.model)
    detector = dlib.get_frontal_face_detector()
    os.makedirs(OUT, exist_ok=True)

    astro = skimage.data.astronaut()[10:210, 120:320]  # rows, cols: the face and some margin
    astro = np.ascontiguousarray(astro)
    tilted = np.asarray(Image.fromarray(dlib_gray(astro)).rotate(25, resample=Image.BILINEAR, fillcolor=128))
    synth = synthetic_face()

    images = [
        ("astronaut_face.png", astro, "rgb"),
        ("astronaut_tilted.png", tilted, "gray"),
        ("synthetic_face.png", synth, "gray"),
    ]
    record = {
        "dlib_version": dlib.__version__,
        "model_sha256": sha256(args.model),
        "model_bytes": os.path.getsize(args.model),
        "convention": "boxes [left, top, right, bottom] (dlib rectangle, inclusive); points [x, y] pixels, "
        "origin at the top-left pixel's centre, x right, y down; dlib rounds points to integers",
        "images": [],
    }
    for name, arr, kind in images:
        Image.fromarray(arr).save(os.path.join(OUT, name), optimize=True)
        gray = dlib_gray(arr) if kind == "rgb" else arr
        h, w = gray.shape
        dets, scores, _ = detector.run(gray, 1, 0.0)
        found = [[d.left(), d.top(), d.right(), d.bottom()] for d in dets]
        base = tuple(found[0]) if found else (w // 5, h // 5, w - w // 5, h - h // 5)
        cases = []
        for box in boxes_around(base, w, h):
            rect = dlib.rectangle(*box)
            shape = predictor(gray, rect)
            pts = [[shape.part(i).x, shape.part(i).y] for i in range(shape.num_parts)]
            cases.append({"box": list(box), "input": "gray", "points": pts})
        if kind == "rgb":
            # dlib's own RGB path (intensity = (r + g + b) / 3) on the first box.
            rect = dlib.rectangle(*base)
            shape = predictor(arr, rect)
            pts = [[shape.part(i).x, shape.part(i).y] for i in range(shape.num_parts)]
            cases.append({"box": list(base), "input": "rgb", "points": pts})
        record["images"].append(
            {"file": name, "width": w, "height": h, "dlib_detections": found,
             "dlib_scores": [float(s) for s in scores], "cases": cases}
        )
        print(name, w, h, "dlib detector:", found, "cases:", len(cases))
    with open(os.path.join(OUT, "dlib_reference.json"), "w") as f:
        json.dump(record, f, separators=(",", ":"))
        f.write("\n")


if __name__ == "__main__":
    main()

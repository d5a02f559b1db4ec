#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz targets into fuzz/seeds/<target>/.

The committed corpora (fuzz/corpus/<target>/) are these seeds grown by the
campaigns and minimised with `cargo fuzz cmin`; rerun this only to start a
corpus afresh. Everything here is made up (the bundled example's landmarks
at most); no dev caricature data.
"""
import io
import json
import os
import struct
import subprocess
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "fuzz", "seeds")


def write(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def example_points():
    with open(os.path.join(ROOT, "assets/example/caricature.txt")) as f:
        return [[float(v) for v in l.split()] for l in f if l.strip() and not l.startswith("#")]


def landmarks():
    pts = example_points()
    write("landmarks_txt", "example.txt", "".join(f"{x} {y}\n" for x, y in pts))
    write("landmarks_txt", "comments_commas.txt",
          "# a comment\n\n" + "".join(f"{x},{y}\n" for x, y in pts))
    write("landmarks_txt", "short.txt", "1 2\n3 4\n")
    pts_text = "version: 1\nn_points: 68\n{\n" + "".join(f"{x + 1} {y + 1}\n" for x, y in pts) + "}\n"
    write("landmarks_pts", "example.pts", pts_text)
    write("landmarks_pts", "no_count.pts", "version: 1\n{\n" + "".join(f"{x} {y}\n" for x, y in pts) + "}\n")
    write("landmarks_pts", "bad_count.pts", "version: 1\nn_points: 3\n{\n1 2\n}\n")
    write("landmarks_json", "example.json", json.dumps({"image_size": [512, 512], "points": pts}))
    write("landmarks_json", "no_size.json", json.dumps({"points": pts[:10]}))
    return pts


def session(pts):
    s = {"version": 1, "image_path": "face.png", "landmarks": pts,
         "settings": {"lambda": 0.01, "iterations": 4, "exaggeration": 1.5, "symmetry": True}}
    write("session", "example.session.json", json.dumps(s, indent=2))
    s["image_path"] = None
    s["settings"]["iterations"] = 0
    write("session", "bad_settings.session.json", json.dumps(s))


OBJ = """# a cube with texture coordinates
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
f 1/1 2/2 3/3 4/4
f 5/1 8/4 7/3 6/2
f 1 5 6 2
f -6/-4 -5/-3 -1/-2 -2/-1
f 3//1 7//2 8//3 4//4
f 1 4 8 5
"""


def obj():
    write("obj", "cube.obj", OBJ)
    write("obj", "triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")


def ict_zip():
    readme = ("# ICT-FaceKit\n\n## Multi-PIE 68 point facial landmarks indices\n\n"
              + ", ".join(str(k % 8) for k in range(68))
              + "\n\n## Right extended jawline\n\n0, 1, 2\n\n## Left extended jawline\n\n5, 6, 7\n")
    for name, method in [("stored.zip", zipfile.ZIP_STORED), ("deflated.zip", zipfile.ZIP_DEFLATED)]:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", method) as z:
            z.writestr("ICT-FaceKit-master/README.md", readme)
            z.writestr("ICT-FaceKit-master/FaceXModel/generic_neutral_mesh.obj", OBJ)
            z.writestr("ICT-FaceKit-master/FaceXModel/jawOpen.obj", OBJ)
            z.writestr("ICT-FaceKit-master/FaceXModel/identity000.obj", OBJ)
            z.writestr("ICT-FaceKit-master/FaceXModel/vertex_indices.json",
                       json.dumps({"expressions": ["jawOpen", "eyeBlink_L"]}))
        write("ict_zip", name, buf.getvalue())


def cache():
    """A deformation-space payload (src/deformation/cache.rs's layout) of a
    tetrahedron with one basis model."""
    u64 = lambda v: struct.pack("<Q", v)
    u32 = lambda v: struct.pack("<I", v)
    f64 = lambda v: struct.pack("<d", v)
    blob = lambda b: u64(len(b)) + b

    def mat(rows, cols, values):
        return u64(rows) + u64(cols) + b"".join(f64(v) for v in values)

    pos = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    tris = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    n, m = len(pos), 1
    out = u64(n) + b"".join(f64(c) for p in pos for c in p)
    out += u64(len(tris)) + b"".join(u32(i) for t in tris for i in t)
    out += b"".join(u32(k % n) for k in range(68))
    out += u64(2) + u32(0) + u32(1) + u64(1) + u32(2)
    out += blob(json.dumps({"identity_modes": 1, "identity_amplitude": 2.0, "expression_count": 0}).encode())
    out += u64(m) + blob(b"identity000")
    out += mat(3 * n, m, [0.01 * k for k in range(3 * n * m)])
    out += mat(6 * n, m, [0.02 * k for k in range(6 * n * m)])
    out += mat(2 * m, 2 * m, [1.0, 0.0, 0.0, 1.0])
    write("deformation_cache", "tetrahedron.payload", out)


def dlib():
    """A 68-point model in dlib's serialisation (tests/detect_model_format.rs)."""
    def integer(v):
        mag = abs(v)
        b = bytearray()
        while True:
            b.append(mag & 0xFF)
            mag >>= 8
            if mag == 0:
                break
        return bytes([len(b) | (0x80 if v < 0 else 0)]) + bytes(b)

    def flt(v):
        return integer(round(v * (1 << 20))) + integer(-20)

    def column(values, new_format=True):
        n = len(values)
        head = integer(-n) + integer(-1) if new_format else integer(n) + integer(1)
        return head + b"".join(flt(v) for v in values)

    mean = [c for k in range(68) for c in (0.05 + (k % 10) / 10, 0.05 + (k // 10) / 7)]
    dim = len(mean)
    shift = lambda dx, dy: [dx if i % 2 == 0 else dy for i in range(dim)]
    splits = [(0, 1, 10.0), (1, 0, 300.0), (0, 1, -300.0)]
    leaves = [shift(0, 0.25), shift(0.125, 0), shift(-0.125, 0), shift(0, -0.25)]
    out = integer(1) + column(mean)
    out += integer(1) + integer(1)  # one level, one tree
    out += integer(len(splits)) + b"".join(integer(a) + integer(b) + flt(t) for a, b, t in splits)
    out += integer(len(leaves)) + b"".join(column(l, i % 2 == 0) for i, l in enumerate(leaves))
    out += integer(1) + integer(2) + integer(0) + integer(1)  # anchors
    out += integer(1) + integer(2) + flt(0) + flt(0) + flt(-0.03125) + flt(0.5)  # offsets
    write("dlib_model", "small.dat", out)


def images():
    d = os.path.join(OUT, "image")
    os.makedirs(d, exist_ok=True)
    for ext in ["png", "jpg", "gif", "bmp", "webp"]:
        subprocess.run(["convert", "-size", "5x3", "gradient:red-blue",
                        os.path.join(d, f"gradient.{ext}")], check=True)
    subprocess.run(["convert", "-size", "4x2", "xc:green", "-orient", "RightTop",
                    os.path.join(d, "oriented.jpg")], check=True)


def recording():
    llf = ("Timecode,BlendShapeCount,EyeBlinkLeft,JawOpen,MouthSmileRight,BrowInnerUp,HeadYaw,"
           "HeadPitch,HeadRoll,LeftEyeYaw,LeftEyePitch,LeftEyeRoll,RightEyeYaw,RightEyePitch,RightEyeRoll\n")
    for f in range(4):
        llf += f"10:20:30:{f:02d}.{f * 125:03d},61," + ",".join(f"{0.1 * (f + k) % 1:.3f}" for k in range(13)) + "\n"
    write("recording", "live_link_face.csv", llf)
    write("recording", "plain.csv", "time,eyeBlinkRight,mood,jawopen,cheekPuff\n0.5,0,3,0,1\n1.5,1,4,0.5,0\n2,1,1,1,1\n")


if __name__ == "__main__":
    pts = landmarks()
    session(pts)
    obj()
    ict_zip()
    cache()
    dlib()
    images()
    recording()

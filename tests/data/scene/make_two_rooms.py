#!/usr/bin/env python3
"""Writes two_rooms/: a hand-made Structured3D scene (two 4 x 3 m rooms joined by a door,
2.8 m high) with one panorama. Run by hand: python3 make_two_rooms.py"""
import json, os, struct, zlib

H = 2800.0
junctions, lines, planes, plane_lines = [], [], [], []


def junction(p):
    p = tuple(float(v) for v in p)
    if p not in junctions:
        junctions.append(p)
    return junctions.index(p)


def line(a, b):
    key = (min(a, b), max(a, b))
    if key not in lines:
        lines.append(key)
    return lines.index(key)


def plane(ptype, normal, point, loops):
    offset = -sum(n * p for n, p in zip(normal, point))
    ids = []
    for loop in loops:
        js = [junction(p) for p in loop]
        ids += [line(js[k], js[(k + 1) % len(js)]) for k in range(len(js))]
    planes.append({"ID": len(planes), "type": ptype, "normal": list(normal), "offset": offset})
    plane_lines.append(ids)
    return len(planes) - 1


def rect_room(x0, x1, y0, y1, holes):
    ids = [plane("floor", (0, 0, 1), (x0, y0, 0), [[(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)]]),
           plane("ceiling", (0, 0, -1), (x0, y0, H), [[(x0, y0, H), (x0, y1, H), (x1, y1, H), (x1, y0, H)]])]
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for k in range(4):
        (ax, ay), (bx, by) = corners[k], corners[(k + 1) % 4]
        dx, dy = (bx - ax), (by - ay)
        n = (-dy / max(abs(dx), abs(dy)), dx / max(abs(dx), abs(dy)), 0)
        loops = [[(ax, ay, 0), (bx, by, 0), (bx, by, H), (ax, ay, H)]] + holes.get(k, [])
        ids.append(plane("wall", n, (ax, ay, 0), loops))
    return ids


door = [(4000, 1000, 0), (4000, 1900, 0), (4000, 1900, 2000), (4000, 1000, 2000)]
door_plane = plane("wall", (-1, 0, 0), door[0], [door])
room0 = rect_room(0, 4000, 0, 3000, {1: [door]})
room1 = rect_room(4000, 8000, 0, 3000, {3: [door]})
semantics = [{"ID": 0, "type": "living room", "planeID": room0},
             {"ID": 1, "type": "bedroom", "planeID": room1},
             {"ID": 2, "type": "door", "planeID": [door_plane]}]
doc = {
    "junctions": [{"ID": i, "coordinate": list(p)} for i, p in enumerate(junctions)],
    "lines": [{"ID": i, "point": list(junctions[a]), "direction": [junctions[b][k] - junctions[a][k] for k in range(3)]}
              for i, (a, b) in enumerate(lines)],
    "planes": planes,
    "semantics": semantics,
    "planeLineMatrix": [[1 if l in pl else 0 for l in range(len(lines))] for pl in plane_lines],
    "lineJunctionMatrix": [[1 if j in ln else 0 for j in range(len(junctions))] for ln in lines],
}
here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "two_rooms")
pano = os.path.join(here, "2D_rendering", "100", "panorama")
os.makedirs(os.path.join(pano, "full"), exist_ok=True)
with open(os.path.join(here, "annotation_3d.json"), "w") as f:
    json.dump(doc, f, indent=1)
with open(os.path.join(pano, "camera_xyz.txt"), "w") as f:
    f.write("2000 1500 1500\n")
# A 4 x 2 grey PNG stands in for the RGB panorama.
w, h = 4, 2
raw = b"".join(b"\x00" + b"\x80\x80\x80" * w for _ in range(h))
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + \
      chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
with open(os.path.join(pano, "full", "rgb_rawlight.png"), "wb") as f:
    f.write(png)

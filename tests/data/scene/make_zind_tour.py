#!/usr/bin/env python3
"""Writes zind_tour/0001/: a hand-made ZInD-format tour. Floor 1: partial rooms A (living room)
and B (kitchen) of one complete room, joined by an opening annotated 12 cm apart from the two
sides (as in real tours); room C (bedroom) behind a door from A, annotated from both rooms; a
window in C; one secondary pano. Floor 2: one room (a closet). Layouts are given globally and stored in each pano's local frame
(ZInD: global = (local . R) * scale + translation). Run by hand: python3 make_zind_tour.py"""
import json, math, os, struct, zlib


def to_local(p, rot_deg, t, s):
    a = math.radians(rot_deg)
    x, y = (p[0] - t[0]) / s, (p[1] - t[1]) / s
    # inverse of the row-vector rotation [[c, s], [-s, c]]
    return [round(x * math.cos(a) + y * math.sin(a), 9), round(-x * math.sin(a) + y * math.cos(a), 9)]


def pano(image, primary, pos, rot, label, outline=None, doors=(), windows=(), openings=()):
    p = {"is_primary": primary, "is_inside": True, "camera_height": 1.0, "ceiling_height": 1.8,
         "floor_plan_transformation": {"rotation": rot, "translation": list(pos), "scale": 1.0},
         "image_path": "panos/" + image, "label": label}
    if primary:
        def trip(items):
            out = []
            for a, b, z in items:
                out += [to_local(a, rot, pos, 1.0), to_local(b, rot, pos, 1.0), list(z)]
            return out
        p["layout_raw"] = {"vertices": [to_local(v, rot, pos, 1.0) for v in outline],
                           "doors": trip(doors), "windows": trip(windows), "openings": trip(openings)}
    return p


floor1 = {
    "complete_room_0": {
        "partial_room_0": {
            "pano_0": pano("floor_01_partial_room_00_pano_0.png", True, (1.0, 1.0), 0.0,
                           "living room", [(0, 0), (2, 0), (2, 2), (0, 2)],
                           doors=[((0.4, 2), (0.9, 2), (-1.0, 0.35))],
                           openings=[((2, 0.5), (2, 1.5), (-1.0, 0.4))]),
            "pano_1": pano("floor_01_partial_room_00_pano_1.jpg", False, (1.5, 0.5), 45.0,
                           "living room"),
        },
        "partial_room_1": {
            "pano_2": pano("floor_01_partial_room_01_pano_2.jpg", True, (3.0, 1.0), 90.0,
                           "kitchen", [(2, 0), (4, 0), (4, 2), (2, 2)],
                           openings=[((2, 1.62), (2, 0.62), (-1.0, 0.4))]),
        },
    },
    "complete_room_1": {
        "partial_room_2": {
            "pano_3": pano("floor_01_partial_room_02_pano_3.jpg", True, (2.0, 2.7), -30.0,
                           "Bedroom", [(0, 2), (4, 2), (4, 3.5), (0, 3.5)],
                           doors=[((0.92, 2), (0.42, 2), (-1.0, 0.33))],
                           windows=[((1.5, 3.5), (2.5, 3.5), (-0.4, 0.5))]),
        },
    },
}
floor2 = {"complete_room_0": {"partial_room_0": {
    "pano_0": pano("floor_02_partial_room_00_pano_0.jpg", True, (1.0, 1.0), 10.0,
                   "closet", [(0, 0), (2, 0), (2, 2), (0, 2)])}}}
doc = {"scale_meters_per_coordinate": {"floor_01": 1.5, "floor_02": 1.5},
       "merger": {"floor_01": floor1, "floor_02": floor2}}
here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "zind_tour", "0001")
os.makedirs(os.path.join(here, "panos"), exist_ok=True)
with open(os.path.join(here, "zind_data.json"), "w") as f:
    json.dump(doc, f, indent=1)
# An 8 x 4 panorama whose column k has red = 30 k, for the re-rotation check.
w, h = 8, 4
raw = b"".join(b"\x00" + b"".join(bytes([30 * k, 0, 0]) for k in range(w)) for _ in range(h))
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + \
      chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
with open(os.path.join(here, "panos", "floor_01_partial_room_00_pano_0.png"), "wb") as f:
    f.write(png)

#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Writes the bad-input fixtures of tests/cli/bad_inputs.txt into this folder (committed; rerun
after changing this script). Standard library only."""
import json
import os
import shutil
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.dirname(HERE)


def png(width, height, bit_depth, color_type, rows):
    """A PNG with filter byte 0 on every row of `rows` (bytes per row)."""
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    raw = b"".join(b"\x00" + r for r in rows)
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) +
            chunk(b"IEND", b""))


def write(name, data):
    path = os.path.join(HERE, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def tour(name, pano):
    """A copy of the test ZInD tour whose one panorama image is `pano` (bytes)."""
    src = os.path.join(DATA, "scene", "zind_tour", "0001")
    dst = os.path.join(HERE, name)
    shutil.rmtree(dst, ignore_errors=True)
    os.makedirs(os.path.join(dst, "panos"))
    shutil.copy(os.path.join(src, "zind_data.json"), dst)
    write(os.path.join(name, "panos", "floor_01_partial_room_00_pano_0.png"), pano)


annotation = open(os.path.join(DATA, "scene", "two_rooms", "annotation_3d.json")).read()
doc = json.loads(annotation)
write("empty.json", b"")
write("garbage.json", bytes(range(256)))
write("not_an_object.json", "[1, 2, 3]")
text = json.dumps(doc)
first = json.dumps(doc["junctions"][0]["coordinate"][0])
write("nan.json", text.replace(first, "NaN", 1))
inf_doc = json.loads(text)
inf_doc["junctions"][0]["coordinate"][0] = 1e999  # json.dumps writes Infinity
write("inf.json", json.dumps(inf_doc).replace("Infinity", "1e999"))
big_doc = json.loads(text)
big_doc["semantics"][0]["planeID"][0] = 1e300
write("huge_integer.json", json.dumps(big_doc))
# safetensors whose header claims 2^60 bytes, and one whose tensor shape overflows 64 bits.
write("huge_header.safetensors", struct.pack("<Q", 1 << 60) + b"{}      ")
header = json.dumps({"w": {"dtype": "F32", "shape": [1 << 62],
                           "data_offsets": [0, 0]}}).encode()
header += b" " * ((8 - len(header) % 8) % 8)
write("overflow_shape.safetensors", struct.pack("<Q", len(header)) + header)
# A model file of an unknown architecture and one whose architecture lacks every weight.
def safetensors(metadata):
    h = json.dumps({"__metadata__": metadata, "t": {"dtype": "F32", "shape": [1],
                                                    "data_offsets": [0, 4]}}).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    return struct.pack("<Q", len(h)) + h + struct.pack("<f", 1.0)
write("unknown_architecture.safetensors", safetensors({"architecture": "alexnet"}))
write("no_architecture.safetensors", safetensors({}))
write("mini_without_weights.safetensors", safetensors({"architecture": "mini"}))
# Images: 0 pixels wide, 1 pixel, a 144 MP header, 8-bit grayscale, 16-bit grayscale, truncated.
write("zero_width.png", png(0, 4, 8, 2, [b""] * 4))
write("one_pixel.png", png(1, 1, 8, 2, [b"\x80\x40\x20"]))
# A header declaring 12000x12000 RGB (144 MP, within stb's own 1 GB limit) and no pixel data.
write("huge_header.png", png(12000, 12000, 8, 2, []))
gray8 = png(16, 8, 8, 0, [bytes((x * 16 + y) % 256 for x in range(16)) for y in range(8)])
write("gray8.png", gray8)
gray16 = png(16, 8, 16, 0, [b"".join(struct.pack(">H", x * 4096 + y) for x in range(16))
                            for y in range(8)])
write("gray16.png", gray16)
write("truncated.png", gray8[:40])
# A localize --list batch whose every photo fails (too small; not an image): both are reported.
write("batch_all_bad.txt", "gray8.png\nempty.json\n")
tour("tour_gray16/0002", gray16)
tour("tour_gray8/0003", gray8)
tour("tour_zero_width/0004", png(0, 4, 8, 2, [b""] * 4))
tour("tour_truncated/0005", gray8[:40])
tour("tour_one_pixel/0006", png(1, 1, 8, 2, [b"\x80\x40\x20"]))
zind = json.load(open(os.path.join(DATA, "scene", "zind_tour", "0001", "zind_data.json")))
floor = next(iter(zind["scale_meters_per_coordinate"]))
zind["scale_meters_per_coordinate"][floor] = 1e999
os.makedirs(os.path.join(HERE, "tour_inf", "0007"), exist_ok=True)
write("tour_inf/0007/zind_data.json", json.dumps(zind).replace("Infinity", "1e999"))
# A tour whose image_path leaves the tour folder (it must be refused, not read).
os.makedirs(os.path.join(HERE, "tour_escape", "0008"), exist_ok=True)
escape = open(os.path.join(DATA, "scene", "zind_tour", "0001", "zind_data.json")).read()
write("tour_escape/0008/zind_data.json",
      escape.replace("panos/floor_01_partial_room_00_pano_0.png", "../../gray8.png"))

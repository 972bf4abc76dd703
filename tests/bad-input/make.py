#!/usr/bin/env python3
"""Regenerates the bad-input corpus in this folder from the project's
fixtures: `python3 tests/bad-input/make.py` from the repository root.
What each file is and the message it must give: README.md (the test
runtime-std/tests/bad_input.rs reads that table)."""
import os, struct, sys, zlib

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(os.path.dirname(here))
# Pack offsets by name: scripts/pack_layout.py mirrors the core's
# lanesprite_core::pack::layout (generated and checked by
# core/tests/layout_mirror.rs).
sys.path.insert(0, os.path.join(root, "scripts"))
sys.dont_write_bytecode = True
import pack_layout as L  # noqa: E402
toy = open(os.path.join(root, "fixtures/toy/toy-yuv420.lspk"), "rb").read()


def put(rel, data):
    p = os.path.join(here, rel)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    with open(p, "wb") as f:
        f.write(data)


def reseal(b):
    b = bytearray(b)
    struct.pack_into("<I", b, L.HEADER_TOTAL_BYTES, len(b))
    b[L.HEADER_CRC:L.HEADER_CRC + 4] = b"\0\0\0\0"
    struct.pack_into("<I", b, L.HEADER_CRC, zlib.crc32(bytes(b)))
    return bytes(b)


def patched(fmt, off, value):
    b = bytearray(toy)
    struct.pack_into(fmt, b, off, value)
    return reseal(b)


# ---- packs (lanesprite inspect)
put("packs/empty.lspk", b"")
put("packs/truncated.lspk", toy[:1000])
put("packs/header-only.lspk", toy[:40])  # a cut inside the header
flip = bytearray(toy)
flip[len(toy) // 2] ^= 0x10
put("packs/bit-flipped.lspk", bytes(flip))
put("packs/wrong-version.lspk", patched("<H", L.HEADER_VERSION, 99))  # a version from the future
put("packs/bad-magic.lspk", b"LSPX" + toy[L.HEADER_MAGIC + 4:])
put("packs/oversized-frame.lspk", patched("<H", L.HEADER_WIDTH, 9000))
put("packs/too-many-vehicles.lspk", patched("<H", L.HEADER_VEHICLES, 2000))
table = struct.unpack_from("<I", toy, L.HEADER_TABLE)[0]
rec = struct.unpack_from("<I", toy, table + L.TABLE_RECORD)[0]
put("packs/too-many-components.lspk", patched("<H", rec + L.VEHICLE_COMPONENTS, 1000))
put("packs/appended-garbage.lspk", toy + b"\0" * 16)
put("packs/not-a-pack.lspk", b"P5\n8 6\n255\n" + bytes(48))
slow = bytearray(toy)
struct.pack_into("<II", slow, 24, 1, 0xFFFFFFFF)
put("packs/fps-tiny.lspk", reseal(slow))

# ---- annotations (lanesprite analyze with a good video)
put("annotations/syntax.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [3, 3, 13, 11] },\n  { frame = 10 window = [11, 7, 21, 15] },\n]\n')
put("annotations/two-keys.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [3, 3, 13, 11] },\n  { frame = 10, window = [11, 7, 21, 15] },\n]\n')
put("annotations/window-x1-lt-x0.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [3, 3, 13, 11] },\n  { frame = 10, window = [21, 7, 11, 15] },\n  { frame = 18, window = [19, 11, 29, 19] },\n]\n')
put("annotations/unknown-field.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [3, 3, 13, 11], maks = [[4, 4], [12, 4], [12, 10]] },\n  { frame = 10, window = [11, 7, 21, 15] },\n  { frame = 18, window = [19, 11, 29, 19] },\n]\n')
put("annotations/not-utf8.toml", b'[[vehicle]]\nname = "car\xff\xfe"\n')
put("annotations/no-vehicles.toml", b"# nothing here\n")
put("annotations/bad-labelme.json", b'{\n  "version": "5.2.1",\n  "shapes": [\n    {"label": "car", "points": [[3, 3], [13, 11]], "shape_type": "rectangle"},\n  ,\n  "imagePath": "frame_0002.png"\n}\n')
put("annotations/labelme-circle_0002.json", b'{\n  "shapes": [\n    {"label": "car", "points": [[8, 7], [12, 7]], "shape_type": "circle"}\n  ],\n  "imagePath": "frame_0002.png"\n}\n')
KEYS = b'keys = [\n  { frame = 2, window = [3, 3, 13, 11] },\n  { frame = 10, window = [11, 7, 21, 15] },\n  { frame = 18, window = [19, 11, 29, 19] },\n]\n'
put("annotations/window-far-outside.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [-4000, 3, 13, 11] },\n  { frame = 10, window = [11, 7, 21, 15] },\n  { frame = 18, window = [19, 11, 29, 19] },\n]\n')
put("annotations/window-1e5.toml", b'[[vehicle]]\nname = "car"\nkeys = [\n  { frame = 2, window = [3, 3, 100000, 11] },\n  { frame = 10, window = [11, 7, 21, 15] },\n  { frame = 18, window = [19, 11, 29, 19] },\n]\n')
put("annotations/name-escape.toml", b'[[vehicle]]\nname = "car\\u001b[2J"\n' + KEYS)
put("annotations/name-newline.toml", b'[[vehicle]]\nname = "car\\nx"\n' + KEYS)
put("annotations/name-too-long.toml", b'[[vehicle]]\nname = "a-vehicle-name-of-30-bytes-xxx"\n' + KEYS)
put("annotations/labelme-no-frame.json", b'{\n  "shapes": [\n    {"label": "car", "points": [[3, 3], [13, 11]], "shape_type": "rectangle"}\n  ],\n  "imagePath": "frame.png"\n}\n')


# ---- videos (lanesprite analyze with good annotations)
def ramp(n, k):
    return bytes((i * 7 + k * 13) % 256 for i in range(n))


good_mono = b"YUV4MPEG2 W48 H32 F25:1 Ip A1:1 Cmono\n" + b"".join(b"FRAME\n" + ramp(48 * 32, k) for k in range(3))
put("video/truncated.y4m", good_mono[:-100])
put("video/header-only-cut.y4m", b"YUV4MPEG2 W48 H32 F25:1")
put("video/no-height.y4m", b"YUV4MPEG2 W48 F25:1 Cmono\nFRAME\n" + bytes(48))
put("video/oversized.y4m", b"YUV4MPEG2 W9000 H9000 F25:1 Cmono\nFRAME\n" + bytes(64))
put("video/chroma-422.y4m", b"YUV4MPEG2 W48 H32 F25:1 C422\nFRAME\n" + bytes(64))
put("video/bad-width.y4m", b"YUV4MPEG2 W4x8 H32 Cmono\nFRAME\n" + bytes(64))
put("video/not-y4m.y4m", b"RIFF\0\0\0\0AVI LIST" + bytes(32))
put("video/bad-frame-marker.y4m", b"YUV4MPEG2 W4 H2 Cmono\nFRAMX\n" + bytes(8))
put("video/empty.y4m", b"")
put("video/fps-tiny.y4m", b"YUV4MPEG2 W48 H32 F1:4294967295 Cmono\n" + b"".join(b"FRAME\n" + ramp(48 * 32, k) for k in range(3)))


def png(w, h, grey):
    raw = b"".join(b"\0" + bytes([grey]) * w for _ in range(h))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


for n in (0, 1, 3):
    put("video/png-missing-frame/%06d.png" % n, png(48, 32, 60 + n))
for n, (w, h) in enumerate([(48, 32), (48, 32), (40, 32)]):
    put("video/png-size-mismatch/%06d.png" % n, png(w, h, 60 + n))
put("video/png-corrupt/000000.png", png(48, 32, 60))
put("video/png-corrupt/000001.png", png(48, 32, 61)[:60])


# ---- scenarios (lanesprite render with the toy pack)
put("scenarios/frames-1e14.toml", b'frames = 100000000000000\n[generate]\nkind = "normal"\n')
put("scenarios/fps-tiny.toml", b'frames = 10\nfps = 0.0000001\n')
put("scenarios/t0-outside-path.toml", b'frames = 30\n[[instance]]\nmodel = "toy-0"\nt0 = 100000.0\n')
put("scenarios/start-past-end.toml", b'frames = 30\n[[instance]]\nmodel = "toy-0"\nstart = 30\n')
put("scenarios/too-many-on-screen.toml", b'frames = 30\n' + b'[[instance]]\nmodel = "toy-0"\n' * 300)
put("scenarios/jam-too-long.toml", b'frames = 2000000\n[generate]\nkind = "jam"\n')
put("scenarios/long-name.toml", b'frames = 30\n[[instance]]\nmodel = "' + b"x" * 5000 + b'"\n')
put("scenarios/escape-name.toml", b'frames = 30\n[[instance]]\nmodel = "\\u001b]0;pwned\\u0007car"\n')
put("scenarios/not-utf8.toml", b'frames = 30\n# \xff\xfe\n')
put("scenarios/syntax.toml", b'frames = 30\n[[instance]]\nmodel = toy-0\n')

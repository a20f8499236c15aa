"""Checks a replay screenshot: a PNG that is not blank and shows the scene's colours.

Usage: python3 check_png.py SHOT.png EXPECT_BLOCK(0|1). Standard library only (zlib).
"""
import struct
import sys
import zlib


def read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, idat, width = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or colour not in (2, 6) or interlace:
                raise ValueError(f"unsupported PNG (depth {depth}, colour type {colour}, interlace {interlace})")
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return width, height, bpp, rows


CLASSES = {
    # name: test on (r, g, b); the page's colours after shading (0.55..1)
    "goal red": lambda r, g, b: r > 150 and g < 90 and b < 90,
    "gripper grey": lambda r, g, b: 35 <= r <= 105 and 0 <= b - r <= 16 and abs(g - r) <= 10,
    "table grey": lambda r, g, b: 105 <= r <= 215 and abs(r - g) <= 6 and abs(r - b) <= 8,
    "block blue": lambda r, g, b: b >= 45 and b - r >= 25 and r < 70 and g < 90,
}


def main():
    path, expect_block = sys.argv[1], sys.argv[2] == "1"
    width, height, bpp, rows = read_png(path)
    counts = {name: 0 for name in CLASSES}
    colours = set()
    for line in rows[::2]:
        for x in range(0, width * bpp, bpp * 2):
            r, g, b = line[x], line[x + 1], line[x + 2]
            colours.add((r >> 3, g >> 3, b >> 3))
            for name, test in CLASSES.items():
                if test(r, g, b):
                    counts[name] += 1
    print(f"screenshot {width}x{height}: {len(colours)} colours, " + ", ".join(f"{n} {c}" for n, c in counts.items()))
    wanted = [n for n in CLASSES if n != "block blue" or expect_block]
    missing = [n for n in wanted if counts[n] < 10]
    if len(colours) < 20:
        sys.exit(f"browser check: {path}: the screenshot is blank ({len(colours)} colours)")
    if missing:
        sys.exit(f"browser check: {path}: the screenshot lacks {', '.join(missing)}")


if __name__ == "__main__":
    main()

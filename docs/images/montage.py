#!/usr/bin/env python3
"""Side-by-side montage of 8-bit RGB PNGs (pure Python standard library): rows of images, each
halved (2×2 box average), with a display gamma applied. Makes docs/images/turbid_comparison.png.
usage: montage.py OUT.png GAMMA ROW1_A,ROW1_B,... ROW2_A,...  (each row a comma-separated list)"""
import sys, zlib, struct

def read_png(path):
    data = open(path, 'rb').read()
    assert data[:8] == b'\x89PNG\r\n\x1a\n', path
    pos, idat, w, h = 8, b'', 0, 0
    while pos < len(data):
        n, = struct.unpack('>I', data[pos:pos+4]); t = data[pos+4:pos+8]; body = data[pos+8:pos+8+n]
        if t == b'IHDR':
            w, h, depth, ctype, _, _, inter = struct.unpack('>IIBBBBB', body)
            assert depth == 8 and ctype == 2 and inter == 0, (path, depth, ctype)
        elif t == b'IDAT':
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat); stride = 3 * w; out = bytearray(); prev = bytearray(stride); i = 0
    for _ in range(h):
        f = raw[i]; line = bytearray(raw[i+1:i+1+stride]); i += 1 + stride
        for x in range(stride):
            a = line[x-3] if x >= 3 else 0; b = prev[x]; c = prev[x-3] if x >= 3 else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c; pa, pb, pc = abs(p-a), abs(p-b), abs(p-c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line; prev = line
    return w, h, out

def write_png(path, w, h, pix):
    raw = b''.join(b'\x00' + bytes(pix[y*3*w:(y+1)*3*w]) for y in range(h))
    chunk = lambda t, b: struct.pack('>I', len(b)) + t + b + struct.pack('>I', zlib.crc32(t + b) & 0xffffffff)
    open(path, 'wb').write(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0))
                           + chunk(b'IDAT', zlib.compress(raw, 9)) + chunk(b'IEND', b''))

out, gamma, rows = sys.argv[1], float(sys.argv[2]), [r.split(',') for r in sys.argv[3:]]
lut = bytes(round(255 * (v / 255) ** gamma) for v in range(256))
def half(img):
    w, h, p = img; W, H = w // 2, h // 2; out = bytearray(3 * W * H)
    for y in range(H):
        for x in range(W):
            for c in range(3):
                i = 3 * (2 * y * w + 2 * x) + c
                out[3 * (y * W + x) + c] = (p[i] + p[i + 3] + p[i + 3 * w] + p[i + 3 * w + 3] + 2) // 4
    return W, H, out

imgs = [[half(read_png(p)) for p in r] for r in rows]
gap = 6; w0, h0 = imgs[0][0][0], imgs[0][0][1]
W = len(rows[0]) * w0 + (len(rows[0]) - 1) * gap; H = len(rows) * h0 + (len(rows) - 1) * gap
pix = bytearray([255]) * (3 * W * H)
for ri, r in enumerate(imgs):
    for ci, (w, h, p) in enumerate(r):
        ox, oy = ci * (w0 + gap), ri * (h0 + gap)
        for y in range(h):
            row = p[y*3*w:(y+1)*3*w].translate(lut)
            s = 3 * ((oy + y) * W + ox); pix[s:s+3*w] = row
write_png(out, W, H, pix)

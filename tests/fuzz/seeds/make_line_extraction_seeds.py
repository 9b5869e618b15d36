#!/usr/bin/env python3
"""Writes the line_extraction fuzz seeds (tests/fuzz/corpus/line_extraction/).

Encodes real scans (the first FLASER lines of intel and freiburg-079, the
first Laser line of Duke loop5, the first Mines scan) and synthetic ones in
the byte code that tests/fuzz/harnesses.cc's DecodeScan reads: an 8-byte
header, then one byte per beam that moves the current range by (b - 124)
range steps or is a special reading (0xFF NaN ... 0xF8). Run from the
repository root:  python3 tests/fuzz/seeds/make_line_extraction_seeds.py
"""
import gzip
import math
import os

DATA = os.environ.get('SPLAM_SHARED_DATASETS_DIR', '../shared/datasets')
OUT = 'tests/fuzz/corpus/line_extraction'
MAX_RANGE = [1.0, 5.6, 8.0, 81.0]
STEP = [0.001, 0.005, 0.02, 0.1]


def header(sigma=2, min_points=4, min_length_zero=0, gn=2, max_range=2,
           min_range_zero=0, sensor=0, mode=0, first=-math.pi / 2,
           fov=math.pi, step=1, level=0, h5=0, h6=0, h7=0):
    h0 = sigma | (min_points << 2) | (min_length_zero << 5) | (gn << 6)
    h1 = max_range | (min_range_zero << 2) | (sensor << 3) | (mode << 5)
    h2 = round((first + math.pi) * 256 / (2 * math.pi)) % 256
    h3 = max(0, min(255, round(fov * 128 / (2 * math.pi)) - 1))
    h4 = step | (level << 2)
    return bytes([h0, h1, h2, h3, h4, h5, h6, h7])


def encode(ranges, max_range=2, step=1, **kw):
    """Greedy delta code of `ranges` (the decoder starts at level 0)."""
    out = bytearray(header(max_range=max_range, step=step, **kw))
    s = STEP[step]
    level = 0.0
    for r in ranges:
        if r != r:
            out.append(0xFF)
        elif r >= MAX_RANGE[max_range]:
            out.append(0xFC)
        else:
            k = max(-124, min(123, round((r - level) / s)))
            level += k * s
            out.append(124 + k)
    return bytes(out)


def first_line(path, tag):
    opener = gzip.open if path.endswith('.gz') else open
    with opener(path, 'rt') as f:
        for line in f:
            if line.startswith(tag):
                return line.split()
    raise SystemExit('no %s line in %s' % (tag, path))


def write(name, data):
    with open(os.path.join(OUT, name), 'wb') as f:
        f.write(data)


def main():
    os.makedirs(OUT, exist_ok=True)
    logs = os.path.join(DATA, 'radish_corrected_logs')
    t = first_line(os.path.join(logs, 'intel-corrected.log.gz'), 'FLASER')
    n = int(t[1])
    write('intel_flaser1.bin',
          encode([float(x) for x in t[2:2 + n]], max_range=3, step=2))
    t = first_line(os.path.join(logs, 'freiburg-079-corrected.log.gz'), 'FLASER')
    n = int(t[1])
    write('freiburg079_flaser1.bin',
          encode([float(x) for x in t[2:2 + n]], max_range=3, step=1))
    t = first_line(os.path.join(DATA, 'dpslam_duke_loop5', 'loop5.log'), 'Laser')
    n = int(t[1])
    write('duke_laser1.bin', encode([float(x) for x in t[2:2 + n]], step=0))
    with open(os.path.join(DATA, 'breezyslam_mines', 'exp1.dat')) as f:
        t = f.readline().split()
    mm = [float(x) for x in t[24 + 70:24 + 682 - 70]]
    fov = 240.0 * (541 / 681.0) * math.pi / 180
    write('mines_exp1_scan1.bin',
          encode([x * 1e-3 if x >= 20 else float('nan') for x in mm],
                 max_range=1, step=0, sensor=1, first=-fov / 2, fov=fov))
    # A square room 4 m x 4 m seen from its centre over 360 degrees.
    room = []
    for i in range(361):
        a = -math.pi + 2 * math.pi * i / 360
        room.append(2.0 / max(abs(math.cos(a)), abs(math.sin(a))))
    write('room_360.bin', encode(room, step=0, first=-math.pi, fov=2 * math.pi))
    write('room_360_sensor_offset.bin',
          encode(room, step=0, sensor=2, first=-math.pi, fov=2 * math.pi))
    write('room_360_decreasing.bin',
          encode(room[::-1], step=0, mode=4, first=-math.pi, fov=2 * math.pi))
    write('room_nan_bearing.bin',
          encode(room[:120], step=0, mode=6, h5=40, first=-math.pi,
                 fov=2 * math.pi / 3))
    write('room_inf_bearing.bin',
          encode(room[:120], step=0, mode=7, h5=0, first=-math.pi,
                 fov=2 * math.pi / 3))
    write('room_equal_bearing_pairs.bin',
          encode(room[:180], step=0, mode=5, first=-math.pi, fov=math.pi))
    # Specials: NaN, +-inf, max range, negative, zero, min range, below max.
    write('specials.bin', header() + bytes(range(0xF8, 0x100)) * 8 +
          bytes([124] * 20))
    write('short.bin', header() + bytes([124, 124]))
    write('header_only.bin', header())


if __name__ == '__main__':
    main()

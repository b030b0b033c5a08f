"""Writes an FMU's model.png (128 x 128 RGBA) at build time: no binary in the repository.

usage: python tools/fmu_icon.py MODEL OUT.png
  MODEL: FiveBarPlant, FiveBarController, RRRSerialPlant or RRRSerialController

The plant's icon is the five-bar linkage at its start pose (Table 3 lengths, end effector at
(0, 0.108) m, elbows out); the controller's is the reference circle of eq. 4.12 with the
linkage drawn faint inside it.  The RRR arm's icons are the arm seen from the side at the start
of its reference, q = [0, 0.3, -0.5] rad (Table 2 lengths), the controller's drawn faint with the
tip ringed.  Standard library only; the output is the same byte for byte
on every run.
"""

from __future__ import annotations

import math
import struct
import sys
import zlib

SIZE = 128
L0, L1, L2 = 0.05, 0.12, 0.16  # Table 3 [m]
EE = (0.0, 0.108)  # start pose [m]
CIRCLE = ((0.0, 0.158), 0.05)  # reference circle: centre, radius [m]
SCALE = SIZE / 0.36  # pixels per metre


def elbow(motor: tuple[float, float], outward: float) -> tuple[float, float]:
    """The elbow of a chain: the intersection of the circles (motor, l1) and (EE, l2) on
    the outer side (outward = +1 for the right chain, -1 for the left)."""
    dx, dy = EE[0] - motor[0], EE[1] - motor[1]
    d = math.hypot(dx, dy)
    a = (L1 * L1 - L2 * L2 + d * d) / (2 * d)
    h = math.sqrt(L1 * L1 - a * a)
    mx, my = motor[0] + a * dx / d, motor[1] + a * dy / d
    candidates = [(mx + h * dy / d, my - h * dx / d), (mx - h * dy / d, my + h * dx / d)]
    return max(candidates, key=lambda p: outward * p[0])


def to_pixels(p: tuple[float, float]) -> tuple[float, float]:
    """Metres to pixels: a 0.36 m square centred on (0, 0.095) m, y upward."""
    return (SIZE / 2 + p[0] * SCALE, SIZE / 2 - (p[1] - 0.095) * SCALE)


def segment_distance(px: float, py: float, a, b) -> float:
    ax, ay = a
    bx, by = b
    vx, vy = bx - ax, by - ay
    t = max(0.0, min(1.0, ((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy)))
    return math.hypot(px - ax - t * vx, py - ay - t * vy)


def shapes(model: str):
    """(kind, geometry, half width [px], RGB) in drawing order."""
    right, left = (L0, 0.0), (-L0, 0.0)
    pts = [to_pixels(p) for p in (left, elbow(left, -1), EE, elbow(right, 1), right)]
    controller = model == "FiveBarController"
    link = (190, 190, 200) if controller else (40, 70, 140)
    joint = (200, 200, 205) if controller else (220, 90, 40)
    out = [("segment", (to_pixels((-0.11, -0.012)), to_pixels((0.11, -0.012))), 2.0,
            (90, 90, 90))]
    # the four moving links (the base is the ground line)
    for a, b in zip(pts, pts[1:], strict=False):
        out.append(("segment", (a, b), 3.5, link))
    for p in (pts[0], pts[4]):
        out.append(("disc", (p, 6.0), 0.0, (60, 60, 60)))
    for p in pts[1:4]:
        out.append(("disc", (p, 4.5), 0.0, joint))
    if controller:
        (cx, cy), r = CIRCLE
        out.append(("ring", (to_pixels((cx, cy)), r * SCALE), 3.0, (30, 110, 200)))
        out.append(("disc", (to_pixels(EE), 6.0), 0.0, (220, 90, 40)))
    return out


RRR_Q = (0.3, -0.5)  # shoulder and elbow at the start of the RRR reference [rad]
RRR_SCALE = SIZE / 2.8  # pixels per metre: a 2.8 m square


def rrr_shapes(model: str):
    """The RRR arm from the side (x0 to the right, z0 up): column, upper arm, forearm."""
    def px(x: float, z: float) -> tuple[float, float]:
        return (SIZE / 2 + (x - 0.9) * RRR_SCALE, SIZE / 2 - (z - 0.7) * RRR_SCALE)

    q2, q3 = RRR_Q
    base, shoulder = (0.0, 0.0), (0.0, 1.0)
    elbow_ = (math.cos(q2), 1.0 + math.sin(q2))
    tip = (elbow_[0] + math.cos(q2 + q3), elbow_[1] + math.sin(q2 + q3))
    controller = model == "RRRSerialController"
    link = (190, 190, 200) if controller else (40, 70, 140)
    joint = (200, 200, 205) if controller else (220, 90, 40)
    out = [("segment", (px(-0.5, -0.05), px(0.5, -0.05)), 2.0, (90, 90, 90))]
    pts = [px(*p) for p in (base, shoulder, elbow_, tip)]
    for a, b in zip(pts, pts[1:], strict=False):
        out.append(("segment", (a, b), 3.5, link))
    out.append(("disc", (pts[0], 6.0), 0.0, (60, 60, 60)))
    for p in pts[1:3]:
        out.append(("disc", (p, 4.5), 0.0, joint))
    if controller:
        out.append(("ring", (pts[3], 0.25 * RRR_SCALE), 3.0, (30, 110, 200)))
        out.append(("disc", (pts[3], 6.0), 0.0, (220, 90, 40)))
    return out


def render(model: str) -> bytes:
    items = rrr_shapes(model) if model.startswith("RRR") else shapes(model)
    rows = bytearray()
    for j in range(SIZE):
        rows.append(0)  # filter: none
        for i in range(SIZE):
            x, y = i + 0.5, j + 0.5
            rgb, alpha = (255, 255, 255), 0.0
            for kind, geom, half, colour in items:
                if kind == "segment":
                    d = segment_distance(x, y, *geom) - half
                elif kind == "disc":
                    (cx, cy), r = geom
                    d = math.hypot(x - cx, y - cy) - r
                else:  # ring
                    (cx, cy), r = geom
                    d = abs(math.hypot(x - cx, y - cy) - r) - half
                cover = max(0.0, min(1.0, 0.5 - d))
                if cover > 0.0:  # "over" compositing onto what is below
                    a_new = cover + alpha * (1 - cover)
                    rgb = tuple((c * cover + b * alpha * (1 - cover)) / a_new
                                for c, b in zip(colour, rgb, strict=True))
                    alpha = a_new
            rows += bytes(round(c) for c in rgb) + bytes([round(255 * alpha)])
    return bytes(rows)


def png(raw: bytes) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", SIZE, SIZE, 8, 6, 0, 0, 0)  # 8-bit RGBA
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def main(argv: list[str]) -> int:
    if len(argv) != 3 or argv[1] not in ("FiveBarPlant", "FiveBarController",
                                            "RRRSerialPlant", "RRRSerialController"):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    with open(argv[2], "wb") as f:
        f.write(png(render(argv[1])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

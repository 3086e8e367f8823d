#!/usr/bin/env python3
"""Generate the hexsculpt corpus: seeded, reproducible solids in seven families, written as STEP and
tessellated to binary STL the way CAD exporters do (OpenCASCADE's BRepMesh, chord and angle
deflection), plus organic meshes like scanned shapes.

    python generate.py OUT_DIR [--count N] [--seed S] [--only NAME,...] [--jobs J]

Part i is of family FAMILIES[i % 7]; its tessellation level is (i // 7) % 3 (fine, medium, coarse:
chord 0.02 %, 0.1 % and 0.4 % of the diagonal, angle 11, 17 and 26 degrees; the coarse one leaves
long thin triangles on cylinders); its half (tune or test) is (i // 21) % 2, so that each half has
every family at every level. Each part is placed by a random rotation, a translation and a unit
scale from 0.01 to 300 (parts modelled in metres and in micrometres alike). `manifest.json` lists
every part with its family, half, level, parameters and whether it is smooth (no sharp edge).

Construction is deterministic for a given build123d / OpenCASCADE version (pinned in
requirements.txt): the same seed gives the same files.
"""
import argparse
import hashlib
import json
import math
import os
import random
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

FAMILIES = ["prismatic", "turned", "blended", "thin", "smooth", "organic", "combo"]
# (chord deflection relative to the diagonal, angular deflection in radians)
LEVELS = [("fine", 2e-4, 0.2), ("medium", 1e-3, 0.3), ("coarse", 4e-3, 0.45)]


def part_spec(i, seed):
    family = FAMILIES[i % len(FAMILIES)]
    level = LEVELS[(i // len(FAMILIES)) % len(LEVELS)][0]
    half = "tune" if (i // (len(FAMILIES) * len(LEVELS))) % 2 == 0 else "test"
    return dict(name=f"{family}-{i:04d}", index=i, family=family, level=level, half=half, seed=seed)


def rng_for(spec, attempt):
    h = hashlib.sha256(f"{spec['seed']}:{spec['index']}:{attempt}".encode()).digest()
    return random.Random(int.from_bytes(h[:8], "little"))


# ----------------------------------------------------------------------------- CAD families
# Every builder makes a part about 1 across (the placement scales it) and returns (part, params).

def star_polygon(rng, n, rmin, rmax):
    """A simple polygon, star-shaped about the origin: edges at arbitrary angles."""
    cuts = sorted(rng.uniform(0, 2 * math.pi) for _ in range(n))
    gaps = [b - a for a, b in zip(cuts, cuts[1:] + [cuts[0] + 2 * math.pi])]
    if max(gaps) > 0.45 * 2 * math.pi:  # keep the origin well inside
        cuts = [2 * math.pi * (k + rng.uniform(-0.3, 0.3)) / n for k in range(n)]
    return [(r * math.cos(a), r * math.sin(a)) for a, r in ((a, rng.uniform(rmin, rmax)) for a in cuts)]


def inner_point(rng, reach):
    a, r = rng.uniform(0, 2 * math.pi), reach * math.sqrt(rng.random())
    return (r * math.cos(a), r * math.sin(a))


def prismatic(rng):
    from build123d import Box, Cylinder, Plane, Polygon, Pos, Rot, SlotOverall, extrude
    n = rng.randint(4, 8)
    pts = star_polygon(rng, n, 0.35, 0.5)
    h = rng.uniform(0.15, 0.6)
    taper = rng.choice([0, 0, 0, rng.uniform(2, 10)])
    part = extrude(Polygon(*pts), amount=h, taper=taper)
    feats = []
    reach = 0.35 * 0.35  # inside the smallest radius, with room for the feature
    for _ in range(rng.randint(1, 4)):
        kind = rng.choice(["through", "blind", "counterbore", "pocket", "slot", "step", "dovetail", "wedge"])
        x, y = inner_point(rng, reach)
        if kind in ("through", "blind", "counterbore"):
            r = rng.uniform(0.03, 0.09)
            if kind == "through":
                part -= Pos(x, y, h / 2) * Cylinder(r, 2 * h)
            else:
                depth = h * rng.uniform(0.3, 0.7)
                part -= Pos(x, y, h) * Cylinder(r, 2 * depth)
            if kind == "counterbore":
                part -= Pos(x, y, h) * Cylinder(r * rng.uniform(1.5, 2.0), h * rng.uniform(0.3, 0.6))
        elif kind == "pocket":
            w, l, d = rng.uniform(0.08, 0.2), rng.uniform(0.08, 0.25), h * rng.uniform(0.2, 0.6)
            part -= Pos(x, y, h) * Rot(0, 0, rng.uniform(0, 180)) * Box(l, w, 2 * d)
        elif kind == "slot":
            w, l, d = rng.uniform(0.05, 0.1), rng.uniform(0.2, 0.35), h * rng.uniform(0.3, 1.2)
            part -= Pos(x, y, h - d) * extrude(Rot(0, 0, rng.uniform(0, 180)) * SlotOverall(l, w), amount=2 * d)
        elif kind == "step":
            a = rng.uniform(0, 2 * math.pi)
            d = h * rng.uniform(0.25, 0.6)
            part -= Pos(0.55 * math.cos(a), 0.55 * math.sin(a), h) * Rot(0, 0, math.degrees(a)) * Box(0.6, 1.5, 2 * d)
        elif kind == "dovetail":
            top, bot, d = rng.uniform(0.06, 0.12), rng.uniform(0.12, 0.2), h * rng.uniform(0.2, 0.5)
            prof = Polygon((-top / 2, 0), (top / 2, 0), (bot / 2, -d), (-bot / 2, -d), (-top / 2, 0))
            cutter = extrude(Plane.XZ * prof, amount=1.5, both=True)
            part -= Pos(x, y, h) * Rot(0, 0, rng.uniform(0, 180)) * cutter
        else:  # wedge: an oblique plane cut
            a = rng.uniform(0, 2 * math.pi)
            tilt = rng.uniform(15, 50)
            cut = Rot(0, 0, math.degrees(a)) * Pos(0.3 + 1.0, 0, h) * Rot(0, tilt, 0) * Box(2, 2, 2)
            part -= cut
        feats.append(kind)
    return part, dict(sides=n, height=round(h, 4), taper=round(taper, 2), features=feats)


def turned(rng):
    from build123d import Axis, Cylinder, Plane, Polygon, Pos, Rot, revolve
    segs = rng.randint(2, 5)
    z, pts = 0.0, [(0.0, 0.0)]
    radii = []
    for s in range(segs):
        r = rng.uniform(0.12, 0.35)
        length = rng.uniform(0.12, 0.35)
        c = rng.choice([0, 0, min(r, length) * rng.uniform(0.1, 0.3)])  # chamfer at the shoulder
        if c:
            pts += [(r - c, z), (r, z + c)]
        else:
            pts.append((r, z))
        if rng.random() < 0.4 and length > 0.15:  # a groove
            g0 = z + length * rng.uniform(0.3, 0.5)
            gw, gd = length * rng.uniform(0.1, 0.25), r * rng.uniform(0.15, 0.35)
            pts += [(r, g0), (r - gd, g0), (r - gd, g0 + gw), (r, g0 + gw)]
        z += length
        pts.append((r, z))
        radii.append(r)
    pts.append((0.0, z))
    # profile in the XZ plane: (radius, height) -> x, z
    prof = Plane.XZ * Polygon(*[(x, y) for x, y in pts])
    part = revolve(prof, Axis.Z)
    feats = []
    rmin = min(radii)
    if rng.random() < 0.5:
        br = rmin * rng.uniform(0.3, 0.6)
        part -= Pos(0, 0, z / 2) * Cylinder(br, 2 * z) if rng.random() < 0.6 else Pos(0, 0, z) * Cylinder(br, z)
        feats.append("bore")
    if rng.random() < 0.5:
        hz = rng.uniform(0.15, 0.85) * z
        part -= Pos(0, 0, hz) * Rot(0, 90, rng.uniform(0, 180)) * Cylinder(rmin * rng.uniform(0.2, 0.4), 2)
        feats.append("cross-hole")
    return part, dict(segments=segs, length=round(z, 4), features=feats)


def blended(rng):
    from build123d import Axis, Box, Cylinder, Polygon, Pos, chamfer, extrude, fillet
    kind = rng.choice(["box", "lblock", "boss", "rounded"])
    lx, ly, lz = rng.uniform(0.6, 1.0), rng.uniform(0.4, 0.8), rng.uniform(0.2, 0.5)
    if kind == "lblock":
        t1, t2 = lx * rng.uniform(0.3, 0.5), lz * rng.uniform(0.3, 0.5)
        part = Box(lx, ly, t2) + Pos(-(lx - t1) / 2, 0, (lz - t2) / 2) * Box(t1, ly, lz)
        inner = part.edges().filter_by(Axis.Y).sort_by(lambda e: abs(e.center().X + (lx - t1) / 2 - t1 / 2)
                                                         + abs(e.center().Z - t2 / 2))[0]
        part = fillet(inner, min(t1, t2) * rng.uniform(0.3, 0.8))
    elif kind == "boss":
        part = Box(lx, ly, lz * 0.4)
        br = min(lx, ly) * rng.uniform(0.15, 0.3)
        part += Pos(0, 0, lz * 0.4) * Cylinder(br, lz)
        foot = part.edges().filter_by_position(Axis.Z, lz * 0.2 - 1e-6, lz * 0.2 + 1e-6) \
            .filter_by(lambda e: e.geom_type.name == "CIRCLE")
        part = fillet(foot, br * rng.uniform(0.2, 0.5))
    else:
        part = Box(lx, ly, lz)
    r = min(lx, ly, lz) * rng.uniform(0.1, 0.3)
    if kind == "rounded":
        part = fillet(part.edges(), r)
    elif kind in ("box", "lblock"):
        verticals = part.edges().filter_by(Axis.Z)
        chosen = [e for e in verticals if rng.random() < 0.6] or [verticals[0]]
        if rng.random() < 0.5:
            part = fillet(chosen, r)
        else:
            part = chamfer(chosen, r)
        top = part.faces().sort_by(Axis.Z)[-1]
        if rng.random() < 0.5:
            part = fillet(top.edges(), r * 0.4)
    if kind == "boss" and rng.random() < 0.6:
        part = chamfer(part.edges().filter_by(Axis.Z), r * 0.5)
    return part, dict(kind=kind, size=[round(lx, 4), round(ly, 4), round(lz, 4)], radius=round(r, 4))


def thin(rng):
    from build123d import Axis, Box, Cylinder, Pos, Rot, fillet, offset
    kind = rng.choice(["shell", "ribs", "bracket"])
    t = rng.uniform(0.025, 0.06)
    if kind == "shell":
        lx, ly, lz = rng.uniform(0.6, 1.0), rng.uniform(0.4, 0.8), rng.uniform(0.25, 0.5)
        box = Box(lx, ly, lz)
        if rng.random() < 0.5:
            box = fillet(box.edges().filter_by(Axis.Z), min(lx, ly) * rng.uniform(0.05, 0.2))
        part = offset(box, amount=-t, openings=box.faces().sort_by(Axis.Z)[-1])
        params = dict(size=[round(lx, 4), round(ly, 4), round(lz, 4)])
    elif kind == "ribs":
        lx, ly = rng.uniform(0.7, 1.0), rng.uniform(0.4, 0.7)
        base_t = t * rng.uniform(1.0, 2.0)
        part = Pos(0, 0, base_t / 2) * Box(lx, ly, base_t)
        nrib = rng.randint(2, 5)
        rh = rng.uniform(0.1, 0.3)
        for k in range(nrib):
            x = -lx / 2 + t / 2 + (lx - t) * k / (nrib - 1)
            part += Pos(x, 0, base_t + rh / 2 - 1e-4) * Box(t, ly, rh)
        if rng.random() < 0.5:
            part += Pos(0, 0, base_t + rh / 2 - 1e-4) * Box(lx, t, rh)
        params = dict(ribs=nrib, rib_height=round(rh, 4), base=round(base_t, 4))
    else:  # sheet-metal bracket: an L or U with bends
        w, l1, l2 = rng.uniform(0.3, 0.6), rng.uniform(0.5, 1.0), rng.uniform(0.3, 0.6)
        u = rng.random() < 0.4
        part = Pos(l1 / 2, 0, t / 2) * Box(l1, w, t) + Pos(t / 2, 0, l2 / 2) * Box(t, w, l2)
        if u:
            part += Pos(l1 - t / 2, 0, l2 / 2) * Box(t, w, l2)
        rb = t * rng.uniform(0.5, 2.0)

        def bends(shape, z, x0, x1):
            """Edges along y at height z on the first leg's face at x0 (and, for a U, at x1)."""
            return [e for e in shape.edges().filter_by(Axis.Y) if abs(e.center().Z - z) < 1e-6
                    and (abs(e.center().X - x0) < 1e-6 or (u and abs(e.center().X - x1) < 1e-6))]
        part = fillet(bends(part, t, t, l1 - t), rb)  # inside the bends
        part = fillet(bends(part, 0, 0, l1), rb + t * 0.999)  # outside, about the same centre
        for _ in range(rng.randint(0, 3)):
            hr = min(w, l1) * rng.uniform(0.05, 0.12)
            part -= Pos(rng.uniform(0.3, 0.7) * l1, rng.uniform(-0.2, 0.2) * w, 0) * Cylinder(hr, 4 * t)
        params = dict(width=round(w, 4), legs=[round(l1, 4), round(l2, 4)], u=u, bend=round(rb, 4))
    params.update(kind=kind, wall=round(t, 4))
    return part, params


def smooth(rng):
    from build123d import Box, Cylinder, Pos, Sphere, Torus, fillet, scale
    kind = rng.choice(["sphere", "ellipsoid", "torus", "capsule", "sphere+box", "ellipsoids"])
    if kind == "sphere":
        part, sm = Sphere(0.5), True
    elif kind == "ellipsoid":
        part, sm = scale(Sphere(0.5), (1.0, rng.uniform(0.4, 0.9), rng.uniform(0.3, 0.8))), True
    elif kind == "torus":
        R = 0.35
        part, sm = Torus(R, R * rng.uniform(0.2, 0.6)), True
    elif kind == "capsule":
        r, l = rng.uniform(0.15, 0.3), rng.uniform(0.3, 0.7)
        part = Cylinder(r, l) + Pos(0, 0, l / 2) * Sphere(r) + Pos(0, 0, -l / 2) * Sphere(r)
        sm = True
    elif kind == "sphere+box":
        b = rng.uniform(0.5, 0.8)
        part = Box(b, b, b * rng.uniform(0.4, 0.8)) + Pos(0, 0, b * 0.2) * Sphere(b * rng.uniform(0.3, 0.45))
        sm = False
    else:
        part = scale(Sphere(0.4), (1, 0.6, 0.5))
        for _ in range(rng.randint(1, 3)):
            c = (rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(-0.15, 0.15))
            part += Pos(*c) * scale(Sphere(0.25), (1, rng.uniform(0.5, 1), rng.uniform(0.4, 1)))
        try:
            part = fillet(part.edges(), 0.04)
            sm = True
        except Exception:
            sm = False
    return part, dict(kind=kind, smooth=sm)


def combo(rng):
    from build123d import Axis, Box, Cylinder, Pos, Rot, Sphere, chamfer, fillet
    lx, ly, lz = rng.uniform(0.6, 1.0), rng.uniform(0.4, 0.8), rng.uniform(0.2, 0.5)
    part = Box(lx, ly, lz) if rng.random() < 0.7 else Cylinder(min(lx, ly) / 2, lz)
    feats = []
    for _ in range(rng.randint(3, 8)):
        kind = rng.choice(["hole", "boss", "pocket", "sphere-cut", "rib", "fillet", "chamfer", "tilted-hole"])
        x, y = rng.uniform(-0.3, 0.3) * lx, rng.uniform(-0.3, 0.3) * ly
        try:
            if kind == "hole":
                part -= Pos(x, y, 0) * Cylinder(rng.uniform(0.03, 0.08), 2 * lz)
            elif kind == "tilted-hole":
                part -= Pos(x, y, 0) * Rot(rng.uniform(-40, 40), rng.uniform(-40, 40), 0) * Cylinder(0.05, 3 * lz)
            elif kind == "boss":
                part += Pos(x, y, lz / 2) * Cylinder(rng.uniform(0.05, 0.12), lz * rng.uniform(0.3, 0.8))
            elif kind == "pocket":
                part -= Pos(x, y, lz / 2) * Rot(0, 0, rng.uniform(0, 90)) * Box(rng.uniform(0.1, 0.3),
                                                                                rng.uniform(0.1, 0.3), lz * 0.8)
            elif kind == "sphere-cut":
                part -= Pos(x, y, lz / 2) * Sphere(rng.uniform(0.08, 0.2))
            elif kind == "rib":
                part += Pos(x, 0, lz / 2 + 0.05) * Box(0.04, ly * 0.8, 0.1)
            elif kind == "fillet":
                part = fillet(part.edges().filter_by(Axis.Z), min(lx, ly) * 0.05)
            else:
                part = chamfer(part.faces().sort_by(Axis.Z)[-1].edges(), 0.02)
            feats.append(kind)
        except Exception:
            continue  # a fillet or chamfer OpenCASCADE cannot build here: the feature is left out
    return part, dict(features=feats)


# ----------------------------------------------------------------------------- organic meshes

def icosphere(level):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
         (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    v = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        mid, nf = {}, []

        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[k] = len(v) - 1
            return mid[k]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(v), np.array(f)


def smooth_noise(rng, dirs, octaves):
    """A smooth random field on the unit sphere: a sum of random low-frequency waves."""
    val = np.zeros(len(dirs))
    for k in range(octaves):
        for _ in range(6):
            a = np.array([rng.gauss(0, 1) for _ in range(3)])
            a /= np.linalg.norm(a)
            freq = (k + 1) * rng.uniform(1.0, 2.0)
            val += rng.uniform(0.5, 1.0) / (k + 1) ** 1.5 * np.sin(freq * dirs @ a * math.pi + rng.uniform(0, 6.3))
    return val


def organic(rng, level):
    kind = rng.choice(["blob", "peanut", "handle"])
    res = {"fine": 1.0, "medium": 0.6, "coarse": 0.35}[level]
    if kind == "blob":
        v, f = icosphere({"fine": 5, "medium": 4, "coarse": 3}[level])
        amp = rng.uniform(0.08, 0.2)
        r = 0.5 * (1 + amp * smooth_noise(rng, v, 3) / 2)
        pts = v * r[:, None] * np.array([1, rng.uniform(0.6, 1), rng.uniform(0.5, 1)])
        return pts, f, dict(kind=kind, amplitude=round(amp, 3))
    # a tube surface: peanut (closed at the poles) or handle (a loop, genus 1)
    nu, nv = int(160 * res), int(64 * res)
    if kind == "peanut":
        neck = rng.uniform(0.25, 0.6)
        us = np.linspace(0, math.pi, nu + 1)[1:-1]
        vs = np.linspace(0, 2 * math.pi, nv, endpoint=False)
        prof = np.sin(us) * (1 - (1 - neck) * np.exp(-((us - math.pi / 2) / 0.45) ** 2)) * 0.3
        z = -np.cos(us) * 0.6
        pts = [(0.0, 0.0, -0.6)]
        for p, zz in zip(prof, z):
            for vv in vs:
                pts.append((p * math.cos(vv), p * math.sin(vv), zz))
        pts.append((0.0, 0.0, 0.6))
        pts = np.array(pts)
        f = []
        ring = lambda i, j: 1 + i * nv + j % nv
        for j in range(nv):
            f.append((0, ring(0, j + 1), ring(0, j)))
        for i in range(len(prof) - 1):
            for j in range(nv):
                a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)
                f += [(a, b, c), (a, c, d)]
        last = len(pts) - 1
        for j in range(nv):
            f.append((last, ring(len(prof) - 1, j), ring(len(prof) - 1, j + 1)))
        noise = smooth_noise(rng, pts / (np.linalg.norm(pts, axis=1)[:, None] + 1e-12), 2)
        pts *= (1 + 0.04 * noise)[:, None]
        return pts, np.array(f), dict(kind=kind, neck=round(neck, 3))
    R, r0 = 0.35, rng.uniform(0.06, 0.14)
    us = np.linspace(0, 2 * math.pi, nu, endpoint=False)
    vs = np.linspace(0, 2 * math.pi, nv, endpoint=False)
    wob = [rng.uniform(-0.3, 0.3) for _ in range(4)]
    pts = []
    for u in us:
        Ru = R * (1 + wob[0] * math.sin(2 * u + wob[1]))
        ru = r0 * (1 + 0.5 * wob[2] * math.sin(3 * u + wob[3]))
        c = np.array([Ru * math.cos(u), Ru * math.sin(u), 0.1 * wob[1] * math.sin(u)])
        for vv in vs:
            pts.append(c + ru * (math.cos(vv) * np.array([math.cos(u), math.sin(u), 0]) + math.sin(vv) * np.array([0, 0, 1])))
    pts = np.array(pts)
    idx = lambda i, j: (i % nu) * nv + j % nv
    f = []
    for i in range(nu):
        for j in range(nv):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            f += [(a, b, c), (a, c, d)]
    return pts, np.array(f), dict(kind=kind, tube=round(r0, 3))


def closed_manifold(path):
    """Is the binary STL at `path` a closed, consistently oriented, edge-manifold surface, its
    vertices matched exactly (as a reader would weld them), triangles with a repeated corner
    left out? OpenCASCADE's tessellation of some
    spline unions leaves cracks; such a draw is not a solid and is made again."""
    data = np.fromfile(path, dtype=np.uint8, offset=84)
    rec = data.view(np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    v = rec["v"].reshape(-1, 3)
    _, idx = np.unique(v, axis=0, return_inverse=True)
    t = idx.reshape(-1, 3)
    # triangles with a repeated corner (at a sphere's poles) are dropped, as readers do
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    if (dcount != 1).any():
        return False
    _, ucount = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    return bool((ucount == 2).all())


def write_stl(path, tris):
    import struct
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None] + 1e-300
    with open(path + ".tmp", "wb") as fh:
        fh.write(b"hexsculpt corpus".ljust(80, b" "))
        fh.write(struct.pack("<I", len(tris)))
        rec = np.zeros(len(tris), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["n"], rec["v"] = n, tris
        fh.write(rec.tobytes())
    os.replace(path + ".tmp", path)


# ----------------------------------------------------------------------------- placement

def random_rotation(rng):
    q = np.array([rng.gauss(0, 1) for _ in range(4)])
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def placement(rng):
    s = 10 ** rng.uniform(-2, math.log10(300))
    return random_rotation(rng), np.array([rng.uniform(-2, 2) for _ in range(3)]) * s, s


def build_one(spec, out_dir):
    builders = dict(prismatic=prismatic, turned=turned, blended=blended, thin=thin, smooth=smooth, combo=combo)
    last = None
    for attempt in range(8):
        rng = rng_for(spec, attempt)
        try:
            if spec["family"] == "organic":
                pts, faces, params = organic(rng, spec["level"])
                R, t, s = placement(rng)
                pts = (pts * s) @ R.T + t
                write_stl(os.path.join(out_dir, spec["name"] + ".stl"), pts[faces].astype(np.float32))
                if not closed_manifold(os.path.join(out_dir, spec["name"] + ".stl")):
                    raise ValueError("the tessellation is not a closed manifold surface")
                return dict(spec, params=params, attempt=attempt, smooth=True, scale=s, triangles=len(faces))
            part, params = builders[spec["family"]](rng)
            smooth_part = bool(params.pop("smooth", False))
            return dict(spec, params=params, attempt=attempt, smooth=smooth_part,
                        **export_cad(part, spec, rng, out_dir))
        except Exception as e:  # a construction OpenCASCADE rejects: the next attempt draws anew
            last = f"{type(e).__name__}: {e}"
    raise RuntimeError(f"{spec['name']}: no valid solid in 8 attempts ({last})")


def export_cad(part, spec, rng, out_dir):
    from build123d import Location, export_step, export_stl, scale
    solids = part.solids()
    if len(solids) != 1 or not part.is_valid or part.volume <= 0:
        raise ValueError(f"{len(solids)} solids, valid {part.is_valid}")
    R, t, s = placement(rng)
    part = scale(part, s)
    # the rotation matrix as a Location (a gp_Trsf), then the translation
    from OCP.gp import gp_Trsf
    tr = gp_Trsf()
    tr.SetValues(*R[0], t[0], *R[1], t[1], *R[2], t[2])
    part = part.moved(Location(tr))
    bb = part.bounding_box()
    diag = bb.diagonal
    _, chord, angle = next(lv for lv in LEVELS if lv[0] == spec["level"])
    base = os.path.join(out_dir, spec["name"])
    export_step(part, base + ".step")
    export_stl(part, base + ".stl.tmp", tolerance=chord * diag, angular_tolerance=angle)
    if not closed_manifold(base + ".stl.tmp"):
        raise ValueError("the tessellation is not a closed manifold surface")
    os.replace(base + ".stl.tmp", base + ".stl")
    return dict(scale=s, diagonal=diag, triangles=(os.path.getsize(base + ".stl") - 84) // 50)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir")
    ap.add_argument("--count", type=int, default=322, help="parts (default 322: 46 of each family)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", help="comma-separated part names (e.g. the CI subset)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    a = ap.parse_args(argv)
    os.makedirs(a.out_dir, exist_ok=True)
    specs = [part_spec(i, a.seed) for i in range(a.count)]
    if a.only:
        want = set(a.only.split(","))
        specs = [s for s in specs if s["name"] in want]
        missing = want - {s["name"] for s in specs}
        if missing:
            sys.exit(f"error: no such part in a corpus of {a.count}: {', '.join(sorted(missing))}")
    with ProcessPoolExecutor(max_workers=a.jobs) as ex:
        parts = list(ex.map(build_one, specs, [a.out_dir] * len(specs)))
    manifest = dict(seed=a.seed, count=a.count, families=FAMILIES,
                    levels={n: dict(chord_rel_diag=c, angle_rad=g) for n, c, g in LEVELS}, parts=parts)
    with open(os.path.join(a.out_dir, "manifest.json.tmp"), "w") as fh:
        json.dump(manifest, fh, indent=1)
    os.replace(os.path.join(a.out_dir, "manifest.json.tmp"), os.path.join(a.out_dir, "manifest.json"))
    print(f"{len(parts)} parts in {a.out_dir}")


if __name__ == "__main__":
    main()

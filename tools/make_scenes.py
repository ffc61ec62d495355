#!/usr/bin/env python3
"""Generate seven glTF 2.0 binary test scenes that make ambient/directional
occlusion hard, and check them.

Writes (into ``--out DIR``, default ``assets/scenes`` beside ``tools/``):

  room_window.glb  closed room (0.15 m slabs) lit through one window opening
  pillars.glb      a row of thin (r = 0.02 m) pillars in front of a wall
  bunny_floor.glb  the Stanford bunny (from assets/models/bunny.glb) on a floor
  crevice.glb      a 0.05 m slot between blocks, an inner corner, a 60° V-groove
  table.glb        a table top on four 0.03 m legs and a stool (validation set)
  fence.glb        76 slats 0.01 m wide with 0.03 m gaps (validation set)
  corridor.glb     a 1 m corridor closed at one end, for a low sun (validation set)

Run from anywhere (Python 3.8+, standard library only):

    python3 tools/make_scenes.py                 # writes assets/scenes/*.glb
    python3 tools/make_scenes.py --out /tmp/x    # somewhere else
    python3 tools/make_scenes.py --check-only    # re-check existing files only

``--bunny PATH`` selects the bunny source (default ``assets/models/bunny.glb``
beside ``tools/``). The README for the scenes is ``assets/scenes/README.md``
(hand-written; the numbers in it are the ones this script prints).

Conventions: right-handed, +Y up, metres; triangles counter-clockwise seen
from their front (outside) face. Every file is plain glTF 2.0 without
extensions: one mesh per object (one primitive, TRIANGLES, POSITION float32
VEC3 with min/max, NORMAL float32 VEC3 unit length, uint32 indices), one
material per object (pbrMetallicRoughness.baseColorFactor, metallicFactor 0),
all geometry already in world space (mesh nodes have no transform), and one
perspective camera node (translation + rotation quaternion from a look-at,
world up +Y; glTF cameras look down their local -Z). Boxes and caps are flat
shaded (vertices duplicated per face), cylinder sides and the bunny smooth.

The output is deterministic: same bytes on every run (no timestamps, all
binary data packed with struct as little-endian float32/uint32, JSON written
with fixed key order and separators).

After writing, every file is re-read with the GLB parser below and checked:
header/chunk lengths and 4-byte alignment, buffer/bufferView/accessor sizes,
index range, accessor min/max equal to the data, unit normals, no zero-area
triangles, front faces agreeing with the vertex normals, and every closed
part (each box, each capped cylinder, the bunny) watertight: each edge shared
by exactly two triangles of that part, in opposite directions, with positive
enclosed volume (outward-facing). If ``pygltflib`` is importable the files are
also loaded with it as an independent check.
"""

import argparse
import json
import math
import os
import struct
import sys

GLB_MAGIC = 0x46546C67
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
FLOAT = 5126
UNSIGNED_INT = 5125
TRIANGLES = 4
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
GENERATOR = "dirocc tools/make_scenes.py"
VOXELS = 256
ASPECT = 16.0 / 9.0
ZNEAR = 0.01
ZFAR = 1000.0

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)


def f32(x):
    """Round a Python float to the nearest float32 (as a Python float)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


# ---------------------------------------------------------------- vectors

def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return (a[0] / n, a[1] / n, a[2] / n)


# ---------------------------------------------------------------- mesh building

class Mesh:
    """One object: one primitive, one material, a list of closed parts."""

    def __init__(self, name, material):
        self.name = name
        self.material = material
        self.positions = []  # float32-rounded (x, y, z)
        self.normals = []
        self.indices = []
        self.parts = []  # (label, first triangle, triangle count) of closed parts
        self._part = None

    def begin(self, label):
        self._part = (label, len(self.indices) // 3)

    def end(self):
        label, first = self._part
        self.parts.append((label, first, len(self.indices) // 3 - first))
        self._part = None

    def vertex(self, p, n):
        n = unit(n)
        self.positions.append(tuple(f32(c) for c in p))
        self.normals.append(tuple(f32(c) for c in n))
        return len(self.positions) - 1

    def tri(self, a, b, c, front):
        """Add triangle (a, b, c) (vertex indices), flipped if needed so that
        it is counter-clockwise seen from the side `front` points to."""
        pa, pb, pc = (self.positions[i] for i in (a, b, c))
        if dot(cross(sub(pb, pa), sub(pc, pa)), front) < 0:
            b, c = c, b
        self.indices.extend((a, b, c))

    def quad(self, corners, n):
        """Flat quad (4 corners in cyclic order) with outward normal n."""
        v = [self.vertex(p, n) for p in corners]
        self.tri(v[0], v[1], v[2], n)
        self.tri(v[0], v[2], v[3], n)

    def tri_count(self):
        return len(self.indices) // 3


def box(mesh, label, origin, ax, ay, az):
    """Closed flat-shaded box (parallelepiped): corners origin + i*ax + j*ay + k*az."""
    c = {}
    for i in (0, 1):
        for j in (0, 1):
            for k in (0, 1):
                c[i, j, k] = add(add(add(origin, mul(ax, i)), mul(ay, j)), mul(az, k))
    centre = add(origin, mul(add(add(ax, ay), az), 0.5))
    mesh.begin(label)
    # each face: the 4 corners in cyclic order, axis index fixed at 0 or 1
    for axis in range(3):
        for side in (0, 1):
            cyc = [(0, 0), (1, 0), (1, 1), (0, 1)]
            corners = []
            for u, v in cyc:
                key = [u, v]
                key.insert(axis, side)
                corners.append(c[tuple(key)])
            fc = mul(add(add(corners[0], corners[1]), add(corners[2], corners[3])), 0.25)
            n = unit(cross(sub(corners[1], corners[0]), sub(corners[3], corners[0])))
            if dot(n, sub(fc, centre)) < 0:
                n = mul(n, -1.0)
            mesh.quad(corners, n)
    mesh.end()


def aabox(mesh, label, lo, hi):
    """Axis-aligned closed box from lo to hi (metres)."""
    box(mesh, label, lo, (hi[0] - lo[0], 0.0, 0.0), (0.0, hi[1] - lo[1], 0.0), (0.0, 0.0, hi[2] - lo[2]))


def cylinder(mesh, label, cx, cz, radius, y0, y1, segments):
    """Vertical capped cylinder: smooth side, flat caps; ring positions are
    shared exactly between side and caps so the part is watertight."""
    ring = []
    for i in range(segments):
        t = 2.0 * math.pi * i / segments
        ring.append((math.cos(t), math.sin(t)))
    mesh.begin(label)
    bot = [mesh.vertex((cx + radius * c, y0, cz + radius * s), (c, 0.0, s)) for c, s in ring]
    top = [mesh.vertex((cx + radius * c, y1, cz + radius * s), (c, 0.0, s)) for c, s in ring]
    for i in range(segments):
        j = (i + 1) % segments
        mid = ((ring[i][0] + ring[j][0]) * 0.5, 0.0, (ring[i][1] + ring[j][1]) * 0.5)
        mesh.tri(bot[i], bot[j], top[j], mid)
        mesh.tri(bot[i], top[j], top[i], mid)
    for y, n in ((y1, (0.0, 1.0, 0.0)), (y0, (0.0, -1.0, 0.0))):
        centre = mesh.vertex((cx, y, cz), n)
        rim = [mesh.vertex((cx + radius * c, y, cz + radius * s), n) for c, s in ring]
        for i in range(segments):
            mesh.tri(centre, rim[i], rim[(i + 1) % segments], n)
    mesh.end()


# ---------------------------------------------------------------- camera

def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)):
    """Rotation (x, y, z, w) taking the camera's local -Z to eye->target and
    local +Y towards world up."""
    f = unit(sub(target, eye))
    z = mul(f, -1.0)
    x = unit(cross(up, z))
    y = cross(z, x)
    m00, m01, m02 = x[0], y[0], z[0]
    m10, m11, m12 = x[1], y[1], z[1]
    m20, m21, m22 = x[2], y[2], z[2]
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    n = math.sqrt(sum(c * c for c in q))
    q = tuple(c / n for c in q)
    if q[3] < 0:
        q = tuple(-c for c in q)
    return q


def quat_rotate(q, v):
    x, y, z, w = q
    u = (x, y, z)
    t = mul(cross(u, v), 2.0)
    return add(add(v, mul(t, w)), cross(u, t))


class Camera:
    def __init__(self, eye, target, yfov_deg):
        self.eye = eye
        self.target = target
        self.yfov_deg = yfov_deg
        self.rotation = look_at_quaternion(eye, target)


# ---------------------------------------------------------------- GLB writing

def pad4(b, fill):
    return b + fill * ((4 - len(b) % 4) % 4)


def jfloat(x, digits=9):
    """Stable JSON float: rounded, -0.0 normalised."""
    r = round(x, digits)
    return 0.0 if r == 0 else r


def build_glb(scene_name, meshes, camera):
    blobs, views, accessors = [], [], []
    offset = 0

    def put(raw, target, acc):
        nonlocal offset
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(raw), "target": target})
        acc["bufferView"] = len(views) - 1
        accessors.append(acc)
        blobs.append(pad4(raw, b"\0"))
        offset += len(blobs[-1])
        return len(accessors) - 1

    materials, mat_index = [], {}
    gl_meshes, nodes = [], []
    for m in meshes:
        mname, colour = m.material
        if mname not in mat_index:
            mat_index[mname] = len(materials)
            materials.append({
                "name": mname,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [float(c) for c in colour] + [1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8,
                },
            })
        pos_raw = b"".join(struct.pack("<3f", *p) for p in m.positions)
        nrm_raw = b"".join(struct.pack("<3f", *n) for n in m.normals)
        idx_raw = struct.pack("<%dI" % len(m.indices), *m.indices)
        lo = [min(p[i] for p in m.positions) for i in range(3)]
        hi = [max(p[i] for p in m.positions) for i in range(3)]
        a_pos = put(pos_raw, ARRAY_BUFFER, {
            "componentType": FLOAT, "count": len(m.positions), "type": "VEC3", "min": lo, "max": hi})
        a_nrm = put(nrm_raw, ARRAY_BUFFER, {
            "componentType": FLOAT, "count": len(m.normals), "type": "VEC3"})
        a_idx = put(idx_raw, ELEMENT_ARRAY_BUFFER, {
            "componentType": UNSIGNED_INT, "count": len(m.indices), "type": "SCALAR",
            "min": [min(m.indices)], "max": [max(m.indices)]})
        gl_meshes.append({"name": m.name, "primitives": [{
            "attributes": {"POSITION": a_pos, "NORMAL": a_nrm},
            "indices": a_idx, "material": mat_index[mname], "mode": TRIANGLES}]})
        nodes.append({"name": m.name, "mesh": len(gl_meshes) - 1})

    nodes.append({
        "name": "camera",
        "camera": 0,
        "translation": [jfloat(c) for c in camera.eye],
        "rotation": [jfloat(c) for c in camera.rotation],
    })
    # The camera node comes first in the scene's node list (the renderer reads
    # the first camera node it meets).
    scene_nodes = [len(nodes) - 1] + list(range(len(nodes) - 1))
    bin_chunk = b"".join(blobs)
    gltf = {
        "asset": {"version": "2.0", "generator": GENERATOR},
        "scene": 0,
        "scenes": [{"name": scene_name, "nodes": scene_nodes}],
        "nodes": nodes,
        "cameras": [{"name": "camera", "type": "perspective", "perspective": {
            "yfov": jfloat(math.radians(camera.yfov_deg)),
            "aspectRatio": jfloat(ASPECT),
            "znear": ZNEAR,
            "zfar": ZFAR}}],
        "meshes": gl_meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(bin_chunk)}],
    }
    json_chunk = pad4(json.dumps(gltf, separators=(",", ":")).encode("utf-8"), b" ")
    total = 12 + 8 + len(json_chunk) + 8 + len(bin_chunk)
    return (struct.pack("<III", GLB_MAGIC, 2, total)
            + struct.pack("<II", len(json_chunk), CHUNK_JSON) + json_chunk
            + struct.pack("<II", len(bin_chunk), CHUNK_BIN) + bin_chunk)


# ---------------------------------------------------------------- GLB reading

def parse_glb(data):
    """-> (json dict, BIN chunk bytes); strict about the container layout."""
    if len(data) < 12:
        raise ValueError("file shorter than a GLB header")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC or version != 2:
        raise ValueError("not a glTF 2.0 binary")
    if length != len(data):
        raise ValueError("header length %d != file length %d" % (length, len(data)))
    if length % 4:
        raise ValueError("file length %d not a multiple of 4" % length)
    off, js, bin_, n = 12, None, None, 0
    while off < length:
        if off + 8 > length:
            raise ValueError("truncated chunk header at %d" % off)
        clen, ctype = struct.unpack_from("<II", data, off)
        if clen % 4 or off % 4:
            raise ValueError("chunk at %d (length %d) not 4-byte aligned" % (off, clen))
        body = data[off + 8: off + 8 + clen]
        if len(body) != clen:
            raise ValueError("truncated chunk at %d" % off)
        if n == 0:
            if ctype != CHUNK_JSON:
                raise ValueError("first chunk is not JSON")
            js = json.loads(body.decode("utf-8"))
        elif n == 1 and ctype == CHUNK_BIN:
            bin_ = body
        n += 1
        off += 8 + clen
    if js is None:
        raise ValueError("no JSON chunk")
    return js, bin_


COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
COMP_FMT = {5125: ("I", 4), 5126: ("f", 4), 5123: ("H", 2), 5121: ("B", 1)}


def read_accessor(js, bin_, i):
    """-> list of tuples (one per element), checking the views' sizes."""
    acc = js["accessors"][i]
    bv = js["bufferViews"][acc["bufferView"]]
    if bv.get("buffer", 0) != 0:
        raise ValueError("accessor %d: buffer %d is not the GLB buffer" % (i, bv["buffer"]))
    fmt, size = COMP_FMT[acc["componentType"]]
    k = COMPONENTS[acc["type"]]
    start = bv.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = bv.get("byteStride", k * size)
    if start % size:
        raise ValueError("accessor %d misaligned" % i)
    need = acc.get("byteOffset", 0) + (acc["count"] - 1) * stride + k * size
    if need > bv["byteLength"]:
        raise ValueError("accessor %d needs %d bytes > bufferView %d" % (i, need, bv["byteLength"]))
    if bv.get("byteOffset", 0) + bv["byteLength"] > len(bin_):
        raise ValueError("bufferView of accessor %d runs past the BIN chunk" % i)
    if stride == k * size:
        flat = struct.unpack_from("<%d%s" % (acc["count"] * k, fmt), bin_, start)
        return acc, [flat[j * k:(j + 1) * k] for j in range(acc["count"])]
    return acc, [struct.unpack_from("<%d%s" % (k, fmt), bin_, start + j * stride) for j in range(acc["count"])]


def read_scene(path):
    """Parse a GLB written here -> (json, [(name, positions, normals, tris)], camera dict)."""
    data = open(path, "rb").read()
    js, bin_ = parse_glb(data)
    meshes = []
    for m in js["meshes"]:
        prim = m["primitives"][0]
        _, p = read_accessor(js, bin_, prim["attributes"]["POSITION"])
        _, n = read_accessor(js, bin_, prim["attributes"]["NORMAL"])
        _, idx = read_accessor(js, bin_, prim["indices"])
        flat = [i[0] for i in idx]
        tris = [tuple(flat[3 * t:3 * t + 3]) for t in range(len(flat) // 3)]
        meshes.append((m["name"], p, n, tris))
    return js, bin_, meshes


# ---------------------------------------------------------------- checks

class CheckError(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise CheckError(msg)


def watertight(positions, tris, label):
    """Each undirected edge (by exact float32 position) used by exactly two
    triangles, once in each direction; positive signed volume."""
    edges = {}
    vol = 0.0
    for a, b, c in tris:
        pa, pb, pc = positions[a], positions[b], positions[c]
        for u, v in ((pa, pb), (pb, pc), (pc, pa)):
            edges[(u, v)] = edges.get((u, v), 0) + 1
        vol += dot(pa, cross(pb, pc)) / 6.0
    for (u, v), cnt in edges.items():
        check(cnt == 1, "%s: directed edge %s->%s used %d times" % (label, u, v, cnt))
        check(edges.get((v, u), 0) == 1, "%s: edge %s->%s has no opposite (open or non-manifold)" % (label, u, v))
    check(vol > 0, "%s: enclosed volume %.3g not positive (inward-facing?)" % (label, vol))
    return vol


def validate(path, meshes_built, camera, smooth_min_dot=0.0):
    """Re-read `path` and check it against the rules; returns a stats dict."""
    data = open(path, "rb").read()
    js, bin_, meshes = read_scene(path)
    check(js["asset"]["version"] == "2.0", "asset.version")
    check("extensionsUsed" not in js and "extensionsRequired" not in js, "uses extensions")
    check(bin_ is not None and js["buffers"][0]["byteLength"] == len(bin_), "buffer byteLength != BIN chunk")
    check(len(js["buffers"]) == 1 and "uri" not in js["buffers"][0], "one embedded buffer")
    for bv in js["bufferViews"]:
        check(bv["byteOffset"] % 4 == 0, "bufferView offset not 4-aligned")
    check(len(meshes) == len(meshes_built), "mesh count")
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    tri_total = 0
    for mi, (m_js, (name, p, n, tris), built) in enumerate(zip(js["meshes"], meshes, meshes_built)):
        check(len(m_js["primitives"]) == 1, "%s: one primitive" % name)
        prim = m_js["primitives"][0]
        check(prim.get("mode") == TRIANGLES and "extensions" not in prim, "%s: mode/extension" % name)
        pacc = js["accessors"][prim["attributes"]["POSITION"]]
        nacc = js["accessors"][prim["attributes"]["NORMAL"]]
        iacc = js["accessors"][prim["indices"]]
        check(pacc["componentType"] == FLOAT and pacc["type"] == "VEC3", "%s: POSITION type" % name)
        check(nacc["componentType"] == FLOAT and nacc["type"] == "VEC3", "%s: NORMAL type" % name)
        check(iacc["componentType"] == UNSIGNED_INT and iacc["type"] == "SCALAR", "%s: index type" % name)
        for acc in (pacc, nacc, iacc):
            size = acc["count"] * COMPONENTS[acc["type"]] * 4
            check(js["bufferViews"][acc["bufferView"]]["byteLength"] == size, "%s: view byteLength" % name)
        check(nacc["count"] == pacc["count"], "%s: NORMAL count" % name)
        check(iacc["count"] % 3 == 0 and iacc["count"] == 3 * len(tris), "%s: index count" % name)
        check(pacc["min"] == [min(v[i] for v in p) for i in range(3)], "%s: POSITION min" % name)
        check(pacc["max"] == [max(v[i] for v in p) for i in range(3)], "%s: POSITION max" % name)
        flat = [i for t in tris for i in t]
        check(iacc["min"] == [min(flat)] and iacc["max"] == [max(flat)], "%s: index min/max" % name)
        check(0 <= min(flat) and max(flat) < pacc["count"], "%s: index out of range" % name)
        used = set(flat)
        check(len(used) == pacc["count"], "%s: %d unused vertices" % (name, pacc["count"] - len(used)))
        for v in n:
            check(abs(norm(v) - 1.0) < 1e-6, "%s: normal %s not unit" % (name, v))
        check(p == built.positions and [tuple(v) for v in n] == built.normals
              and flat == built.indices, "%s: data differ from what was built" % name)
        mat = js["materials"][prim["material"]]
        pbr = mat["pbrMetallicRoughness"]
        check(len(pbr["baseColorFactor"]) == 4 and pbr["metallicFactor"] == 0.0, "%s: material" % name)
        for t, (a, b, c) in enumerate(tris):
            pa, pb, pc = p[a], p[b], p[c]
            g = cross(sub(pb, pa), sub(pc, pa))
            area = 0.5 * norm(g)
            check(area > 1e-10, "%s: triangle %d degenerate (area %.3g)" % (name, t, area))
            g = unit(g)
            for vi in (a, b, c):
                check(dot(g, n[vi]) > smooth_min_dot,
                      "%s: triangle %d faces away from its vertex normal" % (name, t))
        for label, first, count in built.parts:
            watertight(p, tris[first:first + count], "%s/%s" % (name, label))
        check(sum(c for _, _, c in built.parts) == len(tris), "%s: triangles outside closed parts" % name)
        for i in range(3):
            lo[i] = min(lo[i], pacc["min"][i])
            hi[i] = max(hi[i], pacc["max"][i])
        tri_total += len(tris)

    # camera
    check(len(js["cameras"]) == 1, "one camera")
    cam = js["cameras"][0]
    check(cam["type"] == "perspective", "camera type")
    pers = cam["perspective"]
    check(abs(pers["aspectRatio"] - ASPECT) < 1e-6 and pers["znear"] == ZNEAR, "camera aspect/znear")
    check(abs(math.degrees(pers["yfov"]) - camera.yfov_deg) < 1e-6, "camera yfov")
    cam_nodes = [i for i, nd in enumerate(js["nodes"]) if "camera" in nd]
    check(len(cam_nodes) == 1 and js["scenes"][0]["nodes"][0] == cam_nodes[0], "camera node first in scene")
    nd = js["nodes"][cam_nodes[0]]
    q = nd["rotation"]
    check(abs(math.sqrt(sum(c * c for c in q)) - 1.0) < 1e-6, "camera quaternion not unit")
    fwd = quat_rotate(q, (0.0, 0.0, -1.0))
    upv = quat_rotate(q, (0.0, 1.0, 0.0))
    right = quat_rotate(q, (1.0, 0.0, 0.0))
    want = unit(sub(camera.target, camera.eye))
    check(dot(fwd, want) > 1 - 1e-8, "camera does not look at its target")
    check(abs(right[1]) < 1e-8 and upv[1] > 0, "camera roll (right vector not horizontal)")
    check(max(abs(a - b) for a, b in zip(nd["translation"], camera.eye)) < 1e-8, "camera translation")
    for nd in js["nodes"]:
        if "mesh" in nd:
            check(not any(k in nd for k in ("matrix", "translation", "rotation", "scale")),
                  "mesh node has a transform")

    checked = "own parser"
    try:
        import pygltflib  # optional independent parser
    except ImportError:
        pygltflib = None
    if pygltflib is not None:
        g = pygltflib.GLTF2().load_binary(path)
        check(len(g.accessors) == len(js["accessors"]) and len(g.meshes) == len(js["meshes"]),
              "pygltflib: accessor/mesh count")
        check(len(g.binary_blob()) == len(bin_), "pygltflib: BIN size")
        check(g.cameras[0].perspective.yfov == pers["yfov"], "pygltflib: camera")
        checked = "own parser + pygltflib %s" % getattr(pygltflib, "__version__", "")
    extent = max(h - l for l, h in zip(lo, hi))
    return {"bytes": len(data), "triangles": tri_total, "lo": lo, "hi": hi,
            "extent": extent, "voxel": extent / VOXELS, "checked": checked}


# ---------------------------------------------------------------- scenes

GREY = (0.8, 0.8, 0.8)


def scene_room_window():
    """Closed room, interior x,z in [-2, 2], y in [0, 2.5]; slabs 0.15 m;
    one 1.2 m x 1.0 m window in the -X wall."""
    t = 0.15
    X, Y, Z = 2.0, 2.5, 2.0
    meshes = []
    floor = Mesh("floor", ("floor_wood", (0.62, 0.48, 0.34)))
    aabox(floor, "floor", (-X - t, -t, -Z - t), (X + t, 0.0, Z + t))
    ceiling = Mesh("ceiling", ("ceiling_white", (0.85, 0.85, 0.83)))
    aabox(ceiling, "ceiling", (-X - t, Y, -Z - t), (X + t, Y + t, Z + t))
    wall = ("wall_plaster", (0.80, 0.76, 0.68))
    # window in the -X wall: z in [wz0, wz1], y in [wy0, wy1]
    wz0, wz1, wy0, wy1 = -1.0, 0.2, 0.8, 1.8
    wxm = Mesh("wall_-x_window", wall)
    aabox(wxm, "left_of_window", (-X - t, 0.0, -Z - t), (-X, Y, wz0))
    aabox(wxm, "right_of_window", (-X - t, 0.0, wz1), (-X, Y, Z + t))
    aabox(wxm, "below_window", (-X - t, 0.0, wz0), (-X, wy0, wz1))
    aabox(wxm, "above_window", (-X - t, wy1, wz0), (-X, Y, wz1))
    wxp = Mesh("wall_+x", wall)
    aabox(wxp, "wall", (X, 0.0, -Z - t), (X + t, Y, Z + t))
    wzm = Mesh("wall_-z", wall)
    aabox(wzm, "wall", (-X, 0.0, -Z - t), (X, Y, -Z))
    wzp = Mesh("wall_+z", wall)
    aabox(wzp, "wall", (-X, 0.0, Z), (X, Y, Z + t))
    table = Mesh("table", ("table_walnut", (0.45, 0.28, 0.18)))
    aabox(table, "table", (-1.3, 0.0, -1.7), (-0.5, 0.75, -0.9))
    chest = Mesh("chest", ("chest_blue", (0.30, 0.42, 0.62)))
    aabox(chest, "chest", (1.3, 0.0, -1.9), (1.9, 0.5, -1.3))
    meshes = [floor, ceiling, wxm, wxp, wzm, wzp, table, chest]
    cam = Camera((-1.2, 1.6, 1.7), (0.7, 0.05, -1.3), 60.0)
    info = {"thickness": {"walls, floor, ceiling (slabs)": t},
            "window": {"wall": "-X (x = -2.15 .. -2.0)", "z": (wz0, wz1), "y": (wy0, wy1)}}
    return meshes, cam, info


def scene_pillars():
    """Floor 4 x 3 x 0.1, back wall 4 x 2.5 x 0.1, eleven pillars r = 0.02 m,
    2 m tall, 20 segments, 0.25 m in front of the wall, 0.25 m apart."""
    meshes = []
    floor = Mesh("floor", ("floor_grey", (0.70, 0.70, 0.68)))
    aabox(floor, "floor", (-2.0, -0.1, -1.5), (2.0, 0.0, 1.5))
    wall = Mesh("back_wall", ("wall_sand", (0.82, 0.74, 0.60)))
    aabox(wall, "wall", (-2.0, 0.0, -1.5), (2.0, 2.5, -1.4))
    radius, height, segs, count, spacing = 0.02, 2.0, 20, 11, 0.25
    pz = -1.4 + 0.25  # 0.25 m in front of the wall's front face
    pillars = Mesh("pillars", ("pillar_terracotta", (0.72, 0.36, 0.24)))
    for i in range(count):
        x = (i - (count - 1) / 2.0) * spacing
        cylinder(pillars, "pillar_%d" % i, x, pz, radius, 0.0, height, segs)
    meshes = [floor, wall, pillars]
    cam = Camera((0.55, 1.3, 2.6), (0.0, 1.0, -1.2), 50.0)
    info = {"thickness": {"floor slab": 0.1, "back wall": 0.1, "pillar diameter": 2 * radius},
            "pillars": {"count": count, "radius": radius, "height": height, "segments": segs,
                        "spacing": spacing, "gap_to_wall": 0.25, "z": pz}}
    return meshes, cam, info


def load_bunny(path):
    js, bin_ = parse_glb(open(path, "rb").read())
    check(len(js["meshes"]) == 1 and len(js["meshes"][0]["primitives"]) == 1, "bunny: one primitive")
    for nd in js.get("nodes", []):
        check(not any(k in nd for k in ("matrix", "translation", "rotation", "scale")),
              "bunny: node transform not supported here")
    prim = js["meshes"][0]["primitives"][0]
    check(prim.get("mode", TRIANGLES) == TRIANGLES, "bunny: not triangles")
    _, p = read_accessor(js, bin_, prim["attributes"]["POSITION"])
    _, n = read_accessor(js, bin_, prim["attributes"]["NORMAL"])
    _, idx = read_accessor(js, bin_, prim["indices"])
    flat = [i[0] for i in idx]
    return p, n, flat


def scene_bunny(bunny_path):
    """Bunny 0.6 m tall, turned 45 deg about +Y, lowest vertex on y = 0, on a
    3 x 3 x 0.05 floor."""
    meshes = []
    floor = Mesh("floor", ("floor_slate", (0.55, 0.58, 0.62)))
    aabox(floor, "floor", (-1.5, -0.05, -1.5), (1.5, 0.0, 1.5))
    p, n, idx = load_bunny(bunny_path)
    ylo = min(v[1] for v in p)
    yhi = max(v[1] for v in p)
    s = 0.6 / (yhi - ylo)
    cx = 0.5 * (min(v[0] for v in p) + max(v[0] for v in p))
    cz = 0.5 * (min(v[2] for v in p) + max(v[2] for v in p))
    # The source bunny looks roughly along (-0.74, 0, 0.67) (about -X); 45 deg
    # turns it to look about +Z, so the camera (azimuth ~45 deg) sees a 3/4 view.
    yaw = 45.0
    ang = math.radians(yaw)
    ca, sa = math.cos(ang), math.sin(ang)

    def rot(x, z):  # rotation about +Y by ang (right-handed)
        return (ca * x + sa * z, -sa * x + ca * z)

    bunny = Mesh("bunny", ("bunny_ivory", (0.86, 0.82, 0.74)))
    for v, nv in zip(p, n):
        x, z = rot((v[0] - cx) * s, (v[2] - cz) * s)
        bunny.positions.append((f32(x), f32((v[1] - ylo) * s), f32(z)))
        nx, nz = rot(nv[0], nv[2])
        u = unit((nx, nv[1], nz))
        bunny.normals.append(tuple(f32(c) for c in u))
    bunny.indices = list(idx)
    bunny.parts.append(("bunny", 0, len(idx) // 3))
    check(min(q[1] for q in bunny.positions) == 0.0, "bunny does not touch y = 0")
    meshes = [floor, bunny]
    cam = Camera((0.85, 0.58, 0.95), (0.0, 0.24, 0.0), 40.0)
    info = {"thickness": {"floor slab": 0.05},
            "bunny": {"scale": s, "yaw_deg": yaw, "triangles": len(idx) // 3,
                      "vertices": len(p), "height": (yhi - ylo) * s}}
    return meshes, cam, info


def scene_crevice():
    """Floor 4.4 x 3 x 0.1; two 1 x 0.8 x 1 blocks with a 0.05 m slot; an
    inner corner (two 0.1 m walls, 1.2 m tall); a 60-degree V-groove of two
    0.05 m slabs."""
    meshes = []
    floor = Mesh("floor", ("floor_concrete", (0.66, 0.66, 0.64)))
    aabox(floor, "floor", (-2.2, -0.1, -1.5), (2.2, 0.0, 1.5))
    slot = 0.05
    blocks = Mesh("slot_blocks", ("block_green", (0.42, 0.60, 0.44)))
    sx = -0.3  # slot centre (x); the slot runs along z, open at both ends and on top
    aabox(blocks, "block_left", (sx - slot / 2 - 1.0, 0.0, -1.2), (sx - slot / 2, 0.8, -0.2))
    aabox(blocks, "block_right", (sx + slot / 2, 0.0, -1.2), (sx + slot / 2 + 1.0, 0.8, -0.2))
    # inner corner (back left): two walls and the floor meet at (-2.0, y, -1.3)
    corner = Mesh("inner_corner", ("corner_rose", (0.78, 0.52, 0.52)))
    wt, wh = 0.1, 1.2
    aabox(corner, "wall_along_x", (-2.0, 0.0, -1.4), (-1.2, wh, -1.3))
    aabox(corner, "wall_along_z", (-2.1, 0.0, -1.4), (-2.0, wh, -0.4))
    # V-groove (front right) along z: the inner faces meet at (gx, 0, z); each
    # slab rises 30 deg off the vertical, so the inner faces meet at 60 deg.
    groove = Mesh("v_groove", ("groove_ochre", (0.80, 0.64, 0.30)))
    gx, gz0, gz1, L, gt = 1.3, -0.4, 0.8, 0.7, 0.05
    half = math.radians(30.0)  # half the opening angle, from the vertical
    for label, sgn in (("slab_left", -1.0), ("slab_right", 1.0)):
        d = (sgn * math.sin(half), math.cos(half), 0.0)  # up the slope
        out = (sgn * math.cos(half), -math.sin(half), 0.0)  # away from the groove
        box(groove, label, (gx, 0.0, gz0), mul(d, L), mul(out, gt), (0.0, 0.0, gz1 - gz0))
    meshes = [floor, blocks, corner, groove]
    cam = Camera((0.6, 1.6, 2.5), (0.1, 0.25, -0.7), 55.0)
    info = {"thickness": {"floor slab": 0.1, "slot width": slot, "corner walls": wt, "V-groove slabs": gt},
            "groove": {"opening_deg": 60.0, "slab_length": L, "depth": L * math.cos(half),
                       "mouth": 2 * L * math.sin(half)}}
    return meshes, cam, info


def legs(mesh, lo, hi, side, inset):
    """Four square legs of `side` from the floor to the underside lo[1] of
    the top lo..hi, `inset` in from its corners."""
    x0, x1 = lo[0] + inset, hi[0] - inset - side
    z0, z1 = lo[2] + inset, hi[2] - inset - side
    for i, (x, z) in enumerate(((x0, z0), (x1, z0), (x0, z1), (x1, z1))):
        aabox(mesh, "leg_%d" % i, (x, 0.0, z), (x + side, lo[1], z + side))


def scene_table():
    """Floor 4 x 3 x 0.1; a 1.4 x 0.8 table top 0.04 m thick on four
    0.03 m legs (0.72 m tall); a stool with 0.025 m legs beside it."""
    floor = Mesh("floor", ("floor_oak", (0.64, 0.52, 0.40)))
    aabox(floor, "floor", (-2.0, -0.1, -1.5), (2.0, 0.0, 1.5))
    table = Mesh("table", ("table_white", (0.82, 0.80, 0.76)))
    top_lo, top_hi, leg, inset = (-0.7, 0.72, -0.6), (0.7, 0.76, 0.2), 0.03, 0.05
    aabox(table, "top", top_lo, top_hi)
    legs(table, top_lo, top_hi, leg, inset)
    stool = Mesh("stool", ("stool_red", (0.66, 0.24, 0.20)))
    seat_lo, seat_hi, sleg = (0.95, 0.45, -0.05), (1.3, 0.48, 0.3), 0.025
    aabox(stool, "seat", seat_lo, seat_hi)
    legs(stool, seat_lo, seat_hi, sleg, 0.0)
    cam = Camera((0.9, 1.1, 2.3), (0.1, 0.3, -0.2), 50.0)
    info = {"thickness": {"floor slab": 0.1, "table top": top_hi[1] - top_lo[1], "table legs": leg,
                          "stool legs": sleg, "stool seat": seat_hi[1] - seat_lo[1]},
            "table": {"top_y": top_lo[1], "legs": 4, "stool_seat_y": seat_lo[1]}}
    return [floor, table, stool], cam, info


def scene_fence():
    """Floor 4 x 3 x 0.1; a 3 m fence of 75 vertical slats 0.01 m thick
    (under one voxel), 0.04 m apart, 1.2 m tall, on two rails."""
    floor = Mesh("floor", ("floor_gravel", (0.60, 0.58, 0.54)))
    aabox(floor, "floor", (-2.0, -0.1, -1.5), (2.0, 0.0, 1.5))
    fence = Mesh("fence", ("fence_wood", (0.70, 0.56, 0.38)))
    x0, x1, z, depth, thick, pitch, height = -1.5, 1.5, -0.3, 0.04, 0.01, 0.04, 1.2
    count = int(round((x1 - x0) / pitch)) + 1
    for i in range(count):
        x = x0 + i * pitch
        aabox(fence, "slat_%d" % i, (x - thick / 2, 0.0, z - depth / 2), (x + thick / 2, height, z + depth / 2))
    rail = 0.03
    for label, y in (("rail_low", 0.25), ("rail_high", 0.95)):
        aabox(fence, label, (x0 - 0.05, y, z + depth / 2), (x1 + 0.05, y + rail, z + depth / 2 + rail))
    cam = Camera((1.1, 1.5, 2.2), (0.0, 0.35, -0.6), 50.0)
    info = {"thickness": {"floor slab": 0.1, "slats": thick, "gap between slats": pitch - thick, "rails": rail},
            "fence": {"slats": count, "pitch": pitch, "height": height, "z": z}}
    return [floor, fence], cam, info


def scene_corridor():
    """Floor 4 x 4 x 0.1; a corridor 1 m wide and 2 m tall along x, closed
    at -x (a concave end with two inner corners), open at +x and on top;
    walls 0.1 m."""
    floor = Mesh("floor", ("floor_stone", (0.68, 0.66, 0.62)))
    aabox(floor, "floor", (-2.0, -0.1, -2.0), (2.0, 0.0, 2.0))
    walls = Mesh("walls", ("wall_lime", (0.84, 0.82, 0.74)))
    t, half, h, xa, xb = 0.1, 0.5, 2.0, -1.6, 1.6
    aabox(walls, "wall_-z", (xa, 0.0, -half - t), (xb, h, -half))
    aabox(walls, "wall_+z", (xa, 0.0, half), (xb, h, half + t))
    aabox(walls, "end_wall", (xa - t, 0.0, -half - t), (xa, h, half + t))
    cam = Camera((3.3, 2.3, 0.35), (-1.0, 0.0, 0.0), 45.0)
    info = {"thickness": {"floor slab": 0.1, "walls": t, "corridor width": 2 * half},
            "corridor": {"x": (xa, xb), "height": h, "open_end": "+x"}}
    return [floor, walls], cam, info


# ---------------------------------------------------------------- main

def fmt3(v, d=3):
    return "(" + ", ".join("%.*f" % (d, c) for c in v) + ")"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "assets", "scenes"),
                    help="output directory (default: assets/scenes beside tools/)")
    ap.add_argument("--bunny", default=os.path.join(REPO, "assets", "models", "bunny.glb"),
                    help="bunny source GLB (default: assets/models/bunny.glb)")
    ap.add_argument("--check-only", action="store_true",
                    help="do not write; re-check the files already in --out against a fresh build")
    args = ap.parse_args(argv)

    scenes = [
        ("room_window", scene_room_window()),
        ("pillars", scene_pillars()),
        ("bunny_floor", scene_bunny(args.bunny)),
        ("crevice", scene_crevice()),
        ("table", scene_table()),
        ("fence", scene_fence()),
        ("corridor", scene_corridor()),
    ]
    if not args.check_only:
        os.makedirs(args.out, exist_ok=True)
    failed = False
    for name, (meshes, cam, info) in scenes:
        path = os.path.join(args.out, name + ".glb")
        data = build_glb(name, meshes, cam)
        if args.check_only:
            same = os.path.exists(path) and open(path, "rb").read() == data
            print("%s: %s" % (path, "identical to a fresh build" if same else "DIFFERS from a fresh build"))
            failed |= not same
        else:
            with open(path, "wb") as fh:
                fh.write(data)
        try:
            st = validate(path, meshes, cam, smooth_min_dot=0.0)
        except (CheckError, ValueError, KeyError) as e:
            print("%s: CHECK FAILED: %s" % (path, e))
            failed = True
            continue
        parts = sum(len(m.parts) for m in meshes)
        print("%s: %d bytes, %d triangles in %d meshes (%d closed parts, all watertight), checked by %s"
              % (path, st["bytes"], st["triangles"], len(meshes), parts, st["checked"]))
        print("  bounds %s .. %s, largest extent %.3f m -> voxel %.2f cm at %d^3"
              % (fmt3(st["lo"]), fmt3(st["hi"]), st["extent"], 100 * st["voxel"], VOXELS))
        for m in meshes:
            print("  mesh %-16s %6d triangles  material %s %s"
                  % (m.name, m.tri_count(), m.material[0], m.material[1]))
        for what, th in info["thickness"].items():
            print("  thickness %-30s %.3f m = %.2f voxels (%.2f at 128^3, %.2f at 64^3)"
                  % (what, th, th / st["voxel"], th / (st["extent"] / 128), th / (st["extent"] / 64)))
        for k, v in info.items():
            if k != "thickness":
                print("  %s: %s" % (k, ", ".join("%s=%s" % (a, (("%.6g" % b) if isinstance(b, float) else b))
                                                 for a, b in v.items())))
        print("  camera eye %s target %s yfov %.1f deg (aspect 16:9, znear %.2f, zfar %g), rotation xyzw %s"
              % (fmt3(cam.eye), fmt3(cam.target), cam.yfov_deg, ZNEAR, ZFAR, fmt3(cam.rotation, 6)))
    if failed:
        print("FAILED")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())

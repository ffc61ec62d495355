#!/usr/bin/env python3
"""Convert the CC0 assets of the npm package @pmndrs/assets into files dirocc reads.

What it reads
-------------
An unpacked (or packed, .tgz) copy of the npm package ``@pmndrs/assets``
(tested with v1.7.0). That package stores every asset as a base64 ``data:``
URI inside an ES module:

* ``package/hdri/<name>.exr.js``  -- Poly Haven HDRIs, 512x256 equirectangular,
  OpenEXR scanline, DWAB compression, channels B,G,R as HALF.
* ``package/models/<name>.glb.js`` -- glTF 2.0 binaries whose single primitive
  is compressed with KHR_draco_mesh_compression (extensionsRequired).

What it writes
--------------
* ``<out>/env/<name>.exr`` -- the same texels, bit for bit, re-encoded as an
  OpenEXR the Rust ``exr`` crate (1.7x) can read: scanline, ZIP compression,
  channels R,G,B, HALF when the source is HALF (the sources are; the largest
  magnitude, ~3e4, fits half's 65504), FLOAT otherwise. Nothing is clamped:
  DWA ringing leaves negative texels in the decoded data and they are kept so
  the Rust loader sees (and reports) them. Resolution is unchanged.
* ``<out>/models/bunny.glb`` and ``<out>/models/suzanne.glb`` (package names
  ``bunny`` and ``suzi``) -- plain glTF 2.0 binaries without any extension:
  one mesh with one triangle primitive (POSITION float32 VEC3 with min/max,
  NORMAL float32 VEC3, uint32 indices), one node (the source node transform,
  if any, is kept), one material with pbrMetallicRoughness.baseColorFactor
  (the source factor, or 0.8,0.8,0.8,1 if it has none; textures and
  alphaMode are dropped, so the material is OPAQUE).

It prints, per HDRI (all HDRIs in the package, written or not): resolution,
pixel type written, min, max, the number of negative channel values ("neg
vals") and of texels with any negative channel ("neg texels"), non-finite
values, "1-ch" (bright texels, max channel > 50, whose smallest channel is
below 2% of the largest: colour destroyed by the lossy DWA source, e.g.
park's sun decodes as RGB (0, 0, 11800)), the elevation of the brightest
texel, "top0.1%E" (share of the solid-angle weighted luminance energy in the
brightest 0.1% of texels; large => a sun or small bright lights, flagged
"peaked" above 0.3) and "E_up" (luminance irradiance an unoccluded up-facing
surface receives from the upper hemisphere; a white Lambertian surface has
radiance E_up / pi). Per model: vertices, triangles, bounds. Every written
file is read back and checked: EXR texels compared bit for bit with the
decoded source; GLB chunk structure, accessor counts and byteLengths, index
range, and the data compared with the Draco decode.

How to run
----------
    cd /tmp && npm pack @pmndrs/assets          # -> pmndrs-assets-1.7.0.tgz
    pip install openexr DracoPy numpy           # openexr >= 3.2 (the `OpenEXR` module)
    python3 tools/convert_assets.py /tmp/pmndrs-assets-1.7.0.tgz

Options: ``--out DIR`` (default: ``assets/`` next to this ``tools/``),
``--hdri a,b,c`` (which HDRIs to write; default: the DEFAULT_HDRIS below),
``--all-hdri`` (write every HDRI in the package), ``--stats-only`` (write
nothing, print the statistics).

Pip packages: openexr (module ``OpenEXR``), DracoPy, numpy. Optional:
pygltflib -- if importable, each written .glb is also loaded with it as an
independent parser.
"""

import argparse
import base64
import json
import math
import os
import re
import struct
import sys
import tarfile
import tempfile

import numpy as np
import OpenEXR
import DracoPy

# The HDRIs committed to the repository (keep the total small). Sun / small
# bright source maps first, then diffuse ones.
# (park, sunrise and sunset are left out: their decoded sun is one-channel
# only -- e.g. park's sun is (0, 0, 11800) -- a DWA encoding artefact; see the
# "1-ch" column.)
DEFAULT_HDRIS = ["sky", "esplanade", "studio", "city", "venice", "apartment", "dawn", "forest", "warehouse"]

# package model name -> output file stem
MODELS = {"bunny": "bunny", "suzi": "suzanne"}

HALF_MAX = 65504.0
DEFAULT_BASE_COLOR = [0.8, 0.8, 0.8, 1.0]

GLB_MAGIC = 0x46546C67  # 'glTF'
CHUNK_JSON = 0x4E4F534A  # 'JSON'
CHUNK_BIN = 0x004E4942  # 'BIN\0'

# glTF constants
FLOAT = 5126
UNSIGNED_INT = 5125
UNSIGNED_SHORT = 5123
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
TRIANGLES = 4


# ---------------------------------------------------------------- package io

class Package:
    """Files of the npm package, from an unpacked directory or a .tgz."""

    def __init__(self, path):
        self.path = path
        self._tar = None
        if os.path.isdir(path):
            # accept both ".../package" and its parent
            if os.path.isdir(os.path.join(path, "package")):
                path = os.path.join(path, "package")
            self.root = path
        else:
            self._tar = tarfile.open(path, "r:*")
            self._members = {m.name: m for m in self._tar.getmembers() if m.isfile()}
        meta = json.loads(self.read("package.json"))
        self.name, self.version = meta["name"], meta["version"]
        self.license = meta.get("license", "?")

    def read(self, rel):
        if self._tar is None:
            with open(os.path.join(self.root, rel), "rb") as f:
                return f.read()
        return self._tar.extractfile(self._members["package/" + rel]).read()

    def list(self, folder, suffix):
        if self._tar is None:
            names = os.listdir(os.path.join(self.root, folder))
        else:
            pre = "package/" + folder + "/"
            names = [n[len(pre):] for n in self._members if n.startswith(pre) and "/" not in n[len(pre):]]
        return sorted(n[: -len(suffix)] for n in names if n.endswith(suffix))

    def data_uri(self, rel):
        """Decode the base64 data: URI in an ES module -> (mime, bytes)."""
        text = self.read(rel).decode("utf-8")
        m = re.search(r"data:([^;,]+);base64,([A-Za-z0-9+/=]+)", text)
        if not m:
            raise ValueError(f"{rel}: no base64 data URI found")
        return m.group(1), base64.b64decode(m.group(2))


# ---------------------------------------------------------------- EXR

def read_exr(path):
    """-> (header dict, {channel: 2-D array}) with channels split."""
    f = OpenEXR.File(path, separate_channels=True)
    return f.header(), {k: np.asarray(v.pixels) for k, v in f.channels().items()}


def decode_exr_bytes(data):
    with tempfile.NamedTemporaryFile(suffix=".exr", delete=False) as t:
        t.write(data)
        tmp = t.name
    try:
        return read_exr(tmp)
    finally:
        os.unlink(tmp)


def bits(a):
    """Bit pattern view, so -0.0 / NaN payloads compare exactly."""
    return a.view(np.uint16 if a.dtype == np.float16 else np.uint32)


def hdri_stats(rgb):
    """rgb: (H, W, 3) float array as decoded."""
    h, w, _ = rgb.shape
    x = rgb.astype(np.float64)
    finite = np.isfinite(x)
    xf = np.where(finite, x, 0.0)
    lum = xf @ np.array([0.2126, 0.7152, 0.0722])
    # solid angle of row r: (2pi/W)(cos th0 - cos th1), th = pi * row / H (row 0 = +Y)
    th = np.pi * np.arange(h + 1) / h
    d_omega = (2 * np.pi / w) * (np.cos(th[:-1]) - np.cos(th[1:]))
    e = np.maximum(lum, 0.0) * d_omega[:, None]
    order = np.sort(e.ravel())[::-1]
    top = order[: max(1, int(0.001 * order.size))].sum() / max(order.sum(), 1e-30)
    r, c = np.unravel_index(np.argmax(lum), lum.shape)
    theta = math.pi * (r + 0.5) / h
    phi = 2 * math.pi * ((c + 0.5) / w - 0.5)  # u = 0.5 + atan2(d.x, -d.z)/(2 pi)
    direction = (math.sin(theta) * math.sin(phi), math.cos(theta), -math.sin(theta) * math.cos(phi))
    return {
        "width": w,
        "height": h,
        "min": float(xf.min()),
        "max": float(xf.max()),
        "neg_values": int((x < 0).sum()),
        "neg_texels": int((x < 0).any(axis=2).sum()),
        "nonfinite": int((~finite).sum()),
        "over_half": int((np.abs(xf) > HALF_MAX).sum()),
        "peak_lum": float(lum[r, c]),
        "peak_rowcol": (int(r), int(c)),
        "peak_elev_deg": 90.0 - math.degrees(theta),
        "peak_dir": direction,
        "top01_energy": float(top),
        # unoccluded irradiance (of luminance) on an up-facing surface:
        # E_up = sum over the rows of the upper half of L * int cos(th) dOmega,
        # int over row r = (2pi/W) (sin^2 th1 - sin^2 th0) / 2 (H is even here)
        "E_up": float((lum[: h // 2] * ((np.pi / w) * (np.sin(th[1:]) ** 2 - np.sin(th[:-1]) ** 2))[: h // 2, None]).sum()),
        # a sun or small bright lights: >30% of the energy in 0.1% of the texels
        "peaked": bool(top > 0.30),
        # bright texels (max channel > 50) whose smallest channel is < 2% of the
        # largest: colour destroyed by the lossy DWA source (a "blue sun")
        "one_channel": int(((xf.max(axis=2) > 50) & (xf.min(axis=2) < 0.02 * xf.max(axis=2))).sum()),
        "peak_rgb": [float(v) for v in xf[np.unravel_index(np.argmax(xf.max(axis=2)), lum.shape)]],
    }


def convert_hdri(pkg, name, out_dir, write):
    rel = f"hdri/{name}.exr.js"
    mime, data = pkg.data_uri(rel)
    header, ch = decode_exr_bytes(data)
    missing = [c for c in "RGB" if c not in ch]
    if missing:
        raise ValueError(f"{rel}: channels {sorted(ch)} lack {missing}")
    if str(header.get("type")).split(".")[-1].lower() not in ("scanlineimage", "0"):
        print(f"  note: {name} source storage {header.get('type')}")
    r, g, b = ch["R"], ch["G"], ch["B"]
    src_dtype = r.dtype
    rgb = np.stack([r, g, b], axis=2)
    st = hdri_stats(rgb)
    st.update(name=name, source=f"{pkg.name} v{pkg.version} : package/{rel}", mime=mime,
              src_compression=str(header.get("compression")).split(".")[-1],
              src_type=str(src_dtype), source_bytes=len(data))
    # keep HALF if the source is HALF (exact); otherwise FLOAT (exact)
    out_dtype = np.float16 if src_dtype == np.float16 else np.float32
    st["out_type"] = "HALF" if out_dtype == np.float16 else "FLOAT"
    if not write:
        return st
    os.makedirs(os.path.join(out_dir, "env"), exist_ok=True)
    path = os.path.join(out_dir, "env", f"{name}.exr")
    out = {c: np.ascontiguousarray(ch[c].astype(out_dtype)) for c in "RGB"}
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    # (OpenEXR.File replaces the dict's values by Channel objects: pass a copy)
    OpenEXR.File(hdr, dict(out)).write(path)
    # verify: read back and compare bit for bit
    h2, ch2 = read_exr(path)
    assert sorted(ch2) == ["B", "G", "R"], sorted(ch2)
    assert str(h2["compression"]).endswith("ZIP_COMPRESSION"), h2["compression"]
    for c in "RGB":
        a, o = ch2[c], out[c]
        assert a.dtype == o.dtype and a.shape == o.shape, (c, a.dtype, a.shape)
        assert np.array_equal(bits(a), bits(o)), f"{path}: channel {c} differs after re-read"
        assert np.array_equal(bits(a.astype(src_dtype)), bits(ch[c])), f"{path}: {c} differs from source"
    st["path"] = path
    st["bytes"] = os.path.getsize(path)
    return st


# ---------------------------------------------------------------- GLB

def parse_glb(data):
    """-> (json dict, bin bytes or None); strict about the container layout."""
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC or version != 2:
        raise ValueError("not a glTF 2.0 binary")
    if length != len(data):
        raise ValueError(f"header length {length} != file length {len(data)}")
    off, js, bin_ = 12, None, None
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        if clen % 4:
            raise ValueError(f"chunk at {off} length {clen} not 4-aligned")
        body = data[off + 8: off + 8 + clen]
        if len(body) != clen:
            raise ValueError("truncated chunk")
        if ctype == CHUNK_JSON and js is None:
            js = json.loads(body.decode("utf-8"))
        elif ctype == CHUNK_BIN and bin_ is None and js is not None:
            bin_ = body
        off += 8 + clen
    if js is None:
        raise ValueError("no JSON chunk")
    return js, bin_


def decode_draco_glb(data, label):
    js, bin_ = parse_glb(data)
    meshes = js.get("meshes", [])
    if len(meshes) != 1 or len(meshes[0]["primitives"]) != 1:
        raise ValueError(f"{label}: expected one mesh with one primitive")
    prim = meshes[0]["primitives"][0]
    if prim.get("mode", TRIANGLES) != TRIANGLES:
        raise ValueError(f"{label}: primitive mode {prim.get('mode')} is not TRIANGLES")
    ext = prim.get("extensions", {}).get("KHR_draco_mesh_compression")
    if ext is None:
        raise ValueError(f"{label}: primitive is not Draco-compressed")
    bv = js["bufferViews"][ext["bufferView"]]
    start = bv.get("byteOffset", 0)
    mesh = DracoPy.decode(bytes(bin_[start: start + bv["byteLength"]]))
    by_id = {a["unique_id"]: np.asarray(a["data"]) for a in mesh.attributes}
    attrs = {}
    for sem, uid in ext["attributes"].items():
        arr = by_id[uid]
        acc = js["accessors"][prim["attributes"][sem]]
        if arr.shape[0] != acc["count"]:
            raise ValueError(f"{label}: {sem} count {arr.shape[0]} != accessor count {acc['count']}")
        attrs[sem] = arr
    faces = np.asarray(mesh.faces, dtype=np.uint32).reshape(-1, 3)
    idx_acc = js["accessors"][prim["indices"]]
    if faces.size != idx_acc["count"]:
        raise ValueError(f"{label}: {faces.size} indices != accessor count {idx_acc['count']}")
    node = next((n for n in js.get("nodes", []) if n.get("mesh") == 0), {})
    mat = js["materials"][prim["material"]] if "material" in prim else {}
    return {"json": js, "attrs": attrs, "faces": faces, "node": node, "material": mat}


def pad4(b, fill):
    return b + fill * ((4 - len(b) % 4) % 4)


def build_glb(name, positions, normals, faces, node_src, mat_src, generator):
    positions = np.ascontiguousarray(positions, dtype="<f4")
    blobs, views, accessors = [], [], []
    offset = 0

    def add(arr, target, acc):
        nonlocal offset
        raw = arr.tobytes()
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(raw), "target": target})
        acc["bufferView"] = len(views) - 1
        accessors.append(acc)
        blobs.append(pad4(raw, b"\0"))
        offset += len(blobs[-1])
        return len(accessors) - 1

    attributes = {}
    attributes["POSITION"] = add(positions, ARRAY_BUFFER, {
        "componentType": FLOAT, "count": int(positions.shape[0]), "type": "VEC3",
        "min": [float(v) for v in positions.min(axis=0)],
        "max": [float(v) for v in positions.max(axis=0)]})
    if normals is not None:
        normals = np.ascontiguousarray(normals, dtype="<f4")
        attributes["NORMAL"] = add(normals, ARRAY_BUFFER, {
            "componentType": FLOAT, "count": int(normals.shape[0]), "type": "VEC3"})
    idx = np.ascontiguousarray(faces.reshape(-1), dtype="<u4")
    indices = add(idx, ELEMENT_ARRAY_BUFFER, {
        "componentType": UNSIGNED_INT, "count": int(idx.size), "type": "SCALAR",
        "min": [int(idx.min())], "max": [int(idx.max())]})

    pbr_src = mat_src.get("pbrMetallicRoughness", {})
    pbr = {"baseColorFactor": [float(v) for v in pbr_src.get("baseColorFactor", DEFAULT_BASE_COLOR)]}
    for k in ("metallicFactor", "roughnessFactor"):
        if k in pbr_src:
            pbr[k] = float(pbr_src[k])
    material = {"name": mat_src.get("name", name), "pbrMetallicRoughness": pbr}
    if mat_src.get("doubleSided"):
        material["doubleSided"] = True

    node = {"name": node_src.get("name", name), "mesh": 0}
    for k in ("matrix", "translation", "rotation", "scale"):
        if k in node_src:
            node[k] = node_src[k]

    bin_chunk = b"".join(blobs)
    gltf = {
        "asset": {"version": "2.0", "generator": generator},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [node],
        "meshes": [{"name": name, "primitives": [{
            "attributes": attributes, "indices": indices, "material": 0, "mode": TRIANGLES}]}],
        "materials": [material],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(bin_chunk)}],
    }
    json_chunk = pad4(json.dumps(gltf, separators=(",", ":")).encode("utf-8"), b" ")
    total = 12 + 8 + len(json_chunk) + 8 + len(bin_chunk)
    return (struct.pack("<III", GLB_MAGIC, 2, total)
            + struct.pack("<II", len(json_chunk), CHUNK_JSON) + json_chunk
            + struct.pack("<II", len(bin_chunk), CHUNK_BIN) + bin_chunk)


COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
COMP_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
COMP_DTYPE = {5123: "<u2", 5125: "<u4", 5126: "<f4"}


def validate_glb(path, positions, normals, faces):
    data = open(path, "rb").read()
    js, bin_ = parse_glb(data)
    assert js["asset"]["version"] == "2.0"
    assert "extensionsUsed" not in js and "extensionsRequired" not in js
    assert bin_ is not None and js["buffers"][0]["byteLength"] == len(bin_), "buffer byteLength"
    assert len(js["meshes"]) == 1 and len(js["nodes"]) == 1 and len(js["materials"]) == 1
    prim = js["meshes"][0]["primitives"][0]
    assert "extensions" not in prim and prim["mode"] == TRIANGLES

    def get(i):
        acc = js["accessors"][i]
        bv = js["bufferViews"][acc["bufferView"]]
        assert bv.get("byteOffset", 0) % 4 == 0
        n = acc["count"] * COMPONENTS[acc["type"]]
        need = acc.get("byteOffset", 0) + n * COMP_BYTES[acc["componentType"]]
        assert need <= bv["byteLength"], f"accessor {i} needs {need} > view {bv['byteLength']}"
        assert bv.get("byteOffset", 0) + bv["byteLength"] <= len(bin_)
        a = np.frombuffer(bin_, COMP_DTYPE[acc["componentType"]], n,
                          bv.get("byteOffset", 0) + acc.get("byteOffset", 0))
        return acc, a.reshape(acc["count"], COMPONENTS[acc["type"]])

    pacc, p = get(prim["attributes"]["POSITION"])
    assert pacc["componentType"] == FLOAT and pacc["type"] == "VEC3"
    assert pacc["min"] == [float(v) for v in p.min(0)] and pacc["max"] == [float(v) for v in p.max(0)]
    assert np.array_equal(p, positions)
    if normals is not None:
        nacc, nrm = get(prim["attributes"]["NORMAL"])
        assert nacc["count"] == pacc["count"] and np.array_equal(nrm, normals)
        ln = np.linalg.norm(nrm.astype(np.float64), axis=1)
        assert np.all(np.abs(ln - 1) < 1e-3), f"normals not unit: {ln.min()}..{ln.max()}"
    iacc, idx = get(prim["indices"])
    assert iacc["count"] % 3 == 0 and int(idx.max()) < pacc["count"]
    assert np.array_equal(idx.reshape(-1, 3), faces)
    try:
        import pygltflib  # optional independent parser
        g = pygltflib.GLTF2().load_binary(path)
        assert len(g.accessors) == len(js["accessors"]) and len(g.binary_blob()) == len(bin_)
        checked = "own parser + pygltflib"
    except ImportError:
        checked = "own parser"
    return checked


def convert_model(pkg, src, stem, out_dir, write):
    rel = f"models/{src}.glb.js"
    _, data = pkg.data_uri(rel)
    d = decode_draco_glb(data, rel)
    pos = np.ascontiguousarray(d["attrs"]["POSITION"], dtype=np.float32)
    nrm = d["attrs"].get("NORMAL")
    nrm = None if nrm is None else np.ascontiguousarray(nrm, dtype=np.float32)
    faces = d["faces"]
    if int(faces.max()) >= pos.shape[0]:
        raise ValueError(f"{rel}: index out of range")
    p64 = pos.astype(np.float64)
    area = np.linalg.norm(np.cross(p64[faces[:, 1]] - p64[faces[:, 0]],
                                   p64[faces[:, 2]] - p64[faces[:, 0]]), axis=1)
    st = {"name": stem, "source": f"{pkg.name} v{pkg.version} : package/{rel}",
          "vertices": int(pos.shape[0]), "triangles": int(faces.shape[0]),
          "has_normals": nrm is not None, "degenerate": int((area == 0).sum()),
          "min": pos.min(0).tolist(), "max": pos.max(0).tolist(),
          "source_generator": d["json"].get("asset", {}).get("generator", "?"),
          "node_transform": {k: d["node"][k] for k in ("matrix", "translation", "rotation", "scale") if k in d["node"]},
          "material_src": d["material"]}
    if not write:
        return st
    os.makedirs(os.path.join(out_dir, "models"), exist_ok=True)
    path = os.path.join(out_dir, "models", f"{stem}.glb")
    glb = build_glb(stem, pos, nrm, faces, d["node"], d["material"],
                    f"dirocc tools/convert_assets.py from {pkg.name} v{pkg.version}")
    with open(path, "wb") as f:
        f.write(glb)
    st["checked"] = validate_glb(path, pos, nrm, faces)
    st["path"], st["bytes"] = path, os.path.getsize(path)
    return st


# ---------------------------------------------------------------- main

def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("package", help="unpacked npm package dir, or the .tgz from `npm pack @pmndrs/assets`")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(here), "assets"))
    ap.add_argument("--hdri", default=",".join(DEFAULT_HDRIS), help="comma-separated HDRIs to write")
    ap.add_argument("--all-hdri", action="store_true", help="write every HDRI in the package")
    ap.add_argument("--stats-only", action="store_true", help="write nothing")
    args = ap.parse_args()

    pkg = Package(args.package)
    print(f"# {pkg.name} v{pkg.version} (license {pkg.license})")
    names = pkg.list("hdri", ".exr.js")
    wanted = set(names) if args.all_hdri else set(filter(None, args.hdri.split(",")))
    unknown = wanted - set(names)
    if unknown:
        sys.exit(f"unknown HDRI(s) {sorted(unknown)}; the package has {names}")

    print("\n# HDRIs (all in the package; * = written)")
    print(f"{'name':11s} {'res':8s} {'type':5s} {'min':>10s} {'max':>9s} {'neg vals':>8s} "
          f"{'neg texels':>10s} {'nonfin':>6s} {'1-ch':>4s} {'peak elev':>9s} {'top0.1%E':>8s} {'E_up':>7s} {'peaked':6s} {'bytes':>7s}")
    total = 0
    for n in names:
        w = (n in wanted) and not args.stats_only
        s = convert_hdri(pkg, n, args.out, w)
        if s["over_half"]:
            print(f"  note: {n} has {s['over_half']} values beyond half range")
        total += s.get("bytes", 0)
        print(f"{n + ('*' if w else ''):11s} {s['width']}x{s['height']:<4d} {s['out_type']:5s} "
              f"{s['min']:10.4g} {s['max']:9.5g} {s['neg_values']:8d} {s['neg_texels']:10d} "
              f"{s['nonfinite']:6d} {s['one_channel']:4d} {s['peak_elev_deg']:8.1f}° {s['top01_energy']:8.3f} "
              f"{s['E_up']:7.3g} {'yes' if s['peaked'] else '-':6s} {s.get('bytes', 0):7d}")
        if s["one_channel"]:
            print(f"  warning: {n}: {s['one_channel']} bright texels with one-channel colour; "
                  f"brightest texel RGB = ({', '.join(f'{v:.4g}' for v in s['peak_rgb'])})")

    print("\n# models")
    for src, stem in MODELS.items():
        s = convert_model(pkg, src, stem, args.out, not args.stats_only)
        total += s.get("bytes", 0)
        fmt = lambda v: "(" + ", ".join(f"{x:.6f}" for x in v) + ")"
        print(f"{stem:8s} from {src}: {s['vertices']} vertices, {s['triangles']} triangles, "
              f"normals={'yes' if s['has_normals'] else 'no'}, degenerate={s['degenerate']}, "
              f"bounds min {fmt(s['min'])} max {fmt(s['max'])}, node transform {s['node_transform'] or 'none'}"
              + (f", {s['bytes']} bytes, checked by {s['checked']}" if 'bytes' in s else ""))
    if not args.stats_only:
        print(f"\nwrote {total} bytes under {args.out}; all outputs re-read and verified")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Cross-check `dirocc reference` against Mitsuba 3.

What it checks
--------------
`dirocc reference` writes, per pixel, E/pi at the surface point and camera-facing
shading normal the G-buffer sees at the pixel centre: the radiance of a white
two-sided Lambertian surface under direct lighting from a lat-long environment
with exact visibility against the scene's triangles. Mitsuba 3 (`scalar_rgb`)
renders the same quantity with the `direct` integrator, a `twosided(diffuse,
reflectance 1)` material on every triangle, a `perspective` sensor and the
same environment as an `envmap` emitter. This script

* reads the .glb itself (JSON + BIN chunks, node TRS/matrix hierarchy,
  POSITION / NORMAL / indices, missing or unusable normals replaced by
  area-weighted smooth ones as dirocc does) and hands Mitsuba world-space PLYs;
* loads the EXR environment, clamps negative / non-finite texels to 0 like the
  dirocc loader, and resamples it into Mitsuba's envmap convention (below);
* runs `dirocc reference` (unless --ref is given), renders Mitsuba twice with
  different seeds (their average is the comparison image, their difference its
  noise), and prints over an eroded geometry mask: pixel counts, means,
  relative difference of the means, rRMSE = sqrt(mean((a-b)^2))/mean(b), the
  rRMSE expected from Monte Carlo noise alone (dirocc's stderr image plus
  Mitsuba's own noise; per-pixel z = (a-b)/sigma uses Mitsuba's variance
  averaged over 5x5 pixels), the worst pixels, a breakdown by normal
  direction and PASS/FAIL;
* writes out/mitsuba_check_<scene>_<env>.png (dirocc | Mitsuba | relative
  difference | difference / sigma), the Mitsuba EXR and a JSON summary.

Environment-map conventions (found in Mitsuba's envmap.cpp, confirmed by
`--self-test`): dirocc maps a unit direction d to u = 0.5 + atan2(d.x, -d.z)/2pi,
v = acos(d.y)/pi and looks texels up nearest (piecewise constant, row i spans
theta in [i, i+1]*pi/H). Mitsuba's envmap uses u = atan2(d.x, -d.z)/2pi (so its
image centre looks along +Z: dirocc's map is Mitsuba's rotated 180 deg about
+Y; with the same image, to_world = rotate(+Y, 180 deg) or rolling the image by
W/2 columns fixes the azimuth), column c sits at u = (c+0.5)/W but row r sits at
theta = r*pi/(H-1) (rows run pole to pole), and it interpolates bilinearly
(there is no nearest filter). So a plain roll is still off by up to half a texel
in elevation. This script therefore builds Mitsuba's map by sampling dirocc's
piecewise-constant map at Mitsuba's own sample directions, k times finer
(--env-upsample, default 4: a (k*H+1) x (k*W) map); a sample that falls on a row
boundary gets the mean of the two rows, which keeps the integral. What is left
of the bilinear blur is printed (irradiance of unoccluded normals, Mitsuba's
reconstruction vs dirocc's texels).

Pixel sampling: dirocc evaluates the surface at the pixel centre; Mitsuba
averages jittered samples over the pixel (box filter). Interiors agree to second
order; silhouettes, depth discontinuities and hard shadow edges do not, so the
comparison uses pixels whose 3x3 neighbourhood is geometry in both images, and
the PASS test additionally drops: depth discontinuities (second difference of
1/depth, from Mitsuba's depth AOV, > --depth-edge of 1/depth); "footprint"
pixels whose pixel-centre hit (traced with Mitsuba's intersector, i.e. what the
G-buffer sees) lies > --centre-depth (relative) from Mitsuba's mean depth (thin
features, slivers); a Mitsuba luminance range > --shade-edge of the maximum in
the 3x3 neighbourhood (shadow edges); and pixels at or next to an "inverted"
normal (after the contract's flip toward the camera the interpolated normal
points into the surface, n_shading . n_geometric < 0: silhouettes of
smooth-shaded facets; there the contract itself gives ~0). Counts are printed,
and the centre-hit mask is compared with dirocc's alpha (camera check).
`--mitsuba-supersample 3` renders Mitsuba at 3x the resolution and keeps the
centre sub-pixel (footprint 1/3 pixel, 9x the cost).

PASS criteria (luminance, over the edge-free mask): |mean_dirocc/mean_mitsuba -
1| <= --tol-mean (1 %), the alpha masks agree (IoU >= 0.98), and the rRMSE in
excess of the expected noise, sqrt(max(0, rRMSE^2 - noise^2)), <= --tol-excess
(2 % of the mean).

How to run
----------
    pip install mitsuba numpy openexr
    python3 tools/mitsuba_check.py --scene assets/models/bunny.glb \\
        --env assets/env/sky.exr --width 320 --height 180 \\
        --eye=0,0.05,2.9 --target=0,0.02,0 --fov-y 45 --spp 64 \\
        --dirocc target/release/dirocc            # or --ref out/ref.exr
    python3 tools/mitsuba_check.py --self-test    # Mitsuba half only
    python3 tools/mitsuba_check.py --scene ... --env ... --mitsuba-only

Mitsuba defaults to 2 renders x (4 x --spp) samples per pixel, so its noise is
about half of dirocc's; on 2 cores 2 x 256 spp at 320x180 takes 1-2.5 min.
`--mitsuba-cache DIR` keeps the two renders (keyed by the scene and env bytes
and every setting) so a re-run against a new dirocc build costs seconds.

Without --eye/--target the camera is the scene's first glTF perspective camera
node if it has one, else it looks at the bounds' centre from +Z.
--self-test renders, with Mitsuba alone: a white furnace (constant env 1 on an
open two-sided quad -> 1 from both sides), a synthetic env with one bright
texel block (camera rays looking at the block, and quads facing +-X, +-Y, +-Z
and the block: their value vs dirocc's quadrature E/pi; the same with the raw
image plus to_world = rotate(Y, 180), and with the raw image and no transform,
which must fail), and the axis normals under each real --env map.

Pip packages: mitsuba (3.x, variant scalar_rgb), numpy, openexr (module
OpenEXR >= 3.2).
"""

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import time
import zlib

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])


# ----------------------------------------------------------------------------
# EXR and PNG I/O


def read_exr(path):
    """(H, W, C) float32 with channels R, G, B[, A] (A = 1 when absent)."""
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        ch = f.channels()
        if "RGBA" in ch:
            return np.asarray(ch["RGBA"].pixels, np.float32)
        if "RGB" in ch:
            rgb = np.asarray(ch["RGB"].pixels, np.float32)
            return np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,), np.float32)], axis=2)
        names = {k.split(".")[-1]: k for k in ch}
        planes = [np.asarray(ch[names[c]].pixels, np.float32) for c in "RGB"]
        a = np.asarray(ch[names["A"]].pixels, np.float32) if "A" in names else np.ones_like(planes[0])
        return np.stack(planes + [a], axis=2)


def write_exr(path, rgba):
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": np.ascontiguousarray(rgba, np.float32)}) as f:
        f.write(str(path))


def write_png(path, rgb8):
    """Minimal RGB8 PNG writer (no extra dependency)."""
    h, w, _ = rgb8.shape
    raw = b"".join(b"\x00" + rgb8[y].tobytes() for y in range(h))

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


# ----------------------------------------------------------------------------
# Environment maps


def load_env(path):
    """RGB (H, W, 3) float64 clamped like dirocc's loader (bad channel -> 0)."""
    rgb = read_exr(path)[..., :3].astype(np.float64)
    bad_neg = np.isfinite(rgb) & (rgb < 0)
    bad_nf = ~np.isfinite(rgb)
    clean = np.where(np.isfinite(rgb) & (rgb > 0), rgb, 0.0)
    return clean, int(bad_neg.any(axis=2).sum()), int(bad_nf.any(axis=2).sum())


def dirocc_uv_to_dir(u, v):
    theta, phi = v * math.pi, (u - 0.5) * 2 * math.pi
    st = np.sin(theta)
    return np.stack([st * np.sin(phi), np.cos(theta), -st * np.cos(phi)], axis=-1)


def dirocc_lookup(env, d):
    """dirocc's nearest lookup: u = 0.5 + atan2(x, -z)/2pi, v = acos(y)/pi."""
    h, w, _ = env.shape
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi)
    v = np.arccos(np.clip(d[..., 1], -1, 1)) / math.pi
    x = np.clip(np.floor(u * w).astype(np.int64) % w, 0, w - 1)
    y = np.clip(np.floor(v * h).astype(np.int64), 0, h - 1)
    return env[y, x]


def mitsuba_env_array(env, k):
    """Mitsuba envmap data equal (up to bilinear blur ~1/k texel) to dirocc's
    piecewise-constant map. Mitsuba sample (r, c) of a (k*H+1) x (k*W) map has
    u_m = (c + 0.5)/(k*W), theta = r*pi/(k*H) and direction
    (sin(2pi u_m) sin t, cos t, -cos(2pi u_m) sin t), i.e. dirocc u = u_m + 0.5."""
    h, w, _ = env.shape
    wm, hm = k * w, k * h + 1
    u_m = (np.arange(wm) + 0.5) / wm
    u_d = (u_m + 0.5) % 1.0
    cols = np.floor(u_d * w).astype(np.int64) % w  # never on a column boundary
    out = np.empty((hm, wm, 3), np.float64)
    for r in range(hm):
        if r % k == 0:  # on the boundary between dirocc rows r/k-1 and r/k
            i1 = min(r // k, h - 1)
            i0 = max(r // k - 1, 0)
            row = 0.5 * (env[i0] + env[i1])
        else:
            row = env[r // k]
        out[r] = row[cols]
    return out.astype(np.float32)


def mitsuba_env_eval(data, d):
    """numpy copy of Mitsuba's EnvironmentMapEmitter::eval_spectrum (rgb)."""
    hm, wm, _ = data.shape
    padded = np.concatenate([data, data[:, :1]], axis=1).astype(np.float64)
    rx, ry = wm + 1, hm
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi)
    v = np.arccos(np.clip(d[..., 1], -1, 1)) / math.pi
    u = u - 0.5 / (rx - 1)
    u = u - np.floor(u)
    v = v - np.floor(v)
    u, v = u * (rx - 1), v * (ry - 1)
    px = np.minimum(np.floor(u).astype(np.int64), rx - 2)
    py = np.minimum(np.floor(v).astype(np.int64), ry - 2)
    wx, wy = (u - px)[..., None], (v - py)[..., None]
    v0 = (1 - wx) * padded[py, px] + wx * padded[py, px + 1]
    v1 = (1 - wx) * padded[py + 1, px] + wx * padded[py + 1, px + 1]
    return (1 - wy) * v0 + wy * v1


def quadrature_grid(h, w, sub):
    """Directions and solid angles of a sub x sub split of every texel of an
    h x w lat-long map (dirocc texel layout)."""
    hh, ww = h * sub, w * sub
    theta0 = np.arange(hh) * math.pi / hh
    theta1 = (np.arange(hh) + 1) * math.pi / hh
    domega_row = (2 * math.pi / ww) * (np.cos(theta0) - np.cos(theta1))
    u = (np.arange(ww) + 0.5) / ww
    v = (np.arange(hh) + 0.5) / hh
    uu, vv = np.meshgrid(u, v)
    dirs = dirocc_uv_to_dir(uu, vv)
    domega = np.broadcast_to(domega_row[:, None], (hh, ww))
    return dirs, domega


def irradiance_over_pi(radiance, dirs, domega, normals):
    """sum L max(0, n.l) domega / pi for each normal (RGB)."""
    out = []
    for n in normals:
        n = np.asarray(n, np.float64)
        n = n / np.linalg.norm(n)
        c = np.maximum(dirs @ n, 0.0) * domega
        out.append(np.einsum("ij,ijc->c", c, radiance) / math.pi)
    return np.array(out)


AXES = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0), "+Z": (0, 0, 1), "-Z": (0, 0, -1)}


def env_blur_report(env, data, sub=4):
    """Relative luminance difference of unoccluded E/pi for the axis normals
    (and a few others) between dirocc's texels and Mitsuba's reconstruction."""
    h, w, _ = env.shape
    dirs, dom = quadrature_grid(h, w, sub)
    rad_d = dirocc_lookup(env, dirs)  # exact at sub-texel centres
    rad_m = mitsuba_env_eval(data, dirs)
    normals = list(AXES.values()) + [(1, 1, 1), (-1, 0.5, 0.3), (0.3, -1, 0.8)]
    e_d = irradiance_over_pi(rad_d, dirs, dom, normals) @ LUMA
    e_m = irradiance_over_pi(rad_m, dirs, dom, normals) @ LUMA
    # what a plain roll by W/2 (= raw image with to_world rotate(Y, 180)) gives
    rad_r = mitsuba_env_eval(np.roll(env, w // 2, axis=1), dirs)
    e_r = irradiance_over_pi(rad_r, dirs, dom, normals) @ LUMA
    return e_d, e_m, e_r, normals


# ----------------------------------------------------------------------------
# glTF binary reader

COMP = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_glb(path):
    """Returns a list of (name, positions (N,3), normals (N,3), faces (F,3))
    in world space, one per triangle primitive instance."""
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF" or version != 2:
        raise ValueError(f"{path}: not a glTF 2.0 binary")
    off, js, bin_chunk = 12, None, None
    while off + 8 <= min(length, len(data)):
        clen, ctype = struct.unpack_from("<II", data, off)
        body = data[off + 8 : off + 8 + clen]
        if ctype == 0x4E4F534A:
            js = json.loads(body.decode("utf-8"))
        elif ctype == 0x004E4942 and bin_chunk is None:
            bin_chunk = body
        off += 8 + clen
    if js is None:
        raise ValueError(f"{path}: no JSON chunk")
    base = os.path.dirname(os.path.abspath(path))
    buffers = []
    for b in js.get("buffers", []):
        uri = b.get("uri")
        if uri is None:
            buffers.append(bin_chunk)
        elif uri.startswith("data:"):
            import base64

            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            from urllib.parse import unquote

            with open(os.path.join(base, unquote(uri)), "rb") as fb:
                buffers.append(fb.read())

    def accessor(i):
        a = js["accessors"][i]
        if "sparse" in a:
            raise NotImplementedError("sparse accessors")
        dt, nc, count = np.dtype(COMP[a["componentType"]]), NCOMP[a["type"]], a["count"]
        if "bufferView" not in a:
            return np.zeros((count, nc), dt)
        bv = js["bufferViews"][a["bufferView"]]
        buf = buffers[bv["buffer"]]
        start = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        elem = dt.itemsize * nc
        stride = bv.get("byteStride", elem) or elem
        raw = np.frombuffer(buf, np.uint8, count=(count - 1) * stride + elem if count else 0, offset=start)
        if stride == elem:
            return raw.view(dt).reshape(count, nc).copy()
        rows = np.lib.stride_tricks.as_strided(raw, (count, elem), (stride, 1))
        return rows.copy().view(dt).reshape(count, nc)

    local_matrix = _node_matrix

    cache = {}

    def primitive(mi_, pi_):
        if (mi_, pi_) in cache:
            return cache[(mi_, pi_)]
        prim = js["meshes"][mi_]["primitives"][pi_]
        attrs = prim["attributes"]
        pos = accessor(attrs["POSITION"]).astype(np.float64)
        if "indices" in prim:
            idx = accessor(prim["indices"]).reshape(-1).astype(np.int64)
        else:
            idx = np.arange(len(pos))
        faces = idx.reshape(-1, 3)
        smooth = smooth_normals(pos, faces)
        nrm = None
        if "NORMAL" in attrs:
            a = js["accessors"][attrs["NORMAL"]]
            if a["componentType"] == 5126 and a["type"] == "VEC3" and a["count"] == len(pos):
                nrm = accessor(attrs["NORMAL"]).astype(np.float64)
        if nrm is None:
            nrm = smooth
        else:
            ln = np.linalg.norm(nrm, axis=1)
            ok = (ln > 1e-6) & np.isfinite(ln)
            nrm = np.where(ok[:, None], nrm / np.where(ok, ln, 1)[:, None], smooth)
        cache[(mi_, pi_)] = (pos, nrm, faces)
        return cache[(mi_, pi_)]

    scenes = js.get("scenes", [])
    if not scenes:
        raise ValueError(f"{path}: no scene")
    scene = scenes[js.get("scene", 0)]
    out = []
    stack = [(n, np.eye(4)) for n in reversed(scene.get("nodes", []))]
    while stack:
        ni, parent = stack.pop()
        node = js["nodes"][ni]
        world = parent @ local_matrix(node)
        if "mesh" in node:
            for pi_, prim in enumerate(js["meshes"][node["mesh"]]["primitives"]):
                if prim.get("mode", 4) != 4:
                    continue
                pos, nrm, faces = primitive(node["mesh"], pi_)
                p = pos @ world[:3, :3].T + world[:3, 3]
                nm = np.linalg.inv(world[:3, :3]).T
                n = nrm @ nm.T
                n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
                out.append((f"{node.get('name', 'node%d' % ni)}#{pi_}", p, n, faces))
        for c in reversed(node.get("children", [])):
            stack.append((c, world))
    return out


def _node_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], np.float64).reshape(4, 4).T  # column-major
    t = np.array(node.get("translation", [0, 0, 0]), np.float64)
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    s = np.array(node.get("scale", [1, 1, 1]), np.float64)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def glb_camera(path):
    """(eye, target, yfov_deg) of the first perspective camera node, or None."""
    with open(path, "rb") as f:
        data = f.read()
    clen, _ = struct.unpack_from("<II", data, 12)
    js = json.loads(data[20 : 20 + clen].decode("utf-8"))
    cams = js.get("cameras", [])
    scenes = js.get("scenes", [])
    if not cams or not scenes:
        return None
    stack = [(n, np.eye(4)) for n in reversed(scenes[js.get("scene", 0)].get("nodes", []))]
    while stack:
        ni, parent = stack.pop()
        node = js["nodes"][ni]
        world = parent @ _node_matrix(node)
        if "camera" in node and cams[node["camera"]].get("type") == "perspective":
            eye = world[:3, 3]
            fwd = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
            fwd /= np.linalg.norm(fwd)
            return eye.tolist(), (eye + fwd).tolist(), math.degrees(cams[node["camera"]]["perspective"]["yfov"])
        for c in reversed(node.get("children", [])):
            stack.append((c, world))
    return None


def smooth_normals(pos, faces):
    """Area-weighted vertex normals (dirocc's smooth_normals); (0,1,0) fallback."""
    n = np.zeros_like(pos)
    fn = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    for j in range(3):
        np.add.at(n, faces[:, j], fn)
    ln = np.linalg.norm(n, axis=1)
    ok = ln > 1e-20
    n[ok] /= ln[ok, None]
    n[~ok] = (0, 1, 0)
    return n


def write_ply(path, pos, nrm, faces):
    v = np.empty(len(pos), dtype=[("p", "<f4", 3), ("n", "<f4", 3)])
    v["p"], v["n"] = pos, nrm
    f = np.empty(len(faces), dtype=[("c", "u1"), ("i", "<i4", 3)])
    f["c"], f["i"] = 3, faces
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(pos)}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    with open(path, "wb") as fh:
        fh.write(head.encode())
        fh.write(v.tobytes())
        fh.write(f.tobytes())


# ----------------------------------------------------------------------------
# Camera (dirocc's convention) and Mitsuba scenes


class Camera:
    def __init__(self, eye, target, up, fov_y, width, height):
        self.eye, self.target, self.up = (np.asarray(a, np.float64) for a in (eye, target, up))
        self.fov_y, self.w, self.h = fov_y, width, height
        f = self.target - self.eye
        self.dist = np.linalg.norm(f)
        self.f = f / self.dist
        r = np.cross(self.f, self.up)
        self.r = r / np.linalg.norm(r)
        self.u = np.cross(self.r, self.f)
        self.t = math.tan(math.radians(fov_y) / 2)
        self.aspect = width / height

    def pixel_dirs(self):
        xs = (2 * (np.arange(self.w) + 0.5) / self.w - 1) * self.t * self.aspect
        ys = (1 - 2 * (np.arange(self.h) + 0.5) / self.h) * self.t
        d = self.f + xs[None, :, None] * self.r + ys[:, None, None] * self.u
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def project(self, p):
        rel = p - self.eye
        z = rel @ self.f
        x = (rel @ self.r) / (z * self.t * self.aspect)
        y = (rel @ self.u) / (z * self.t)
        return (x + 1) / 2 * self.w, (1 - y) / 2 * self.h, z


def mi_init():
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    return mi


def sensor_dict(mi, cam, width, height, spp):
    return {
        "type": "perspective",
        "fov_axis": "y",
        "fov": float(cam.fov_y),
        "near_clip": float(cam.dist * 1e-3),
        "far_clip": float(cam.dist * 1e3),
        "to_world": mi.ScalarTransform4f().look_at(
            origin=cam.eye.tolist(), target=cam.target.tolist(), up=cam.up.tolist()
        ),
        "film": {
            "type": "hdrfilm",
            "width": int(width),
            "height": int(height),
            "pixel_format": "rgba",
            "component_format": "float32",
            "rfilter": {"type": "box"},
        },
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }


WHITE = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}}


def emitter_dict(mi, data, to_world=None):
    e = {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(data, np.float32))}
    if to_world is not None:
        e["to_world"] = to_world
    return e


def build_scene(mi, shapes, emitter, sensor, aov=False, hide_emitters=True):
    integ = {"type": "direct", "hide_emitters": hide_emitters}
    if aov:
        integ = {"type": "aov", "aovs": "dd:depth,nn:sh_normal", "integrator": integ}
    d = {"type": "scene", "integrator": integ, "sensor": sensor, "emitter": emitter}
    d.update(shapes)
    return mi.load_dict(d)


def render(mi, scene, spp, seed):
    t0 = time.time()
    img = np.array(mi.render(scene, spp=spp, seed=seed), np.float64)
    return img, time.time() - t0


def quad_shape(centre, normal, size):
    """A two-triangle square facing `normal`, as a Mitsuba rectangle."""
    import mitsuba as mi

    n = np.asarray(normal, np.float64)
    n /= np.linalg.norm(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    t = np.cross(n, a)
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = t * size, b * size, n, centre
    return {"type": "rectangle", "to_world": mi.ScalarTransform4f(m.tolist()), "bsdf": WHITE}


# ----------------------------------------------------------------------------
# Self-test: Mitsuba alone


def render_quad(mi, emitter, normal, spp, from_back=False, res=24):
    n = np.asarray(normal, np.float64)
    n /= np.linalg.norm(n)
    side = -1.0 if from_back else 1.0
    up = (0, 1, 0) if abs(n[1]) < 0.9 else (0, 0, 1)
    cam = Camera(side * 2 * n, (0, 0, 0), up, 20, res, res)
    scene = build_scene(mi, {"quad": quad_shape((0, 0, 0), n, 1.0)}, emitter, sensor_dict(mi, cam, res, res, spp))
    img, _ = render(mi, scene, spp, 0)
    assert img[..., 3].min() > 0.999, "quad does not fill the view"
    px = img[..., :3].reshape(-1, 3)
    return px.mean(axis=0), px.std(axis=0) / math.sqrt(len(px))


def self_test(args):
    mi = mi_init()
    ok = True
    print("== white furnace: constant env L = 1, open two-sided quad (expect E/pi = 1)")
    const = np.ones((64, 128, 3), np.float32)
    for nrm in [(0, 1, 0), (0.3, -0.5, 0.8)]:
        for back in (False, True):
            m, s = render_quad(mi, emitter_dict(mi, const), nrm, 64, from_back=back)
            good = abs(m.mean() - 1) < max(5 * s.mean(), 2e-3)
            ok &= good
            print(f"   normal {nrm} seen from {'back ' if back else 'front'}: {m.round(5)} +- {s.mean():.1e}  {'ok' if good else 'BAD'}")

    print("== orientation: synthetic 128x64 env (dirocc convention), one bright 6x6 texel block")
    h, w = 64, 128
    # background encodes its direction (so axis lookups are informative)
    tex_dirs = dirocc_uv_to_dir(*np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h))
    env = 0.05 * (1.2 + tex_dirs)
    bx, by = 80, 12  # columns 80..85, rows 12..17: u ~ 0.65, elevation ~ 53 deg
    env[by : by + 6, bx : bx + 6] = (200.0, 100.0, 50.0)
    block_dir = dirocc_uv_to_dir((bx + 3) / w, (by + 3) / h)
    print(f"   block centre direction (dirocc convention): {block_dir.round(3)}")
    k = args.env_upsample
    data = mitsuba_env_array(env, k)
    # (a) camera rays look straight at the block
    cam = Camera((0, 0, 0), block_dir, (0, 1, 0), 5, 16, 16)
    sc = build_scene(mi, {}, emitter_dict(mi, data), sensor_dict(mi, cam, 16, 16, 4), hide_emitters=False)
    img, _ = render(mi, sc, 4, 0)
    centre = img[8, 8, :3]
    good = np.allclose(centre, (200, 100, 50), rtol=0.02)
    ok &= good
    print(f"   camera looking along the block direction sees {centre.round(2)} (expect 200,100,50) {'ok' if good else 'BAD'}")
    for name, d in AXES.items():
        cam = Camera((0, 0, 0), d, (0, 1, 0) if abs(d[1]) < 0.5 else (0, 0, 1), 5, 4, 4)
        sc = build_scene(mi, {}, emitter_dict(mi, data), sensor_dict(mi, cam, 4, 4, 1), hide_emitters=False)
        img, _ = render(mi, sc, 1, 0)
        exp = dirocc_lookup(env, np.array(d, np.float64))
        good = np.allclose(img[2, 2, :3], exp, rtol=0.05, atol=1e-3)
        ok &= good
        print(f"   camera along {name} sees {img[2, 2, :3].round(3)}, dirocc texel {exp.round(3)} {'ok' if good else 'BAD'}")

    # (b) irradiance on open quads
    dirs, dom = quadrature_grid(h, w, 4)
    rad = dirocc_lookup(env, dirs)
    normals = dict(AXES)
    normals["block"] = tuple(block_dir)
    normals["-block"] = tuple(-block_dir)
    expected = irradiance_over_pi(rad, dirs, dom, list(normals.values()))
    rot = mi.ScalarTransform4f().rotate(axis=[0, 1, 0], angle=180.0)
    variants = [
        (f"resampled (k={k})", emitter_dict(mi, data), True),
        ("raw image, to_world=rotate(Y,180)", emitter_dict(mi, env.astype(np.float32), rot), True),
        ("raw image, no transform", emitter_dict(mi, env.astype(np.float32)), False),
    ]
    for label, em, should_match in variants:
        print(f"   open quads, {label}: Mitsuba / dirocc-quadrature E/pi (luminance)")
        worst = 0.0
        for (name, n), e in zip(normals.items(), expected):
            m, s = render_quad(mi, em, n, 256)
            r = (m @ LUMA) / (e @ LUMA)
            worst = max(worst, abs(r - 1))
            print(f"      {name:>6}: expected {e @ LUMA:9.4f}  mitsuba {m @ LUMA:9.4f} +- {s @ LUMA:.4f}  ratio {r:.4f}")
        matched = worst < 0.03
        good = matched == should_match
        ok &= good
        print(f"      worst |ratio-1| = {worst:.4f}: {'matches' if matched else 'does NOT match'} "
              f"({'as expected' if good else 'UNEXPECTED'})")

    for path in args.env_list:
        env, neg, nonf = load_env(path)
        data = mitsuba_env_array(env, k)
        e_d, e_m, e_r, nl = env_blur_report(env, data)
        print(f"== {path}: {env.shape[1]}x{env.shape[0]}, clamped {neg} negative / {nonf} non-finite texels")
        print("   Mitsuba's bilinear reconstruction vs dirocc texels, unoccluded E/pi (lum), "
              f"{len(nl)} normals: max |rel diff| {np.max(np.abs(e_m / e_d - 1)):.2e} (resampled, k={k}), "
              f"{np.max(np.abs(e_r / e_d - 1)):.2e} (plain roll by W/2)")
        dirs, dom = quadrature_grid(*env.shape[:2], 2)
        rad = dirocc_lookup(env, dirs)
        exp = irradiance_over_pi(rad, dirs, dom, list(AXES.values()))
        worst = 0
        line = []
        for (name, n), e in zip(AXES.items(), exp):
            m, s = render_quad(mi, emitter_dict(mi, data), n, 1024)
            r = (m @ LUMA) / (e @ LUMA)
            worst = max(worst, abs(r - 1) / max(0.003, 3 * (s @ LUMA) / (e @ LUMA)))
            line.append(f"{name} {e @ LUMA:.4f}/{m @ LUMA:.4f}(+-{s @ LUMA:.4f})")
        good = worst <= 1
        ok &= good
        print("   axis quads expected/mitsuba: " + ", ".join(line) + f"  {'ok' if good else 'BAD'}")
    print("SELF-TEST", "PASS" if ok else "FAIL")
    return 0 if ok else 1


# ----------------------------------------------------------------------------
# The cross-check


def erode(mask, r=1):
    out = mask.copy()
    h, w = mask.shape
    p = np.pad(mask, r, constant_values=False)
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out &= p[r + dy : r + dy + h, r + dx : r + dx + w]
    return out


def neighbourhood(a, fn, r=1):
    """fn-reduction (np.maximum / np.minimum) over the 3x3 neighbourhood (edge-padded)."""
    h, w = a.shape
    p = np.pad(a, r, mode="edge")
    out = a.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out = fn(out, p[r + dy : r + dy + h, r + dx : r + dx + w])
    return out


def local_mean(v, mask, r):
    """Mean of v over the mask within a (2r+1)^2 window (v where the window is empty)."""
    h, w = v.shape
    pv = np.pad(np.where(mask, v, 0.0), r)
    pm = np.pad(mask.astype(np.float64), r)
    num, den = np.zeros_like(v), np.zeros_like(v)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            num += pv[dy : dy + h, dx : dx + w]
            den += pm[dy : dy + h, dx : dx + w]
    return np.where(den > 0, num / np.maximum(den, 1), v)


def depth_discontinuity(depth):
    """Largest |second difference| of 1/depth over the x, y and diagonal
    directions, relative to 1/depth: ~0 on planes (1/depth is nearly affine
    in screen space), large next to depth jumps and on grazing silhouettes."""
    inv = 1.0 / np.maximum(depth, 1e-30)
    h, w = inv.shape
    p = np.pad(inv, 1, mode="edge")
    c = p[1 : h + 1, 1 : w + 1]
    out = np.zeros_like(inv)
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = p[1 - dy : h + 1 - dy, 1 - dx : w + 1 - dx]
        b = p[1 + dy : h + 1 + dy, 1 + dx : w + 1 + dx]
        out = np.maximum(out, np.abs(a + b - 2 * c) / c)
    return out


def tonemap(rgb, scale):
    x = np.clip(rgb / scale, 0, None)
    x = x / (1 + x)
    return (np.clip(x, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)


def diverging(t):
    """t in [-1, 1] -> blue / white / red."""
    t = np.clip(t, -1, 1)[..., None]
    white, red, blue = np.array([1.0, 1, 1]), np.array([0.85, 0.1, 0.1]), np.array([0.1, 0.25, 0.85])
    c = np.where(t > 0, white + t * (red - white), white + (-t) * (blue - white))
    return (c * 255 + 0.5).astype(np.uint8)


def stats_block(label, mask, a, b, var_a, var_b, vy_a, vy_b, vy_b_smooth):
    """Means, relative mean difference, rRMSE and noise-expected rRMSE.
    var_*: per-channel variances; vy_*: luminance variances (vy_b_smooth: a
    local average of Mitsuba's 1-dof estimate, for per-pixel z scores)."""
    n = int(mask.sum())
    res = {"pixels": n}
    if n == 0:
        return res
    ya, yb = a[mask] @ LUMA, b[mask] @ LUMA
    sa = np.sqrt(vy_a[mask])
    sb = np.sqrt(vy_b[mask])
    mean_a, mean_b = a[mask].mean(axis=0), b[mask].mean(axis=0)
    res.update(
        mean_dirocc=mean_a.tolist(),
        mean_mitsuba=mean_b.tolist(),
        mean_dirocc_lum=float(ya.mean()),
        mean_mitsuba_lum=float(yb.mean()),
        rel_mean_diff_lum=float(ya.mean() / yb.mean() - 1),
        rel_mean_diff_rgb=(mean_a / mean_b - 1).tolist(),
        mean_noise_lum=float(math.sqrt(np.mean(sa**2 + sb**2) / n) / yb.mean()),
        rrmse_lum=float(math.sqrt(np.mean((ya - yb) ** 2)) / yb.mean()),
        noise_dirocc_lum=float(math.sqrt(np.mean(sa**2)) / yb.mean()),
        noise_mitsuba_lum=float(math.sqrt(np.mean(sb**2)) / yb.mean()),
        rrmse_rgb=(np.sqrt(np.mean((a[mask] - b[mask]) ** 2, axis=0)) / mean_b).tolist(),
        noise_rgb=(np.sqrt(np.mean(var_a[mask] + var_b[mask], axis=0)) / mean_b).tolist(),
    )
    res["noise_lum"] = math.hypot(res["noise_dirocc_lum"], res["noise_mitsuba_lum"])
    res["excess_lum"] = math.sqrt(max(0.0, res["rrmse_lum"] ** 2 - res["noise_lum"] ** 2))
    res["chi2_per_pixel"] = float(np.mean((ya - yb) ** 2 / np.maximum(vy_a[mask] + vy_b_smooth[mask], 1e-30)))
    print(f"-- {label}: {n} pixels")
    print(f"   mean E/pi  dirocc  {fmt3(mean_a)}  lum {ya.mean():.5f}")
    print(f"   mean E/pi  mitsuba {fmt3(mean_b)}  lum {yb.mean():.5f}")
    print(f"   relative mean difference (dirocc/mitsuba - 1): lum {100 * res['rel_mean_diff_lum']:+.3f} %  "
          f"rgb {fmt3(100 * (mean_a / mean_b - 1), '%+.3f')} %  (noise of the mean {100 * res['mean_noise_lum']:.3f} %)")
    print(f"   rRMSE lum {100 * res['rrmse_lum']:.3f} %  expected from noise {100 * res['noise_lum']:.3f} % "
          f"(dirocc {100 * res['noise_dirocc_lum']:.3f} %, mitsuba {100 * res['noise_mitsuba_lum']:.3f} %)  "
          f"excess {100 * res['excess_lum']:.3f} %  mean(z^2) {res['chi2_per_pixel']:.3f}")
    print(f"   rRMSE rgb {fmt3(100 * np.array(res['rrmse_rgb']), '%.3f')} %  expected {fmt3(100 * np.array(res['noise_rgb']), '%.3f')} %")
    return res


def fmt3(v, f="%.5f"):
    return "(" + ", ".join(f % x for x in v) + ")"


def render_mitsuba(mi, args, meshes, data, cam, s, t_load):
    """Two Mitsuba renders (seeds differ) with RGBA + depth + shading-normal AOVs."""
    with tempfile.TemporaryDirectory() as tmp:
        shapes = {}
        for i, (name, p, n, f) in enumerate(meshes):
            fn = os.path.join(tmp, f"m{i}.ply")
            write_ply(fn, p, n, f)
            shapes[f"mesh{i}"] = {"type": "ply", "filename": fn, "bsdf": WHITE, "face_normals": False}
        scene = build_scene(
            mi, shapes, emitter_dict(mi, data), sensor_dict(mi, cam, args.width * s, args.height * s, args.mitsuba_spp), aov=True
        )
        print(f"load {time.time() - t_load:.1f} s; rendering Mitsuba 2 x {args.mitsuba_spp} spp at "
              f"{args.width * s}x{args.height * s} ...", flush=True)
        img1, t1 = render(mi, scene, args.mitsuba_spp, 0 + args.seed_offset)
        img2, t2 = render(mi, scene, args.mitsuba_spp, 1_000_003 + args.seed_offset)
        centre = centre_hits(mi, scene, cam)
    return img1, img2, t1, t2, centre


def centre_hits(mi, scene, cam):
    """What a G-buffer sees: the hit of each pixel-centre ray (Mitsuba's own
    intersector). Returns (H, W, 7): t (0 = miss), shading normal and
    geometric normal, both flipped to face the camera."""
    dirs = cam.pixel_dirs()
    out = np.zeros(dirs.shape[:2] + (7,))
    o = mi.Point3f(*cam.eye.tolist())
    for y in range(dirs.shape[0]):
        for x in range(dirs.shape[1]):
            dv = dirs[y, x]
            si = scene.ray_intersect(mi.Ray3f(o, mi.Vector3f(*dv.tolist())))
            if not si.is_valid():
                continue
            ns, ng = np.array(si.sh_frame.n), np.array(si.n)
            out[y, x, 0] = si.t
            out[y, x, 1:4] = -ns if ns @ dv > 0 else ns
            out[y, x, 4:7] = -ng if ng @ dv > 0 else ng
    return out


def run_check(args):
    mi = mi_init()
    t_load = time.time()
    meshes = read_glb(args.scene)
    allp = np.concatenate([m[1] for m in meshes])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    ntri = sum(len(m[3]) for m in meshes)
    print(f"scene {args.scene}: {len(meshes)} primitive instance(s), {ntri} triangles, bounds {lo.round(4)} .. {hi.round(4)}")
    gcam = glb_camera(args.scene) if args.eye is None and args.target is None else None
    if gcam is not None:
        args.eye, args.target = gcam[0], gcam[1]
        if args.fov_y_given is None:
            args.fov_y = gcam[2]
        print(f"camera from the scene's glTF camera node (fov_y {args.fov_y:g})")
    if args.target is None:
        args.target = ((lo + hi) / 2).tolist()
    if args.eye is None:
        radius = np.linalg.norm(hi - lo) / 2
        dist = radius / math.sin(math.radians(args.fov_y) / 2) * 0.9
        args.eye = (np.array(args.target) + (0, 0, dist)).tolist()
    cam = Camera(args.eye, args.target, args.up, args.fov_y, args.width, args.height)
    print(f"camera eye {np.round(args.eye, 4).tolist()} target {np.round(args.target, 4).tolist()} "
          f"up {args.up} fov_y {args.fov_y}, {args.width}x{args.height}")
    env, neg, nonf = load_env(args.env)
    print(f"env {args.env}: {env.shape[1]}x{env.shape[0]}, clamped {neg} negative / {nonf} non-finite texels")
    k = args.env_upsample
    data = mitsuba_env_array(env, k)
    e_d, e_m, e_r, nl = env_blur_report(env, data)
    blur = float(np.max(np.abs(e_m / e_d - 1)))
    print(f"Mitsuba env: {data.shape[1]}x{data.shape[0]} (k={k}); its bilinear reconstruction vs dirocc's texels, "
          f"unoccluded E/pi (lum), {len(nl)} normals: max |rel diff| {blur:.2e} "
          f"(a plain roll by W/2 would give {np.max(np.abs(e_r / e_d - 1)):.2e})")

    os.makedirs(args.out_dir, exist_ok=True)
    tag = f"{os.path.splitext(os.path.basename(args.scene))[0]}_{os.path.splitext(os.path.basename(args.env))[0]}"
    prefix = os.path.join(args.out_dir, f"mitsuba_check_{tag}")

    # ---- dirocc
    dirocc_s = None
    if args.mitsuba_only:
        ref = None
    else:
        ref_path = args.ref
        if ref_path is None:
            ref_path = prefix + "_dirocc.exr"
            cmd = [
                args.dirocc, "reference", "--scene", args.scene, "--env", args.env,
                "--width", str(args.width), "--height", str(args.height),
                "--eye=" + ",".join(repr(float(x)) for x in args.eye),
                "--target=" + ",".join(repr(float(x)) for x in args.target),
                "--up=" + ",".join(repr(float(x)) for x in args.up),
                "--fov-y", repr(float(args.fov_y)), "--spp", str(args.spp), "--out", ref_path,
            ]
            try:
                import hashlib

                st_ = os.stat(args.dirocc)
                with open(args.dirocc, "rb") as fh:
                    digest = hashlib.sha256(fh.read()).hexdigest()[:12]
                print(f"dirocc binary {args.dirocc}: sha256 {digest}..., modified "
                      f"{time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(st_.st_mtime))}")
            except OSError:
                pass
            print("running:", " ".join(cmd), flush=True)
            t0 = time.time()
            p = subprocess.run(cmd, capture_output=True, text=True)
            dirocc_s = time.time() - t0
            sys.stdout.write("".join("   | " + l + "\n" for l in (p.stdout + p.stderr).splitlines()[-12:]))
            if p.returncode != 0:
                print(f"dirocc reference failed with exit code {p.returncode}")
                return 2
            print(f"dirocc reference: {dirocc_s:.1f} s wall")
        ref = read_exr(ref_path).astype(np.float64)
        err_path = ref_path[: -len(".exr")] + ".stderr.exr" if ref_path.endswith(".exr") else None
        if err_path and os.path.exists(err_path):
            ref_err = read_exr(err_path).astype(np.float64)
        else:
            print(f"warning: no {err_path}; dirocc noise taken as 0")
            ref_err = np.zeros_like(ref)
        if ref.shape[:2] != (args.height, args.width):
            print(f"reference is {ref.shape[1]}x{ref.shape[0]}, expected {args.width}x{args.height}")
            return 2

    # ---- Mitsuba
    s = args.mitsuba_supersample
    cache = None
    if args.mitsuba_cache:
        import hashlib

        h = hashlib.sha256()
        for path in (args.scene, args.env):
            with open(path, "rb") as fh:
                h.update(fh.read())
        h.update(repr(("v2", cam.eye.tolist(), cam.target.tolist(), cam.up.tolist(), args.fov_y, args.width, args.height,
                       args.mitsuba_spp, s, k, args.seed_offset)).encode())
        os.makedirs(args.mitsuba_cache, exist_ok=True)
        cache = os.path.join(args.mitsuba_cache, f"mitsuba_{tag}_{h.hexdigest()[:16]}.npz")
    if cache and os.path.exists(cache):
        z = np.load(cache)
        img1, img2, t1, t2, centre = z["img1"], z["img2"], float(z["t1"]), float(z["t2"]), z["centre"]
        print(f"Mitsuba renders from cache {cache} (rendered in {t1:.1f} s + {t2:.1f} s)")
    else:
        img1, img2, t1, t2, centre = render_mitsuba(mi, args, meshes, data, cam, s, t_load)
        print(f"Mitsuba: {t1:.1f} s + {t2:.1f} s")
        if cache:
            np.savez_compressed(cache, img1=img1, img2=img2, t1=t1, t2=t2, centre=centre)
    if s > 1:  # keep the centre sub-pixel of each s x s block
        c = s // 2
        img1, img2 = img1[c::s, c::s], img2[c::s, c::s]
    mit = 0.5 * (img1 + img2)
    mit_var = (img1[..., :3] - img2[..., :3]) ** 2 / 4  # variance of the average (1 dof per pixel)
    mit_vy = ((img1[..., :3] - img2[..., :3]) @ LUMA) ** 2 / 4
    alpha_m = np.minimum(img1[..., 3], img2[..., 3])
    depth = mit[..., 4]
    mit_rgb = mit[..., :3]
    write_exr(prefix + "_mitsuba.exr", np.concatenate([mit_rgb, mit[..., 3:4]], axis=2))

    geo_m = alpha_m > 0.5
    # orientation / camera check independent of dirocc: projected vertices land on geometry
    px, py, z = cam.project(allp)
    inside = (z > 0) & (px >= 0) & (px < args.width) & (py >= 0) & (py < args.height)
    dil = ~erode(~geo_m)
    hit = dil[py[inside].astype(int), px[inside].astype(int)].mean() if inside.any() else float("nan")
    hit_flip = dil[py[inside].astype(int), (args.width - 1 - px[inside]).astype(int)].mean() if inside.any() else float("nan")
    print(f"Mitsuba alpha: {int(geo_m.sum())} pixels; projected vertices in view landing on Mitsuba geometry "
          f"(1 px dilated): {100 * hit:.2f} % (mirrored left-right: {100 * hit_flip:.2f} %)")

    summary = {
        "scene": args.scene, "env": args.env, "width": args.width, "height": args.height,
        "eye": args.eye, "target": args.target, "up": args.up, "fov_y": args.fov_y,
        "spp_dirocc": args.spp, "spp_mitsuba": [args.mitsuba_spp, args.mitsuba_spp],
        "mitsuba_supersample": s, "env_upsample": k, "env_bilinear_max_rel_diff": blur,
        "seconds_mitsuba": t1 + t2, "seconds_dirocc_wall": dirocc_s,
        "vertices_on_mitsuba_geometry": float(hit),
    }
    if ref is None:
        mask = erode(alpha_m > 0.999)
        y = mit_rgb[mask] @ LUMA
        sy = np.sqrt(mit_vy[mask])
        print(f"Mitsuba only: {int(mask.sum())} eroded pixels, mean {fmt3(mit_rgb[mask].mean(axis=0))} lum {y.mean():.5f}, "
              f"noise (rms sigma / mean) {100 * math.sqrt(np.mean(sy**2)) / y.mean():.3f} %")
        img = np.concatenate([tonemap(mit_rgb, 2 * max(y.mean(), 1e-6)), 255 * np.ones((args.height, 4, 3), np.uint8)], axis=1)
        write_png(prefix + "_mitsuba.png", img)
        summary.update(pixels=int(mask.sum()), mean_mitsuba_lum=float(y.mean()))
        with open(prefix + ".json", "w") as f:
            json.dump(summary, f, indent=1)
        print(f"wrote {prefix}_mitsuba.exr, {prefix}_mitsuba.png, {prefix}.json")
        return 0

    d_rgb = ref[..., :3]
    d_var = ref_err[..., :3] ** 2
    geo_d = ref[..., 3] > 0.5
    inter = (geo_d & geo_m).sum()
    iou = inter / max(1, (geo_d | geo_m).sum())
    iou_lr = (geo_d & geo_m[:, ::-1]).sum() / max(1, (geo_d | geo_m[:, ::-1]).sum())
    iou_ud = (geo_d & geo_m[::-1]).sum() / max(1, (geo_d | geo_m[::-1]).sum())
    only_d, only_m = int((geo_d & ~geo_m).sum()), int((geo_m & ~geo_d).sum())
    print(f"alpha masks: dirocc {int(geo_d.sum())}, Mitsuba {int(geo_m.sum())}, IoU {iou:.4f} "
          f"(dirocc-only {only_d}, Mitsuba-only {only_m}); IoU with Mitsuba mirrored left-right {iou_lr:.4f}, "
          f"up-down {iou_ud:.4f}")
    geo_c = centre[..., 0] > 0
    c_iou = (geo_d & geo_c).sum() / max(1, (geo_d | geo_c).sum())
    c_lr = (geo_d & geo_c[:, ::-1]).sum() / max(1, (geo_d | geo_c[:, ::-1]).sum())
    print(f"pixel-centre hits (Mitsuba's intersector, what a G-buffer sees): {int(geo_c.sum())} pixels; vs dirocc alpha: "
          f"IoU {c_iou:.5f} (dirocc-only {int((geo_d & ~geo_c).sum())}, centre-only {int((geo_c & ~geo_d).sum())}; "
          f"mirrored left-right {c_lr:.4f})")
    t_c = centre[..., 0]
    ns_c, ng_c = centre[..., 1:4], centre[..., 4:7]
    # The contract flips the interpolated normal to face the camera. On
    # silhouettes of smooth-shaded facets the interpolated normal can face away
    # while the facet faces the camera: flipped, it points into the surface and
    # its whole hemisphere is (correctly, by the contract) occluded.
    inverted = geo_c & (np.sum(ns_c * ng_c, axis=-1) < 0)
    zero_d = geo_d & (d_rgb.max(axis=-1) <= 0)
    print(f"shading normal inverted by the camera flip (n_shading . n_geometric < 0 at the centre hit): "
          f"{int(inverted.sum())} pixels; dirocc E/pi exactly 0 on geometry: {int(zero_d.sum())} pixels, "
          f"{int((zero_d & inverted).sum())} of them inverted")

    base = erode(geo_d & (alpha_m > 0.999))
    depth_jump = depth_discontinuity(depth)
    y_m = mit_rgb @ LUMA
    rel_shade_range = (neighbourhood(y_m, np.maximum) - neighbourhood(y_m, np.minimum)) / np.maximum(
        neighbourhood(y_m, np.maximum), 1e-30
    )
    # the pixel footprint straddles another surface: centre depth differs from the jittered mean
    footprint = base & (np.abs(t_c - depth) > args.centre_depth * np.maximum(t_c, 1e-30))
    depth_edge = base & (depth_jump > args.depth_edge)
    shade_edge = base & (rel_shade_range > args.shade_edge)
    inv_edge = base & neighbourhood(inverted.astype(np.float64), np.maximum).astype(bool)
    dropped = depth_edge | shade_edge | footprint | inv_edge
    clean = base & ~dropped
    print(f"comparison mask: {int(base.sum())} pixels (3x3 geometry in both); dropped for the PASS test: "
          f"{int(depth_edge.sum())} depth edges (|2nd difference of 1/depth| > {args.depth_edge:g} of 1/depth), "
          f"{int(footprint.sum())} footprint (|centre depth - mean depth| > {args.centre_depth:g} rel), "
          f"{int(shade_edge.sum())} shading (3x3 Mitsuba luminance range > {args.shade_edge:g} of max), "
          f"{int(inv_edge.sum())} inverted normal (or next to one); "
          f"{int(dropped.sum())} in all -> {int(clean.sum())} pixels")
    # dirocc gives per-channel errors only: luminance error with fully correlated
    # channels (the same directions feed all three), sigma_Y = sum w_c sigma_c,
    # an upper bound that is close for near-neutral light.
    d_vy = (np.sqrt(d_var) @ LUMA) ** 2
    mit_vy_s = local_mean(mit_vy, alpha_m > 0.999, 2)
    full = stats_block("eroded mask (all)", base, d_rgb, mit_rgb, d_var, mit_var, d_vy, mit_vy, mit_vy_s)
    st = stats_block("eroded mask minus edges (PASS test)", clean, d_rgb, mit_rgb, d_var, mit_var, d_vy, mit_vy, mit_vy_s)

    # where: by (camera-facing) shading normal direction, and the worst pixels
    n_f = ns_c
    ya, yb = d_rgb @ LUMA, y_m
    sig = np.sqrt(d_vy + mit_vy_s)
    print("   by dominant axis of the shading normal (edge-free mask): pixels, mean ratio dirocc/mitsuba, rms z")
    axis = np.argmax(np.abs(n_f), axis=-1)
    sign = np.take_along_axis(n_f, axis[..., None], -1)[..., 0] > 0
    by_axis = {}
    for ai, an in enumerate("XYZ"):
        for sg, sn in ((True, "+"), (False, "-")):
            m = clean & (axis == ai) & (sign == sg)
            if m.sum() < 20:
                continue
            r = ya[m].mean() / yb[m].mean()
            z = math.sqrt(np.mean(((ya[m] - yb[m]) / np.maximum(sig[m], 1e-30)) ** 2))
            by_axis[sn + an] = {"pixels": int(m.sum()), "ratio": float(r), "rms_z": z}
            print(f"      {sn}{an}: {int(m.sum()):6d}  {r:.4f}  {z:.2f}")
    print("   by local shading gradient (3x3 Mitsuba luminance range / max; no depth/footprint/inverted pixels): "
          "the pixel-footprint effect grows with it")
    smooth_ok = base & ~depth_edge & ~footprint & ~inv_edge
    by_grad = []
    for lo_, hi_ in ((0, 0.1), (0.1, 0.2), (0.2, 0.35), (0.35, 0.5), (0.5, 1.01)):
        m = smooth_ok & (rel_shade_range >= lo_) & (rel_shade_range < hi_)
        if m.sum() < 20:
            continue
        d2, nv, mb = np.mean((ya[m] - yb[m]) ** 2), np.mean(d_vy[m] + mit_vy[m]), yb[m].mean()
        row = {"range": [lo_, hi_], "pixels": int(m.sum()), "rel_mean_diff": float(ya[m].mean() / mb - 1),
               "rrmse": float(math.sqrt(d2) / mb), "noise": float(math.sqrt(nv) / mb),
               "excess": float(math.sqrt(max(0.0, d2 - nv)) / mb)}
        by_grad.append(row)
        print(f"      [{lo_:.2f}, {hi_:.2f}): {row['pixels']:6d} px  mean diff {100 * row['rel_mean_diff']:+.3f} %  "
              f"rRMSE {100 * row['rrmse']:.2f} %  noise {100 * row['noise']:.2f} %  excess {100 * row['excess']:.2f} %")
    z_all = np.where(base, (ya - yb) / np.maximum(sig, 1e-30), 0)
    worst = np.argsort(-np.abs(z_all).ravel())[:8]
    print("   worst pixels of the eroded mask (x, y): dirocc lum, mitsuba lum, z, why dropped, centre-hit shading normal")
    for wi in worst:
        yy, xx = divmod(int(wi), args.width)
        why = ",".join(n for n, m in (("depth", depth_edge), ("footprint", footprint), ("shading", shade_edge),
                                      ("inverted", inv_edge)) if m[yy, xx]) or "-"
        print(f"      ({xx:4d},{yy:4d}) {ya[yy, xx]:10.4f} {yb[yy, xx]:10.4f} {z_all[yy, xx]:+8.1f} "
              f"{why:>16} {ns_c[yy, xx].round(2)}")
    z_clean = np.abs(z_all[clean])
    print(f"   |z| > 5 on the edge-free mask: {int((z_clean > 5).sum())} pixels "
          f"(Gaussian noise would give ~{len(z_clean) * 5.7e-7:.2f})")

    # picture: dirocc | Mitsuba | (a-b)/mean (+-20 %) | (a-b)/sigma (+-5)
    scale = 2 * max(st.get("mean_mitsuba_lum", full.get("mean_mitsuba_lum", 1.0)), 1e-6)
    bg = np.full((args.height, args.width, 3), 40, np.uint8)
    pa = np.where(geo_d[..., None], tonemap(d_rgb, scale), bg)
    pb = np.where(geo_m[..., None], tonemap(mit_rgb, scale), bg)
    rel = np.where(base, (ya - yb) / max(st.get("mean_mitsuba_lum", 1.0), 1e-9), 0)
    pc = np.where(base[..., None], diverging(rel / 0.2), bg)
    pd = np.where(base[..., None], diverging(z_all / 5), bg)
    pc[dropped] = (pc[dropped] * 0.6).astype(np.uint8)
    gap = 255 * np.ones((args.height, 4, 3), np.uint8)
    write_png(prefix + ".png", np.concatenate([pa, gap, pb, gap, pc, gap, pd], axis=1))

    passed = (
        st.get("pixels", 0) > 0
        and abs(st["rel_mean_diff_lum"]) <= args.tol_mean
        and st["excess_lum"] <= args.tol_excess
        and iou >= 0.98
    )
    summary.update(
        mask_iou=float(iou), mask_iou_mirrored_lr=float(iou_lr), mask_iou_mirrored_ud=float(iou_ud),
        dirocc_only_pixels=only_d, mitsuba_only_pixels=only_m,
        edges_depth=int(depth_edge.sum()), edges_shading=int(shade_edge.sum()),
        footprint=int(footprint.sum()), inverted_normal=int(inverted.sum()), inverted_dropped=int(inv_edge.sum()),
        dirocc_zero_pixels=int(zero_d.sum()), centre_mask_iou=float(c_iou),
        all=full, edge_free=st, by_normal_axis=by_axis, by_gradient=by_grad, tol_mean=args.tol_mean, tol_excess=args.tol_excess,
        result="PASS" if passed else "FAIL",
    )
    with open(prefix + ".json", "w") as f:
        json.dump(summary, f, indent=1)
    print(f"wrote {prefix}.png (dirocc | Mitsuba | (a-b)/mean +-20 % | (a-b)/sigma +-5), {prefix}_mitsuba.exr, {prefix}.json")
    print(f"{'PASS' if passed else 'FAIL'}: |mean diff| {100 * abs(st.get('rel_mean_diff_lum', float('nan'))):.3f} % "
          f"(tol {100 * args.tol_mean:g} %), excess rRMSE {100 * st.get('excess_lum', float('nan')):.3f} % "
          f"(tol {100 * args.tol_excess:g} %), mask IoU {iou:.4f} (tol 0.98)")
    return 0 if passed else 1


def vec3(s):
    v = [float(x) for x in s.split(",")]
    if len(v) != 3:
        raise argparse.ArgumentTypeError("expected X,Y,Z")
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene")
    ap.add_argument("--env")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--eye", type=vec3)
    ap.add_argument("--target", type=vec3)
    ap.add_argument("--up", type=vec3, default=[0.0, 1.0, 0.0])
    ap.add_argument("--fov-y", type=float, default=None, help="degrees (default 45, or the glTF camera's)")
    ap.add_argument("--spp", type=int, default=64, help="dirocc samples per pixel")
    ap.add_argument("--dirocc", default="target/release/dirocc")
    ap.add_argument("--ref", help="existing dirocc reference EXR (its .stderr.exr beside it)")
    ap.add_argument("--mitsuba-spp", type=int, default=None, help="per Mitsuba render (two are made); default 4 x --spp")
    ap.add_argument("--mitsuba-supersample", type=int, default=1, help="odd factor; keep the centre sub-pixel")
    ap.add_argument("--env-upsample", type=int, default=4)
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--depth-edge", type=float, default=0.02)
    ap.add_argument("--shade-edge", type=float, default=0.5)
    ap.add_argument("--centre-depth", type=float, default=0.01)
    ap.add_argument("--tol-mean", type=float, default=0.01)
    ap.add_argument("--tol-excess", type=float, default=0.02)
    ap.add_argument("--out-dir", default="out")
    ap.add_argument("--mitsuba-cache", help="directory: reuse / store the two Mitsuba renders (keyed by inputs and settings)")
    ap.add_argument("--mitsuba-only", action="store_true", help="render and report Mitsuba alone")
    ap.add_argument("--self-test", action="store_true", help="furnace and env-orientation tests of the Mitsuba half")
    args = ap.parse_args()
    if args.self_test:
        args.env_list = [args.env] if args.env else ["assets/env/sky.exr", "assets/env/city.exr"]
        return self_test(args)
    if not args.scene or not args.env:
        ap.error("--scene and --env are required")
    args.fov_y_given = args.fov_y
    if args.fov_y is None:
        args.fov_y = 45.0
    if args.mitsuba_spp is None:
        args.mitsuba_spp = 4 * args.spp
    if args.mitsuba_supersample % 2 == 0:
        ap.error("--mitsuba-supersample must be odd")
    return run_check(args)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Measure the renderer's error against its ray-traced truth on every case
of docs/accuracy/split.md and the closed rooms, and write
docs/accuracy/README.md with one stamp (commit, date, device).

    python3 tools/accuracy.py                     # all of it (~40 min on a 2-core machine)
    python3 tools/accuracy.py --from out/accuracy # rewrite the page from an earlier run (same commit)

It runs `dirocc decompose` on each case through tools/visibility_split.py
(160×90, 256-spp truth, 32 rays per cone; the ao and bent-normal frames
scored against the same truth) and `cargo test --release --test
anisotropic closed_rooms -- --nocapture`. The tree must be clean: the
stamp names the commit measured. Standard library only.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
import types

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import visibility_split as split  # noqa: E402  (the split's parser and runner: one source)
from stamp import replace_blocks, stamp as stamp_of  # noqa: E402  (one stamp for every measured page)

SETS = ["validation", "tuning", "rooms"]
ROOMS_TEST = ["cargo", "test", "--release", "--test", "anisotropic", "closed_rooms", "--", "--nocapture"]
# What each setting costs and buys: every row the defaults with one setting
# changed, on two tuning scenes and one validation scene, into its own page.
SWEEP = ["sweep", "--scenes", "default,assets/scenes/pillars.glb,assets/scenes/fence.glb", "--envs", "sky",
         "--sectors", "1,5,15", "--cones", "9,24", "--voxels", "128", "--trace-scales", "1,0.25",
         "--cone-steps", "1", "--guard-steps", "2", "--densities", "1,8", "--filters", "exact",
         "--sector-maps", "32x16", "--max-lights-values", "0", "--width", "160", "--height", "90",
         "--frames", "3", "--spp", "256", "--decompose", "false", "--out", "docs/accuracy/sweep"]


def device_name(bin_path):
    """"DEVICE, driver DRIVER" from `dirocc info`."""
    out = subprocess.run([bin_path, "info"], capture_output=True, text=True, check=True).stdout
    field = lambda k: next((l.split(":", 1)[1].strip() for l in out.splitlines() if l.startswith(k + ":")), "?")  # noqa: E731
    return "Vulkan device %s, driver %s" % (field("device"), field("driver"))


def measure(out_dir, bin_path):
    params = types.SimpleNamespace(bin=bin_path, width=160, height=90, spp=256, cone_rays=32)
    # The sweep first: its GPU times are the one thing here that other work
    # on the machine would move, so it runs while the run is young.
    sweep_dir = os.path.join(REPO, "docs", "accuracy", "sweep")
    if os.path.isdir(sweep_dir):
        shutil.rmtree(sweep_dir)  # rows.jsonl would add to an earlier run's rows
    print("[accuracy] dirocc " + " ".join(SWEEP), file=sys.stderr, flush=True)
    subprocess.run([bin_path] + SWEEP, cwd=REPO, check=True)
    cases = [c for c in split.read_split(split.SPLIT) if c[0] in SETS]
    results = {}
    start = time.monotonic()
    for k, (which, scene, env) in enumerate(cases):
        key = "%s-%s" % (scene, env)
        print("[accuracy] %d/%d %s (%s)" % (k + 1, len(cases), key, which), file=sys.stderr, flush=True)
        r = split.run_case(params, scene, env, os.path.join(out_dir, key), [])
        results.setdefault(which, {})[key] = r
    seconds = time.monotonic() - start
    proc = subprocess.run(ROOMS_TEST, cwd=REPO, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit("the closed-rooms test failed:\n" + proc.stdout[-3000:] + proc.stderr[-3000:])
    rooms = [l for l in proc.stdout.splitlines() if l.startswith("closed room")]
    return {"params": vars(params) | {"bin": None}, "sets": results, "rooms": rooms, "seconds": seconds}


# ---- the page ---------------------------------------------------------------


def pct(x, signed=False):
    return ("%+.1f" if signed else "%.1f") % (100.0 * x)


def final(r):
    return r["upsample"]["rrmse"]


def ratio(r, name):
    return final(r) / r["baselines"][name]["rrmse"]


def case_table(cases):
    head = ("| case | final | final − cones | bias | + voxels | + tracing | + upsample | sectors − lighting "
            "| ao | bent-normal | multi / ao | multi / bent |")
    lines = [head, "|---" * 13 + "|"]
    for key in sorted(cases):
        r = cases[key]
        e = lambda s: r[s]["rrmse"]  # noqa: E731
        lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %.2f | %.2f |" % (
            key, pct(final(r)), pct(final(r) - e("cones")), pct(r["upsample"]["bias"], True),
            pct(e("voxels") - e("cones"), True), pct(e("tracing") - e("voxels"), True),
            pct(e("upsample") - e("tracing"), True), pct(e("sectors") - e("lighting"), True),
            pct(r["baselines"]["ao"]["rrmse"]), pct(r["baselines"]["bent-normal"]["rrmse"]),
            ratio(r, "ao"), ratio(r, "bent-normal")))
    return "\n".join(lines)


def goals(cases):
    """(goal, measured) rows for one set of open cases."""
    rs = list(cases.values())
    n = len(rs)
    med = statistics.median
    vis = [final(r) - r["cones"]["rrmse"] for r in rs]
    bias = [r["upsample"]["bias"] for r in rs]
    sec = [r["sectors"]["rrmse"] - r["lighting"]["rrmse"] for r in rs]
    ao = [ratio(r, "ao") for r in rs]
    bent = [ratio(r, "bent-normal") for r in rs]
    return [
        ("final rRMSE", "—", "median %s %%, max %s %%" % (pct(med([final(r) for r in rs])),
                                                      pct(max(final(r) for r in rs)))),
        ("\\|bias\\| ≤ 3 %", "every case", "%d of %d (median %s %%, %s … %s %%)"
         % (sum(abs(b) <= 0.03 for b in bias), n, pct(med(bias), True), pct(min(bias), True), pct(max(bias), True))),
        ("final − cones ≤ 3 points", "every case", "%d of %d (median %s, max %s)"
         % (sum(v <= 0.03 for v in vis), n, pct(med(vis)), pct(max(vis)))),
        ("sectors − lighting ≤ 2 points", "every case", "%d of %d (max %s)"
         % (sum(s <= 0.02 for s in sec), n, pct(max(sec)))),
        ("multi / ao", "median ≤ 0.33, < 1 everywhere", "median %.2f, max %.2f, < 1 in %d of %d"
         % (med(ao), max(ao), sum(a < 1 for a in ao), n)),
        ("multi / bent-normal", "median ≤ 0.5, < 1 everywhere", "median %.2f, max %.2f, < 1 in %d of %d"
         % (med(bent), max(bent), sum(b < 1 for b in bent), n)),
    ]


def specular_rows(cases):
    """Per roughness, over one set's cases: median rRMSE of each specular
    occlusion estimate (decompose's `specular`) and of the truth's noise,
    the median ratio sectors / bent cone and where the sectors are better."""
    by_r = {}
    for r in cases.values():
        for row in r.get("specular", []):
            by_r.setdefault(row["roughness"], []).append(row)
    med = statistics.median
    lines = []
    for rough in sorted(by_r):
        rows = by_r[rough]
        e = lambda k: [x[k]["rrmse"] for x in rows]  # noqa: E731
        ratios = [x["sectors_traced"]["rrmse"] / x["bent_cone_traced"]["rrmse"] for x in rows]
        lines.append("| %.2f | %s | %s | %s | %s | %.2f | %d of %d |" % (
            rough, pct(med([x["noise"] for x in rows])), pct(med(e("sectors_exact"))), pct(med(e("sectors_traced"))),
            pct(med(e("bent_cone_traced"))), med(ratios), sum(q < 1 for q in ratios), len(rows)))
    return "\n".join(lines)


def readme_specular(stamp, m):
    """The README's specular occlusion table: the validation cases'."""
    v = m["sets"]["validation"]
    return ("Specular occlusion against the ray-traced lobe visibility, rRMSE in %% (median over the %d "
            "validation cases; measured at `%s` on %s, %s, by `python3 tools/accuracy.py`; the tuning cases and the "
            "method in [docs/accuracy/README.md](docs/accuracy/README.md)):\n\n"
            "| roughness | noise | sectors, exact V | sectors, traced | bent cone, traced | sectors / bent | sectors better |\n"
            "|---|---|---|---|---|---|---|\n%s"
            % (len(v), stamp["commit"], stamp["date"], stamp["device"], specular_rows(v)))


def write_page(path, stamp, m):
    v, t, rooms = m["sets"]["validation"], m["sets"]["tuning"], m["sets"]["rooms"]
    rows = "\n".join("| %s | %s | %s | %s |" % (g, want, a, b)
                     for (g, want, a), (_, _, b) in zip(goals(v), goals(t)))
    room_lines = []
    for key, r in sorted(rooms.items()):
        room_lines.append("| %s | %s %% | %s %% | %s %% | %s %% |" % (
            key, pct(final(r)), pct(r["upsample"]["bias"], True), pct(r["baselines"]["ao"]["rrmse"]),
            pct(r["cones"]["rrmse"])))
    p = m["params"]
    open_noise = [r["noise"] for r in list(v.values()) + list(t.values())]
    noise = "%s–%s %%" % (pct(min(open_noise)), pct(max(open_noise)))
    doc = f"""# Accuracy against a ray-traced reference

Every number on this page comes from one run of

```sh
python3 tools/accuracy.py
```

Measured at `{stamp["commit"]}` on {stamp["date"]}: {stamp["cpu"]}; {stamp["device"]}.
{len(v) + len(t) + len(rooms)} cases in {m["seconds"] / 60:.0f} min, then the closed rooms.

The renderer at its defaults (multi N = 5, lights extracted, anisotropic
pyramid at σ = 4, 256³ voxels, 15 cones, trace scale 0.5), at
{p["width"]}×{p["height"]}, against `dirocc reference`'s truth at {p["spp"]} samples
per pixel; the stage oracles use {p["cone_rays"]} rays per cone. The cases are the
scene × environment pairs of [split.md](split.md): defaults are chosen on
the **tuning** cases and judged on the **validation** cases, which include
three scenes and three maps no setting was tuned on. The validation
numbers are the ones to quote.

Errors are on luminance over the pixels with geometry: rRMSE =
√mean((a − t)²) / mean(t), bias = mean(a) / mean(t) − 1. The truth's own
noise (RMS standard error over mean) is {noise} in the open cases, so an
rRMSE near that is at the floor.

## Where it stands

| what | target | validation ({len(v)} cases) | tuning ({len(t)} cases) |
|---|---|---|---|
{rows}

## Error by stage

`dirocc decompose` renders the multi frame and, at each pixel, rays measure
beside the truth the visibility each stage would use if everything before
it were exact. Each stage's image is the multi resolve with everything up
to that stage exact:

| stage | what it adds |
|---|---|
| lighting | the sector maps and light caps, with exact light-weighted sector visibility ∫_Ωi V L cos / ∫_Ωi L cos |
| sectors | exact cosine-weighted sector visibility ∫_Ωi V cos / ∫_Ωi cos: the multi-irradiance approximation itself |
| cones | the K cones' visibility (rays inside each aperture, above the horizon) grouped into sectors |
| voxels | the same rays against the level-0 voxel grid (its conservative occupancy) from the tracer's lifted start |
| tracing | the cone tracer through the pyramid at trace scale 1 (face coverage, opacity, filter, step) |
| upsample | the tracer at trace scale 0.5 and the depth-aware upsample: the frame a user gets ("final") |

"final − cones" is what the voxels, the tracer and the upsample add
together: the visibility error. The voxel oracle rays the binary
occupancy while the tracer reads the face coverage, so "+ tracing" can be
negative. "ao" and "bent-normal" are those methods' frames at the same
settings against the same truth.

## Validation cases

rRMSE and bias in %, the stage columns in points added:

{case_table(v)}

## Tuning cases

{case_table(t)}

## Rooms

The room with one window (in the split as its own set; the target is
30 %):

| case | final | bias | ao | cones |
|---|---|---|---|---|
{chr(10).join(room_lines)}

Closed rooms seen from inside under a uniform sky, where the truth is 0
(`{" ".join(ROOMS_TEST)}`; the mean and largest E/(πL) over the
visible walls; the target is ≤ 1 % at the defaults, anisotropic σ = 4):

```text
{chr(10).join(m["rooms"])}
```

## Specular occlusion

`dirocc decompose` also scores the visibility of a GGX lobe
(`src/occlusion/specular.rs`, the core's `specular_occlusion` pass) at
each roughness against the same pixels' ray-traced lobe visibility (256
lobe directions per pixel and roughness): the sector estimate from the
exact sector visibilities (the sector model alone) and from the tracer's
(trace scale 1), and the bent-cone baseline of Jimenez et al. 2016 from the
tracer's AO and bent normal. rRMSE in %, medians over the cases; the
truth's noise adds to every column alike. A lobe's visibility depends on
the environment only through the light caps (which decide the directions
they hold), so the cases of one scene under different maps score nearly
alike and the two sets' medians come out close.

Validation cases:

| roughness | noise | sectors, exact V | sectors, traced | bent cone, traced | sectors / bent | sectors better |
|---|---|---|---|---|---|---|
{specular_rows(v)}

Tuning cases:

| roughness | noise | sectors, exact V | sectors, traced | bent cone, traced | sectors / bent | sectors better |
|---|---|---|---|---|---|---|
{specular_rows(t)}

## The reference

`dirocc reference` draws the G-buffer on the GPU as `render` would, then
for every covered pixel integrates E/π of a white Lambertian at that point
and shading normal on the CPU with exact visibility against the
triangles: one luminance-importance-sampled environment direction and one
cosine-sampled direction per sample, combined by MIS, through a BVH on
every core, one PCG32 stream per pixel (the same image on any thread
count). `tests/reference.rs` holds it to closed forms: a furnace, a closed
box under the sun (exactly 0), a floor point beside a wall against its
view factor, the same wall under the sun against a quadrature, 4× the
samples halving the error, and a convex object against the f64 E(n) at
every pixel. `tools/mitsuba_check.py` compares it with Mitsuba 3 on one
scene (`pip install mitsuba numpy openexr`; not part of this page's run).

## What each setting costs

[sweep/report.md](sweep/report.md), written in the same run by

```sh
dirocc {" ".join(SWEEP)}
```

holds, per scene, every method at the defaults and with one setting
changed (N, cones, voxels, trace scale, cone and guard step, σ, lights):
GPU time and error against the same kind of truth, with each method's
Pareto front of error against time. Its GPU times are this machine's and
mean something only as ratios within the sweep. `dirocc sweep` measures
any grid of scenes × environments × methods × settings the same way
(`--shard K/N` and `--merge` spread one over machines).

![error against GPU time on the default scene under the sky, each method's Pareto front](sweep/pareto-default-sky.svg)
"""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(doc)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(REPO, "out", "accuracy"), help="the cases' outputs")
    ap.add_argument("--from", dest="from_dir", help="write the page from an earlier run's --out")
    ap.add_argument("--page", default=os.path.join(REPO, "docs", "accuracy", "README.md"))
    ap.add_argument("--readme", default=os.path.join(REPO, "README.md"))
    args = ap.parse_args()
    bin_path = os.path.join(REPO, "target", "release", "dirocc")
    if args.from_dir:
        with open(os.path.join(args.from_dir, "accuracy.json"), encoding="utf-8") as fh:
            saved = json.load(fh)
        stamp, m = saved["stamp"], saved["measured"]
        stamp.setdefault("cpu", stamp.get("machine"))  # runs saved before tools/stamp.py
    else:
        stamp = stamp_of()
        subprocess.run(["cargo", "build", "--release"], cwd=REPO, check=True)
        stamp["device"] = device_name(bin_path)
        m = measure(args.out, bin_path)
        with open(os.path.join(args.out, "accuracy.json"), "w", encoding="utf-8") as fh:
            json.dump({"stamp": stamp, "measured": m}, fh, indent=1)
    write_page(args.page, stamp, m)
    replace_blocks(args.readme, {"specular": readme_specular(stamp, m)})
    print("wrote %s and the specular block of %s" % (args.page, args.readme), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

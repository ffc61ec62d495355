#!/usr/bin/env python3
"""Measure everything docs/performance.md and the README's measured blocks
say, in one run on one machine, and write them with one stamp (commit,
date, device).

    python3 tools/performance.py                 # all of it (~35 min on a 2-core machine)
    python3 tools/performance.py --draft DIR     # the same, written to DIR/ only (a dirty tree is allowed)
    python3 tools/performance.py --draft DIR --only renders,pyramids   # some sections, for a look

Run it on quiet cores: every number is a GPU timestamp median or a wall
time, and other work on the machine moves both. The tree must be clean
(the stamp names the commit that was measured) unless --draft. Standard
library only; needs git, cargo and the README's apt packages.
"""

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from stamp import replace_blocks, stamp  # noqa: E402  (one stamp for every measured page)

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
BIN = os.path.join(REPO, "target", "release")
EXAMPLES = os.path.join(BIN, "examples")
SECTIONS = ["builds", "tests", "renders", "methods", "lights", "prefilter", "pyramids", "moving"]
PAPER_SETUP = ["--scene", "generated:267000"]


def say(msg):
    print("[performance] " + msg, file=sys.stderr, flush=True)


def run(cmd, cwd=REPO, env=None, what=None):
    """stdout of `cmd` and its wall time; exits with the command's stderr on failure."""
    say("%s: %s" % (what or "run", " ".join(cmd)))
    start = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit("%s failed (exit %d) after %.0f s:\n%s\n%s"
                 % (" ".join(cmd), proc.returncode, wall, proc.stdout[-3000:], proc.stderr[-3000:]))
    return proc.stdout, wall


def minutes(seconds, exact=True):
    m, s = divmod(round(seconds), 60)
    return ("%d min %d s" % (m, s) if m else "%d s" % s) + (" (%.1f s)" % seconds if exact else "")


def span(values, fmt="%.2f"):
    lo, hi = min(values), max(values)
    return fmt % lo if fmt % lo == fmt % hi else (fmt % lo) + "–" + (fmt % hi)


# ---- the measurements -------------------------------------------------------


def cold_builds(scratch):
    """Both configurations from a fresh clone with an empty CARGO_HOME (downloads included)."""
    rows = {}
    for name, flags in [("default", []), ("lean", ["--no-default-features"])]:
        clone = os.path.join(scratch, "clone-" + name)
        run(["git", "clone", "--quiet", "--no-local", REPO, clone], what="clone")
        env = dict(os.environ, CARGO_HOME=os.path.join(scratch, "cargo-home-" + name))
        # rustup's proxies still find the toolchain through RUSTUP_HOME.
        env.setdefault("RUSTUP_HOME", os.path.expanduser("~/.rustup"))
        _, wall = run(["cargo", "build", "--release"] + flags, cwd=clone, env=env, what="cold build (%s)" % name)
        rows[name] = wall
        shutil.rmtree(clone, ignore_errors=True)
        shutil.rmtree(env["CARGO_HOME"], ignore_errors=True)
    return rows


def test_suite():
    run(["cargo", "test", "--release", "--no-run"], what="build the tests")
    out, wall = run(["cargo", "test", "--release"], what="the suite")
    passed = sum(int(n) for n in re.findall(r"test result: ok\. (\d+) passed", out))
    return {"seconds": wall, "tests": passed, "binaries": len(re.findall(r"^test result:", out, re.M))}


def render(scratch, tag, extra, env=None):
    profile = os.path.join(scratch, tag + ".json")
    _, wall = run([os.path.join(BIN, "dirocc"), "render", "--out", os.path.join(scratch, tag + ".png"),
                   "--profile", profile] + extra, env=env, what="render " + tag)
    with open(profile, encoding="utf-8") as fh:
        p = json.load(fh)
    passes = {q["name"]: q["gpu_ms"] for q in p["frames"][0]["passes"]}
    scopes = {"%s %s" % (q["name"], s["name"]): s["gpu_ms"] for q in p["frames"][0]["passes"]
              for s in q.get("scopes", [])}
    return {"wall": wall, "passes": passes, "scopes": scopes, "device": p["device"],
            "gpu_ms": p["frames"][0]["gpu_total_ms"]}


def renders(scratch):
    """The default render: three first runs as a fresh machine sees it, then three with warm caches."""
    cold_env = dict(os.environ, MESA_SHADER_CACHE_DISABLE="true")
    first = [render(scratch, "first-%d" % k, ["--no-cache"], env=cold_env) for k in range(3)]
    cache = ["--cache-dir", os.path.join(scratch, "sector-cache")]
    render(scratch, "warm-up", cache)
    later = [render(scratch, "later-%d" % k, cache) for k in range(3)]
    return {"first": first, "later": later}


def method_costs(scratch, tag, flags):
    path = os.path.join(scratch, tag + ".json")
    out, wall = run([os.path.join(EXAMPLES, "method_costs"), "--json", path] + flags, what="method_costs " + tag)
    with open(path, encoding="utf-8") as fh:
        return {"text": out.strip(), "json": json.load(fh), "wall": wall, "flags": flags}


def example(name, flags):
    out, wall = run([os.path.join(EXAMPLES, name)] + flags, what=name)
    return {"text": out.strip(), "wall": wall, "flags": flags}


def lights_test():
    out, _ = run(["cargo", "test", "--release", "--test", "lights", "--", "--nocapture", "--test-threads", "1"],
                 what="lights test")
    keep = [l for l in out.splitlines()
            if l.strip() not in ("", "ok") and not re.match(r"(running \d|test |test result)", l)]
    return {"text": "\n".join(keep)}


# ---- the documents ----------------------------------------------------------

METHOD_ROWS = ["gbuffer", "gbuffer_downsample", "cone_trace", "upsample", "resolve"]


def num(ms):
    return "%.0f" % ms if ms >= 100 else "%.1f" % ms


def method_table(m, rows=METHOD_ROWS):
    """Per-pass medians per column, then multi / ao by medians and frame by frame."""
    cols = m["json"]["columns"]
    ao = next(c for c in cols if c["method"] == "ao")
    head = "| pass (ms) | " + " | ".join(c["label"] for c in cols) + " |"
    lines = [head, "|---" * (len(cols) + 1) + "|"]
    for r in rows:
        cells = [next((num(p["median_ms"]) for p in c["passes"] if p["name"] == r), "—") for c in cols]
        lines.append("| %s | %s |" % (r, " | ".join(cells)))
    lines.append("| frame | %s |" % " | ".join(num(c["frame_median_ms"]) for c in cols))
    by_median = ["" if c is ao else "%.3f" % (c["frame_median_ms"] / ao["frame_median_ms"]) for c in cols]
    lines.append("| / ao (medians) | %s |" % " | ".join(by_median))
    by_frame = []
    for c in cols:
        if c is ao:
            by_frame.append("")
            continue
        ratios = [a / b for a, b in zip(c["frames_ms"], ao["frames_ms"])]
        q = statistics.quantiles(ratios, n=4)
        by_frame.append("%.3f [%.2f, %.2f]" % (statistics.median(ratios), q[0], q[2]))
    lines.append("| / ao (frame by frame, [quartiles]) | %s |" % " | ".join(by_frame))
    return "\n".join(lines)


def fence(text):
    return "```text\n" + text + "\n```"


def stamp_line(s, device):
    return ("Measured at `%s` on %s: %s; Vulkan device %s, driver %s."
            % (s["commit"], s["date"], s["cpu"], device["name"], device.get("driver_info", device.get("driver", ""))))


def write_performance(path, s, r):
    dev = r["renders"]["later"][0]["device"]
    first, later = r["renders"]["first"], r["renders"]["later"]
    b, t = r["builds"], r["tests"]
    pass_names = []
    for x in first + later:
        pass_names += [n for n in x["passes"] if n not in pass_names]
    def pass_span(runs, n):
        values = [x["passes"][n] for x in runs if n in x["passes"]]
        return span(values, "%.1f") if len(values) == len(runs) else "— (left out)" if not values else "?"
    pass_rows = "\n".join("| %s | %s | %s |" % (n, pass_span(first, n), pass_span(later, n)) for n in pass_names)
    doc = f"""# Performance

Every number on this page comes from one run of

```sh
python3 tools/performance.py
```

{stamp_line(s, dev)} Timings are GPU timestamps (medians over frames)
unless they say wall time. This machine's frames swing by several percent
from one to the next, so compare ratios within one run (the quartiles of
the frame-by-frame ratios below say by how much), or profiles whose
`dirocc profile-diff` lists no differing device or settings (design.md
§6). Absolute numbers hold only on this machine; no GPU has been measured
(`tools/gpu_bench.sh`, below).

## Build and tests

| what | time |
|---|---|
| cold `cargo build --release` (a fresh clone, an empty `CARGO_HOME`: downloads included) | {minutes(b["default"])} |
| cold `cargo build --release --no-default-features` (the lean library, the same way) | {minutes(b["lean"])} |
| `cargo test --release`, tests already built ({t["binaries"]} binaries, {t["tests"]} tests) | {minutes(t["seconds"])} |

The SPIR-V is committed, so neither build compiles a shader; the optional
`shader-compiler` feature builds glslang and SPIRV-Tools from source and
is built only by `.ci/run` and after a shader edit.

## The default render

`dirocc render` with no flags: the embedded default scene, `sky`, multi
N = 5, 1280×720, one frame. Three first runs as a fresh machine sees them
(`MESA_SHADER_CACHE_DISABLE=true`, `--no-cache`: llvmpipe compiles every
shader and the sector maps are prefiltered), then three later runs with
Mesa's shader cache and the sector-map cache warm.

| run | wall time (s) | frame GPU time (ms) |
|---|---|---|
| first | {span([x["wall"] for x in first])} | {span([x["gpu_ms"] for x in first], "%.0f")} |
| later | {span([x["wall"] for x in later])} | {span([x["gpu_ms"] for x in later], "%.0f")} |

Each pass's GPU time in ms, first runs and later runs (ranges over the three):

| pass | first | later |
|---|---|---|
{pass_rows}

A later run still voxelizes and builds the pyramid (a new process); the
sector maps come from the cache. `occupied_box` and `empty_distance`, which
the light cones read, run only when the voxel pyramid changed, so frames
after the first list them as left out.

## Methods

`method_costs {" ".join(r["methods"]["flags"])}`: the paper's setup (1280×720,
267k triangles, 256³ voxels, 15 cones, trace scale 0.5, `sky` with its sun
extracted as one light, anisotropic pyramid); medians of frames 1.. of one
process, the columns rendered in turn, frame by frame. `L<=0` is multi
N = 5 with the sun left in the sector maps.

{method_table(r["methods"])}

"Frame by frame" is the median over frames k of (column frame k) / (ao
frame k), with its quartiles: a column within them of 1 is not ranked
against ao by this run. The example's own report, with the cost of each
extra sector and light (least squares over the columns):

{fence(r["methods"]["text"])}

The paper's ratios (1.03× AO, 0.90× bent normal) are for a GeForce 980 Ti.

## Lights

`cargo test --release --test lights -- --nocapture` prints what
`light_extract` cuts out of each bundled map:

{fence(r["lights"]["text"])}

Each traced light is one more cone per trace pixel, narrow and marching at
the finest levels between distance jumps (docs/cone_costs.md). Under
esplanade's lights, on the default scene, `method_costs {" ".join(r["esplanade"]["flags"])}`:

{method_table(r["esplanade"])}

{fence(r["esplanade"]["text"])}

## Sector prefilter

`prefilter_costs {" ".join(r["prefilter"]["flags"])}`: GPU time of `env_sectors`
for the 512×256 maps and the largest and mean per-texel error against the
f64 sums relative to E at random texels; `light_extract`'s time where the
map has lights.

{fence(r["prefilter"]["text"])}

One workgroup per normal integrates all N sectors, each lane every 32nd
env row: a row's crossings of the sector borders and the horizon cut it
into runs, each summed from the row's prefix sums (design.md §3). The two
row prefix tables take 36 bytes per texel, each in one storage buffer: a
map whose tables exceed the device's binding range is refused with its
size.

## Voxel pyramids

`pyramid_costs {" ".join(r["pyramids"]["flags"])}` (default scene; memory
includes the face coverage the voxelizer writes for either pyramid):

{r["pyramids"]["text"]}

The anisotropic levels are RGBA16F, level 0 included (extinctions span
64 down to ~1e-4, which 8 bits cannot hold); most of `voxel_mips` is
writing level 0 from the coverage (design.md §3). It runs once per scene,
again when σ changes and over the boxes moved objects changed, so the
per-frame cost is the tracer's.

## Moving scenes

`revoxelize_costs {" ".join(r["moving"]["flags"])}`: the voxel work of a
frame in which one object moved, per re-voxelization strategy (design in
docs/dynamic.md):

{r["moving"]["text"]}

## On a GPU

`tools/gpu_bench.sh [OUT_DIR]` takes the paper's setup on one: 1920×1080,
`generated:267000`, 256³, 15 cones, trace scale 0.5 under `sky`; `ao`,
`bent-normal`, multi N = 1, 3, 5, 15 with and without the sky's light,
multi N = 5 at `--guard-step 0.5` and with `--voxel-mips isotropic`; each
with the emulated voxelizer and, where present, the hardware one; 3 warmup
and 20 measured frames. It also runs the voxelize tests and
`revoxelize_costs` on the device, and writes profiles, logs and a
`summary.md` of `dirocc profile-diff` ratio tables. Runs that would start
after `GPU_BENCH_BUDGET_S` (480 s) are skipped and listed. `--carry DIR`
packs the binaries for a machine without Rust; the script's header says
how. `GPU_BENCH_SMALL=1` is its end-to-end check on lavapipe.
"""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(doc)


def readme_blocks(s, r):
    """The README's two measured blocks, by marker name."""
    dev = r["renders"]["later"][0]["device"]
    first, later = r["renders"]["first"], r["renders"]["later"]
    b, t = r["builds"], r["tests"]
    commands = (f"{stamp_line(s, dev)} The cold build takes {minutes(b['default'], False)} "
                f"({minutes(b['lean'], False)} for the lean library), the first render "
                f"{span([x['wall'] for x in first])} s of wall time as a fresh machine sees it (Mesa's shader "
                f"cache off, no sector maps cached) and later ones {span([x['wall'] for x in later])} s; "
                f"`cargo test --release` runs {t['tests']} tests in {minutes(t['seconds'], False)} with the tests "
                f"built. All of it: [docs/performance.md](docs/performance.md), by `python3 tools/performance.py`.")
    costs = ("`cargo run --release --example method_costs -- %s`, GPU medians in ms, in the run above:\n\n%s"
             % (" ".join(r["methods"]["flags"]), method_table(r["methods"], ["cone_trace", "upsample", "resolve"])))
    return {"commands": commands, "costs": costs}


def measure(only):
    r = {}
    run(["cargo", "build", "--release", "--bins", "--examples"], what="build")
    scratch = tempfile.mkdtemp(prefix="dirocc-performance-")
    try:
        if "builds" in only:
            r["builds"] = cold_builds(scratch)
        if "tests" in only:
            r["tests"] = test_suite()
        if "renders" in only:
            r["renders"] = renders(scratch)
        if "methods" in only:
            r["methods"] = method_costs(scratch, "paper", PAPER_SETUP + ["--frames", "21", "--light-counts", "0,1"])
        if "lights" in only:
            r["lights"] = lights_test()
            r["esplanade"] = method_costs(scratch, "esplanade", [
                "--env", "assets/env/esplanade.exr", "--width", "640", "--height", "360", "--frames", "15",
                "--multi", "5", "--light-counts", "0,2,5"])
        if "prefilter" in only:
            r["prefilter"] = example("prefilter_costs", ["sky", "city", "esplanade", "studio", "--sizes",
                                                         "64x32,128x64", "--sectors", "1,5,15"])
        if "pyramids" in only:
            r["pyramids"] = example("pyramid_costs", ["--method", "ao", "--width", "640", "--height", "360",
                                                      "--frames", "4", "--builds", "3"])
        if "moving" in only:
            r["moving"] = example("revoxelize_costs", PAPER_SETUP + ["--method", "ao", "--width", "320",
                                                                     "--height", "180", "--frames", "10"])
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--draft", metavar="DIR", help="write performance.md and README.md copies to DIR only")
    ap.add_argument("--only", help="comma-separated sections (with --draft): " + ",".join(SECTIONS))
    ap.add_argument("--from-results", metavar="FILE",
                    help="write the pages from an earlier run's results (out/performance-results.json)")
    args = ap.parse_args()
    only = args.only.split(",") if args.only else SECTIONS
    if set(only) - set(SECTIONS):
        sys.exit("--only: unknown sections %s (known: %s)" % (",".join(sorted(set(only) - set(SECTIONS))),
                                                              ",".join(SECTIONS)))
    if args.only and not args.draft:
        sys.exit("--only needs --draft: a stamped page holds every section")
    if args.from_results:
        with open(args.from_results, encoding="utf-8") as fh:
            saved = json.load(fh)
        s, r = saved["stamp"], saved["results"]
    else:
        s = stamp(allow_dirty=bool(args.draft), hint="commit them, or use --draft DIR")
        start = time.monotonic()
        r = measure(only)
        say("measured in %s" % minutes(time.monotonic() - start))
        # Kept before any page is written: a template fix re-renders with --from-results.
        os.makedirs(os.path.join(REPO, "out"), exist_ok=True)
        with open(os.path.join(REPO, "out", "performance-results.json"), "w", encoding="utf-8") as fh:
            json.dump({"stamp": s, "results": r}, fh, indent=1)
    if set(r) < {"builds", "tests", "renders", "methods", "lights", "esplanade", "prefilter", "pyramids", "moving"}:
        say("partial run: results in out/performance-results.json, no page written")
        return 0
    out = args.draft or REPO
    os.makedirs(os.path.join(out, "docs"), exist_ok=True)
    write_performance(os.path.join(out, "docs", "performance.md"), s, r)
    readme = os.path.join(out, "README.md")
    if args.draft:
        shutil.copy(os.path.join(REPO, "README.md"), readme)
    replace_blocks(readme, readme_blocks(s, r))
    say("wrote %s and %s" % (os.path.join(out, "docs", "performance.md"), readme))
    return 0


if __name__ == "__main__":
    sys.exit(main())

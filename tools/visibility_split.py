#!/usr/bin/env python3
"""Run `dirocc decompose` on the tuning or validation cases of
docs/accuracy/split.md and print the error by stage, case by case and
summed up (issue 27: visibility that matches the truth).

    python3 tools/visibility_split.py --set tuning
    python3 tools/visibility_split.py --set validation --spp 256 --out out/split-v
    python3 tools/visibility_split.py --set tuning --compare out/split-before
    python3 tools/visibility_split.py --set tuning -- --cone-density 2   # extra decompose flags

The split's one source is the table in docs/accuracy/split.md; this script
parses it and never lists cases of its own. Each case writes
OUT/SCENE-ENV/decomposition.json (dirocc's own) and the script writes
OUT/summary.json with every case's stages. Standard library only.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SPLIT = os.path.join(REPO, "docs", "accuracy", "split.md")
STAGES = ["lighting", "sectors", "cones", "voxels", "tracing", "upsample"]


def read_split(path):
    """(set, scene, env) for every case of the split table."""
    cases = []
    header = None
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not line.startswith("|") or len(cells) < 3:
                if header is not None:
                    break  # the split is the first table; later ones are notes
                continue
            if header is None:
                header = cells
                continue
            if set(cells[0]) <= set("-: "):
                continue
            row = dict(zip(header, cells))
            for scene in row["scenes"].split(","):
                for env in row["envs"].split(","):
                    cases.append((row["set"], scene.strip(), env.strip()))
    if not cases:
        sys.exit("%s: no cases found (expected a table with set, scenes and envs columns)" % path)
    return cases


def scene_path(name):
    return name if name == "default" else os.path.join(REPO, "assets", "scenes", name + ".glb")


def env_path(name):
    return os.path.join(REPO, "assets", "env", name + ".exr")


def run_case(args, scene, env, out_dir, extra):
    os.makedirs(out_dir, exist_ok=True)
    cmd = [args.bin, "decompose", "--env", env_path(env), "--width", str(args.width),
           "--height", str(args.height), "--spp", str(args.spp), "--cone-rays", str(args.cone_rays),
           "--report", out_dir, "--out", os.path.join(out_dir, "multi.exr")]
    if scene != "default":
        cmd += ["--scene", scene_path(scene)]
    cmd += extra
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit("%s under %s failed (exit %d):\n%s" % (scene, env, proc.returncode, proc.stderr[-2000:]))
    with open(os.path.join(out_dir, "decomposition.json"), encoding="utf-8") as fh:
        d = json.load(fh)
    baselines = {b["name"]: b["error"] for b in d.get("baselines", [])}
    return {s["name"]: s["error"] for s in d["stages"]} | {"noise": d["noise"], "baselines": baselines,
                                                         "specular": d.get("specular", [])}


def fmt_pct(x):
    return "%.2f" % (100.0 * x)


def case_line(key, r, before):
    stages = " | ".join(fmt_pct(r[s]["rrmse"]) for s in STAGES)
    vis = r["upsample"]["rrmse"] - r["cones"]["rrmse"]
    line = "| %s | %s | %s | %s | %s |" % (key, stages, fmt_pct(vis), fmt_pct(r["upsample"]["bias"]),
                                           fmt_pct(r["tracing"]["bias"] - r["voxels"]["bias"]))
    if before and key in before:
        b = before[key]
        line += " %+.2f / %+.2f |" % (100 * (r["upsample"]["rrmse"] - b["upsample"]["rrmse"]),
                                      100 * (r["upsample"]["bias"] - b["upsample"]["bias"]))
    return line


def summary(results):
    vis = [r["upsample"]["rrmse"] - r["cones"]["rrmse"] for r in results.values()]
    bias = [r["upsample"]["bias"] for r in results.values()]
    sec = [r["sectors"]["rrmse"] - r["lighting"]["rrmse"] for r in results.values()]
    final = [r["upsample"]["rrmse"] for r in results.values()]
    return ("%d cases: final rRMSE median %s %% (max %s); visibility (final − cones) median %s, max %s points; "
            "bias median %s %%, range %s … %s; sectors − lighting max %s points; |bias| ≤ 3 %%: %d of %d; "
            "visibility ≤ 3 points: %d of %d"
            % (len(results), fmt_pct(statistics.median(final)), fmt_pct(max(final)), fmt_pct(statistics.median(vis)),
               fmt_pct(max(vis)), fmt_pct(statistics.median(bias)), fmt_pct(min(bias)), fmt_pct(max(bias)),
               fmt_pct(max(sec)), sum(abs(b) <= 0.03 for b in bias), len(bias), sum(v <= 0.03 for v in vis),
               len(vis))) + ratios(results)


def ratios(results):
    """multi's final rRMSE over each baseline's, where decompose scored them."""
    out = ""
    for name in ["ao", "bent-normal"]:
        r = [v["upsample"]["rrmse"] / v["baselines"][name]["rrmse"] for v in results.values()
             if name in v.get("baselines", {})]
        if r:
            out += "; multi / %s median %.3f (max %.3f), multi better in %d of %d" % (
                name, statistics.median(r), max(r), sum(x < 1 for x in r), len(r))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", choices=["tuning", "validation", "rooms"],
                    help="which cases (repeatable; default tuning)")
    ap.add_argument("--bin", default=os.path.join(REPO, "target", "release", "dirocc"))
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=90)
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--cone-rays", type=int, default=32)
    ap.add_argument("--out", default=os.path.join(REPO, "out", "split"))
    ap.add_argument("--compare", help="an earlier --out: print the final rRMSE and bias change per case")
    ap.add_argument("--only", help="comma-separated SCENE-ENV keys to run (a subset of the sets)")
    ap.add_argument("extra", nargs="*", help="after --: flags passed to every decompose")
    args = ap.parse_args()
    sets = args.set or ["tuning"]
    if not os.path.exists(args.bin):
        sys.exit("%s: no such binary (cargo build --release first, or --bin)" % args.bin)
    cases = [c for c in read_split(SPLIT) if c[0] in sets]
    if args.only:
        keep = set(args.only.split(","))
        cases = [c for c in cases if "%s-%s" % (c[1], c[2]) in keep]
    before = None
    if args.compare:
        with open(os.path.join(args.compare, "summary.json"), encoding="utf-8") as fh:
            before = json.load(fh)["cases"]
    print("%d cases (%s) at %dx%d, %d spp, %d rays per cone; extra flags: %s"
          % (len(cases), ",".join(sets), args.width, args.height, args.spp, args.cone_rays, " ".join(args.extra) or "none"))
    print("| case | " + " | ".join(STAGES) + " | final − cones | bias | tracer bias |"
          + (" Δ final / Δ bias |" if before else ""))
    print("|---" * (len(STAGES) + 4 + (1 if before else 0)) + "|")
    results = {}
    start = time.time()
    for _, scene, env in cases:
        key = "%s-%s" % (scene, env)
        results[key] = run_case(args, scene, env, os.path.join(args.out, key), args.extra)
        print(case_line(key, results[key], before), flush=True)
    print()
    print(summary(results))
    print("%.0f s" % (time.time() - start))
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as fh:
        json.dump({"width": args.width, "height": args.height, "spp": args.spp, "cone_rays": args.cone_rays,
                   "extra": args.extra, "cases": results}, fh, indent=1, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

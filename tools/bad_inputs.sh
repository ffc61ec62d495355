#!/usr/bin/env bash
# Runs the release binary on broken files and flags in a temp folder and
# counts, over all of them: refusals whose message names the file or flag
# and says what is wrong with it, crashes (exit >= 128, or 101 = a panic),
# hangs (killed after 60 s), partial writes (the output folder changed
# although the command failed) and inputs accepted (exit 0).
#
#   cargo build --release && tools/bad_inputs.sh [-v]
#
# -v prints each case's first stderr line. Exits 1 unless every input was
# refused cleanly. Needs a Vulkan driver only for the few cases that get as
# far as the device (small sizes: a second or two each on lavapipe).
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${DIROCC:-$ROOT/target/release/dirocc}
VERBOSE=${1:-}
[ -x "$BIN" ] || { echo "no $BIN: cargo build --release first" >&2; exit 2; }
T=$(mktemp -d /tmp/dirocc-bad-inputs.XXXXXX)
trap 'rm -rf "$T"' EXIT
OUT=$T/out
mkdir -p "$OUT" "$T/in"
echo keep > "$OUT/existing.png"
SMALL=(--width 32 --height 18 --voxels 32 --trace-scale 1 --method none)
SKY=$ROOT/assets/env/sky.exr
BUNNY=$ROOT/assets/models/bunny.glb

# --- broken inputs ---------------------------------------------------------
I=$T/in
: > "$I/empty.exr"
head -c 2000 "$SKY" > "$I/truncated.exr"
head -c 4096 /dev/urandom > "$I/noise.exr"
echo "not an image" > "$I/text.exr"
: > "$I/empty.glb"
head -c 5000 "$BUNNY" > "$I/truncated.glb"
head -c 4096 /dev/urandom > "$I/noise.glb"
echo "{" > "$I/broken.gltf"
echo '{"asset":{"version":"2.0"}}' > "$I/nomesh.gltf"
gltf_with_uri() {
  cat > "$I/$1" <<EOF
{"asset":{"version":"2.0"},"buffers":[{"uri":"$2","byteLength":36}],
 "bufferViews":[{"buffer":0,"byteLength":36}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,1]}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]}
EOF
}
gltf_with_uri escape.gltf "../../../../etc/passwd"
gltf_with_uri absolute.gltf "/etc/passwd"
gltf_with_uri missing-buffer.gltf "nowhere.bin"
gltf_with_uri link.gltf "link.bin"
ln -s /etc/passwd "$I/link.bin"
mkdir -p "$I/a-dir" "$I/dir.png"
# A node off the scene that is its own child, and a scene of lines only.
cat > "$I/cycle.gltf" <<JSON
{"asset":{"version":"2.0"},"buffers":[{"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA","byteLength":36}],
 "bufferViews":[{"buffer":0,"byteLength":36}],
 "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}],
 "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"nodes":[{"mesh":0},{"children":[1]}],"scenes":[{"nodes":[0]}]}
JSON
sed -e 's/"nodes":\[{"mesh":0},{"children":\[1\]}\]/"nodes":[{"mesh":0,"scale":[1,0,0]}]/' "$I/cycle.gltf" > "$I/lines.gltf"
sed -e 's/"nodes":\[{"mesh":0},{"children":\[1\]}\]/"nodes":[{"mesh":0,"scale":[1e18,1e18,1e18]}]/' "$I/cycle.gltf" > "$I/huge.gltf"
sed -e 's/"nodes":\[{"mesh":0},{"children":\[1\]}\]/"nodes":[{"name":"speck","mesh":0,"scale":[1e-2,1e-2,1e-2],"translation":[100,100,100]}]/' "$I/cycle.gltf" > "$I/far-speck.gltf"
sed -e 's/"nodes":\[{"mesh":0},{"children":\[1\]}\]/"nodes":[{"mesh":0,"scale":[1e-5,1e-5,1e-5]}]/' "$I/cycle.gltf" > "$I/tiny.gltf"
echo '{"summary":{"passes":[{"name":"gbuffer","median_ms":"2.0"}]}}' > "$I/string-median.json"
mkfifo "$I/fifo.json"
echo x > "$I/plain-file"
mkfifo "$I/fifo.glb" "$I/fifo.exr"
# A shader that includes itself (6.2 GB, then killed). Only a build with
# the shader compiler reads it; the default build refuses --shader-dir.
mkdir -p "$I/self-include" "$I/no-shaders"
printf '#version 460\n#include "loop.comp"\nlayout(local_size_x = 1) in;\nvoid main() {}\n' > "$I/self-include/loop.comp"
if "$BIN" render --method none --shader-dir "$I/no-shaders" --out "$T/probe.png" 2>&1 | grep -q "needs a build with the shader compiler"; then
  INCLUDE_FAULT="needs a build with the shader compiler"
  echo "note: $BIN has no shader compiler; the include cycle is refused as --shader-dir (cargo build --release --features shader-compiler to read it)" >&2
else
  INCLUDE_FAULT="forms a cycle: loop.comp → loop.comp"
fi
npy() { # name descr shape-text raw-bytes-file
  python3 - "$I/$1" "$2" "$3" "$4" <<'EOF'
import sys, struct
path, descr, shape, kind = sys.argv[1:]
header = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, shape)
header += " " * ((64 - (10 + len(header) + 1) % 64) % 64) + "\n"
vals = {"nan": [float("nan"), 1, 0], "zero": [0, 0, 0], "ok": [0, 1, 0]}[kind]
body = b"".join(struct.pack("<f", v) for v in vals) if descr == "<f4" else struct.pack("<3i", 0, 1, 0)
open(path, "wb").write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + body)
EOF
}
npy nan.npy "<f4" "(1, 3)" nan
npy zero.npy "<f4" "(1, 3)" zero
npy int.npy "<i4" "(1, 3)" ok
npy shape.npy "<f4" "(3,)" ok
head -c 20 "$I/nan.npy" > "$I/truncated.npy"
# A 3×16383 OpenEXR (RGB half 1.0, uncompressed scanlines), written without
# a library: the sector prefilter took 142 s on it.
python3 - "$I/tall.exr" <<'PY'
import sys, struct
path, w, h = sys.argv[1], 3, 16383
def attr(name, kind, data):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data
chl = b"".join(c.encode() + b"\0" + struct.pack("<iBBBBii", 1, 0, 0, 0, 0, 1, 1) for c in "BGR") + b"\0"
box = struct.pack("<4i", 0, 0, w - 1, h - 1)
hdr = (attr("channels", "chlist", chl) + attr("compression", "compression", b"\0")
       + attr("dataWindow", "box2i", box) + attr("displayWindow", "box2i", box)
       + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1))
       + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0, 0))
       + attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0")
line = b"\x00\x3c" * (3 * w)
start = 8 + len(hdr) + 8 * h
out = b"\x76\x2f\x31\x01" + struct.pack("<i", 2) + hdr
out += b"".join(struct.pack("<Q", start + y * (8 + len(line))) for y in range(h))
out += b"".join(struct.pack("<ii", y, len(line)) + line for y in range(h))
open(path, "wb").write(out)
PY

# --- the cases ---------------------------------------------------------------
# case LABEL NAME_REGEX FAULT_REGEX -- ARGS...: refused (exit 1) with a
# message matching both (case-insensitive), the output folder unchanged.
total=0 named=0 crashes=0 hangs=0 partial=0 accepted=0
# Variables a case runs with (env NAME=VALUE ...); reset after each such case.
CASE_ENV=(DIROCC_BAD_INPUTS=1)
snapshot() { (cd "$OUT" && find . -printf '%p %s %T@ %l\n' | sort); }
case_() {
  local label=$1 name=$2 fault=$3; shift 4
  local before after rc msg
  before=$(snapshot)
  timeout 60 env "${CASE_ENV[@]}" "$BIN" "$@" > "$T/stdout" 2> "$T/stderr" < /dev/null
  rc=$?
  after=$(snapshot)
  msg=$(grep -v '^\s*$' "$T/stderr" | grep -iv '^\[.*WARN' | head -3 | tr '\n' ' ')
  total=$((total + 1))
  local verdict
  if [ $rc -eq 124 ]; then hangs=$((hangs + 1)); verdict=HANG
  elif [ $rc -ge 128 ] || [ $rc -eq 101 ]; then crashes=$((crashes + 1)); verdict="CRASH($rc)"
  elif [ $rc -eq 0 ]; then accepted=$((accepted + 1)); verdict=ACCEPTED
  elif grep -qiE -- "$name" "$T/stderr" && grep -qiE -- "$fault" "$T/stderr"; then named=$((named + 1)); verdict=ok
  else verdict=UNCLEAR
  fi
  if [ $rc -ne 0 ] && [ "$before" != "$after" ]; then partial=$((partial + 1)); verdict="$verdict+PARTIAL"; fi
  # Leave the folder as it was for the next case.
  [ "$before" != "$after" ] && { find "$OUT" -mindepth 1 ! -name existing.png -exec rm -rf {} + 2>/dev/null; echo keep > "$OUT/existing.png"; }
  if [ "$verdict" != ok ] || [ -n "$VERBOSE" ]; then printf '%-10s %-40s %s\n' "$verdict" "$label" "${msg:0:160}"; fi
}
R=(render "${SMALL[@]}")
P=$OUT/new.png
# A broken --env, --at or --scene file FILE in $I: env_case LABEL FILE FAULT_REGEX [NAME_REGEX].
env_case() { case_ "env: $1" "${4:-$2}" "$3" -- "${R[@]}" --env "$I/$2" --out "$P"; }
at_case() { case_ "prefilter --at: $1" "$2" "$3" -- prefilter --reference --env "$SKY" --at "$I/$2" --out "$OUT/p.npz"; }
scene_case() { case_ "scene: $1" "${4:-$2}" "$3" -- "${R[@]}" --scene "$I/$2" --out "$P"; }
# Files.
env_case "empty file" empty.exr "OpenEXR|empty|read"
env_case "truncated" truncated.exr "OpenEXR|truncat|read"
env_case "random bytes" noise.exr "OpenEXR|read"
env_case "text file" text.exr "OpenEXR|read"
env_case "missing" nowhere.exr "no such file|not found|cannot read"
env_case "a directory" a-dir "directory"
env_case "a FIFO" fifo.exr "not a regular file"
env_case "3×16383 (far from 2:1)" tall.exr "lat-long map is 2:1.*314×157"
scene_case "empty .glb" empty.glb "glb|gltf|read|empty"
scene_case "truncated .glb" truncated.glb "glb|gltf|truncat|read"
scene_case "random bytes" noise.glb "glb|gltf|read"
scene_case "broken JSON" broken.gltf "json|EOF|parse"
scene_case "no meshes" nomesh.gltf "no triangles|no scene"
scene_case "URI leaving folder" escape.gltf "outside|leave|folder"
scene_case "absolute URI" absolute.gltf "outside|absolute|folder"
scene_case "missing buffer" missing-buffer.gltf "no such file|not found|cannot read|missing" nowhere.bin
scene_case "a directory" a-dir "directory"
scene_case "a FIFO" fifo.glb "not a regular file"
case_ "scene: generated:2^64-1"    generated      "at most"                     -- "${R[@]}" --scene generated:18446744073709551615 --out "$P"
case_ "scene: generated:abc"       generated      "invalid|expected|number"     -- "${R[@]}" --scene generated:abc --out "$P"
at_case "NaN normal" nan.npy "nan|finite"
at_case "zero normal" zero.npy "zero|length"
at_case "int dtype" int.npy "float32|<f4|dtype"
at_case "shape (3,)" shape.npy "shape|×3|x3|M"
at_case "truncated" truncated.npy "npy|header|truncat"
case_ "prefilter --lights: a dir"  "--lights"     "directory"                   -- prefilter --env "$SKY" --lights "$I/a-dir" --out "$OUT/p.npz"
# Flags.
case_ "--width 0"                  "--width"      "expected 1 to" -- render --height 18 --voxels 32 --method none --width 0 --out "$P"
case_ "--width 1000000"            "--width"      "expected 1 to" -- render --height 18 --voxels 32 --method none --width 1000000 --out "$P"
case_ "--height -5"                "--height"     "expected 1 to" -- render --width 32 --voxels 32 --method none --height -5 --out "$P"
case_ "--voxels 100"               "--voxels|100" "expected one of"             -- render --width 32 --height 18 --method none --voxels 100 --out "$P"
case_ "--sectors 4 (K = 15)"       "--sectors|sector" "divide"                 -- render "${SMALL[@]/none/multi}" --sectors 4 --out "$P"
case_ "--sectors 0"                "--sectors|sector" "at least|divide|positive|zero" -- render "${SMALL[@]/none/multi}" --sectors 0 --out "$P"
case_ "--cones 0"                  "--cones|cone" "at least|positive|zero|expected" -- render "${SMALL[@]/none/multi}" --cones 0 --out "$P"
case_ "--cone-step 0"              "--cone-step"  "expected"                    -- render "${SMALL[@]/none/ao}" --cone-step 0 --out "$P"
case_ "--cone-density -1"          "--cone-density" "expected|≥ 0"            -- render "${SMALL[@]/none/ao}" --cone-density=-1 --out "$P"
case_ "--fov-y 0"                  "--fov-y|field of view|fov" "between|range|expected|degrees" -- "${R[@]}" --fov-y 0 --out "$P"
case_ "--fov-y 180"                "--fov-y|field of view|fov" "between|range|expected|degrees" -- "${R[@]}" --fov-y 180 --out "$P"
case_ "--up 0,0,0"                 "up"           "zero"                        -- "${R[@]}" --up 0,0,0 --out "$P"
case_ "--eye=1e30,0,0"             "eye"          "out of range"                -- "${R[@]}" --eye=1e30,0,0 --out "$P"
case_ "--eye nan,0,0"              "eye"          "finite|nan"                  -- "${R[@]}" --eye nan,0,0 --out "$P"
case_ "--target 1,2"               "--target|1,2" "X,Y,Z|three|3 comp"          -- "${R[@]}" --target 1,2 --out "$P"
case_ "--debug-view voxels --debug-level 99" "--debug-level|level" "at most|levels|range" -- "${R[@]}" --debug-view voxels --debug-level 99 --out "$P"
case_ "--debug-view lights --method ao" "lights" "multi"                        -- render "${SMALL[@]/none/ao}" --debug-view lights --out "$P"
case_ "--debug-view sector:0 --method ao" "sector" "multi"                      -- render "${SMALL[@]/none/ao}" --debug-view sector:0 --out "$P"
case_ "--max-lights 9"             "--max-lights|9" "expected 0 to"             -- "${R[@]}" --max-lights 9 --out "$P"
case_ "--sector-map 0x0"           "--sector-map|sector map|0x0|0×0" "at least|positive|zero|expected" -- render "${SMALL[@]/none/multi}" --sector-map 0x0 --out "$P"
case_ "--trace-scale 0.3"          "--trace-scale|0.3" "expected|possible|one of" -- render --width 32 --height 18 --voxels 32 --method ao --trace-scale 0.3 --out "$P"
case_ "--exposure nan"             "--exposure|exposure" "finite|positive|expected" -- "${R[@]}" --exposure nan --out "$P"
case_ "--device 99"                "device|99"    "no Vulkan device matches" -- "${R[@]}" --device 99 --out "$P"
case_ "--shader-dir missing"       "nowhere-shaders|shader" "no such|not found|cannot read|directory|does not exist" -- "${R[@]}" --shader-dir "$I/nowhere-shaders" --out "$P"
case_ "--shader-dir: a self-include"  "self-include/loop.comp|self-include" "$INCLUDE_FAULT" -- "${R[@]}" --shader-dir "$I/self-include" --out "$P"
case_ "--frames 0"                 "--frames|frames" "at least|positive|zero|expected" -- "${R[@]}" --frames 0 --out "$P"
case_ "--time-step -1"             "--time-step"  "expected"                    -- "${R[@]}" --time-step -1 --out "$P"
case_ "--animate teapot:spin"      "--animate teapot" "no node or instance"     -- "${R[@]}" --animate teapot:spin --out "$P"
case_ "--animate sphere:wobble"    "--animate|wobble" "neither spin nor orbit"  -- "${R[@]}" --animate sphere:wobble --out "$P"
case_ "--revoxelize bogus"         "--revoxelize|bogus" "invalid value|possible" -- "${R[@]}" --revoxelize bogus --out "$P"
case_ "--guard-step 0"             "--guard-step" "expected"                    -- render "${SMALL[@]/none/ao}" --guard-step 0 --out "$P"
case_ "--output-quantity foo"      "--output-quantity|foo" "invalid value|possible" -- "${R[@]}" --output-quantity foo --out "$P"
case_ "--out x.txt"                "x.txt|--out"  "png|exr|extension"           -- "${R[@]}" --out "$OUT/x.txt"
case_ "--out into a missing folder" "missing-dir" "does not exist"              -- "${R[@]}" --out "$OUT/missing-dir/x.png"
case_ "--out an existing directory" "--out|dir.png" "directory"                -- "${R[@]}" --out "$I/dir.png"
case_ "--profile a directory"      "--profile"    "directory"                   -- "${R[@]}" --profile "$I/a-dir" --out "$P"
case_ "--trace a directory"        "--trace"      "directory"                   -- "${R[@]}" --trace "$I/a-dir" --out "$P"
case_ "--profile X --out X"        "--profile|--out" "same file"                -- "${R[@]}" --profile "$P" --out "$P"
ln -s "$OUT/dangling-target.png" "$T/dangling.json"
# Not /dev/null itself: a binary with the fault renames over it (as root it
# replaced the system's /dev/null with a plain file). A FIFO of our own
# stands in for any non-regular file.
mkfifo "$T/device.json"
ln -s "$T/device.json" "$T/null.json"
case_ "--profile a dangling link to --out" "--profile|--out" "same file"      -- "${R[@]}" --profile "$T/dangling.json" --out "$OUT/dangling-target.png"
case_ "--trace a link to a FIFO"   "--trace"      "not a regular file"          -- "${R[@]}" --trace "$T/null.json" --out "$P"
case_ "--profile a FIFO"           "--profile"    "not a regular file"          -- "${R[@]}" --profile "$T/device.json" --out "$P"
case_ "--out FILE/x.png"           "plain-file"   "is a file, not a folder"     -- "${R[@]}" --out "$I/plain-file/x.png"
case_ "--fov-y 1e-40"              "field of view" "degrees"                    -- "${R[@]}" --fov-y 1e-40 --out "$P"
case_ "--sector-map -64x32"        "--sector-map" "invalid value"               -- render "${SMALL[@]/none/multi}" --sector-map -64x32 --out "$P"
scene_case "buffer linked outside" link.gltf "outside the asset's folder"
scene_case "off-scene node cycle" cycle.gltf "own ancestor"
scene_case "only lines" lines.gltf "has an area"
scene_case "scaled by 1e18" huge.gltf "frames its bounds.*--eye"
scene_case "1 cm, 100 m from the origin" far-speck.gltf "distance from the origin.*speck"
case_ "profile-diff: a FIFO"       "fifo.json"    "not a regular file"          -- profile-diff "$I/fifo.json" "$I/fifo.json"
case_ "profile-diff: string median" "string-median" "not a number"             -- profile-diff "$I/string-median.json" "$I/string-median.json"
case_ "decompose --report a file"  "plain-file|--report" "names a file"        -- decompose --report "$I/plain-file" "${SMALL[@]/none/multi}"
case_ "sweep: a missing last map"  "late.exr"     "no such file|not found|cannot read|open" -- sweep --scenes default --envs "$SKY,$I/late.exr" --out "$OUT/sweep"
mkdir -p "$OUT/v.json"
case_ "voxelize: sidecar is a dir" "sidecar|v.json" "directory"                 -- voxelize --reference --voxels 32 --out "$OUT/v.npy"
case_ "voxelize --voxels 7"        "--voxels|7"   "expected one of"             -- voxelize --reference --voxels 7 --out "$OUT/w.npy"
case_ "reference --spp 0"          "--spp|spp"    "not in|at least" -- reference --spp 0 "${SMALL[@]}" --out "$OUT/r.exr"
case_ "graph: a flag render rejects" "--voxels|100" "expected one of"           -- graph --dot --voxels 100
CASE_ENV=(DISPLAY=:31999)
case_ "view: DISPLAY names no X server" ":31999" "cannot open the X display.*xvfb-run" -- view --width 32 --height 18 --voxels 32
CASE_ENV=(DIROCC_BAD_INPUTS=1)
case_ "unknown subcommand"         "frobnicate"   "unrecognized|unexpected|invalid" -- frobnicate
# --- valid but unusual inputs --------------------------------------------------
# accept LABEL -- ARGS...: exit 0 and --out written (the last argument).
# Each of these was once refused.
valid=0 valid_ok=0
accept() {
  local label=$1; shift 2
  local out=${!#} rc
  rm -f "$out"
  timeout 60 "$BIN" "$@" > "$T/stdout" 2> "$T/stderr" < /dev/null
  rc=$?
  valid=$((valid + 1))
  local verdict=ok
  if [ $rc -ne 0 ]; then verdict="REFUSED($rc)"
  elif [ ! -s "$out" ]; then verdict=NO-OUTPUT
  else valid_ok=$((valid_ok + 1))
  fi
  rm -f "$out"
  if [ "$verdict" != ok ] || [ -n "$VERBOSE" ]; then
    printf '%-10s %-40s %s\n' "$verdict" "valid: $label" "$(grep -v '^\s*$' "$T/stderr" | grep -v INFO | head -2 | tr '\n' ' ' | cut -c1-160)"
  fi
}
sed -e 's/"asset":{"version":"2.0"}/"asset":{"version":"2.0","extras":"by hand"}/' \
    -e 's/"nodes":\[{"mesh":0},{"children":\[1\]}\]/"nodes":[{"mesh":0,"extras":[1,null]}]/' "$I/cycle.gltf" > "$I/extras.gltf"
accept "glTF extras of any JSON type" -- "${R[@]}" --scene "$I/extras.gltf" --out "$T/valid.png"
accept "a node scaled by 1e-5"         -- "${R[@]}" --scene "$I/tiny.gltf" --out "$T/valid.png"
echo
echo "bad inputs tried:               $total"
echo "errors naming input and fault:  $named"
echo "crashes (exit >= 128 or 101):   $crashes"
echo "hangs (killed after 60 s):      $hangs"
echo "partial writes:                 $partial"
echo "accepted (exit 0):              $accepted"
echo "refused, message unclear:       $((total - named - crashes - hangs - accepted))"
echo "valid inputs accepted:          $valid_ok of $valid"
[ $named -eq $total ] && [ $partial -eq 0 ] && [ $valid_ok -eq $valid ]

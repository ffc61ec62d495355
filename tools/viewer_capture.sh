#!/usr/bin/env bash
# The PNG sequence in docs/viewer-capture/: `dirocc view` under Xvfb, the
# default scene with its sphere orbiting (--animate sphere:orbit), one
# screenshot per step of 1 s of scene time (45° of the orbit). Each frame is
# a separate run that presents F frames and writes the last as presented.
#
#   tools/viewer_capture.sh [OUT_DIR] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/viewer-capture}
frames=${2:-8}
bin=target/release/dirocc
[ -x "$bin" ] || cargo build --release
mkdir -p "$out"
for f in $(seq 1 "$frames"); do
  xvfb-run -a -s "-screen 0 640x480x24" "$bin" view --width 320 --height 180 \
    --animate sphere:orbit --time-step 1 --frames "$f" \
    --screenshot "$out/frame-$(printf %02d "$f").png" > /dev/null
  echo "wrote $out/frame-$(printf %02d "$f").png"
done

#!/usr/bin/env bash
# Regenerates README.md's picture, scripts/demo-picture.png: runs `hoifit demo` (its default
# videos, backend and settings) and copies the contact sheet of one of its videos (every
# frame with the fitted object drawn over it: the moving part orange, the target mask's
# outline, the palm and the contact vertex).
#
# usage: scripts/demo-picture.sh [CATEGORY]
#   CATEGORY  the demo video whose contact sheet it takes (default storage_prismatic)
# Environment: HOIFIT, the hoifit binary (default: build/hoifit of this checkout); DEMO_OUT,
# where the demo writes (default a temporary folder, removed at the end).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
HOIFIT=${HOIFIT:-$here/../build/hoifit}
category=${1:-storage_prismatic}
case "$category" in
  -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
  refrigerator|laptop|storage_prismatic) ;;  # the demo's default categories
  *) echo "demo-picture: '$category' is not one of the demo's categories (refrigerator, laptop, storage_prismatic)" >&2; exit 2 ;;
esac
out=${DEMO_OUT:-}
[ -x "$HOIFIT" ] || { echo "demo-picture: no $HOIFIT (run scripts/setup.sh, or set HOIFIT)" >&2; exit 2; }
if [ -z "$out" ]; then
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi

"$HOIFIT" demo --out "$out"
video=$(ls "$out/data/videos/$category" 2>/dev/null | head -1 || true)
sheet=$out/pictures/$video/contact_sheet.png
[ -n "$video" ] && [ -f "$sheet" ] || { echo "demo-picture: the demo wrote no $category contact sheet" >&2; exit 1; }
cp "$sheet" "$here/demo-picture.png.tmp"
mv "$here/demo-picture.png.tmp" "$here/demo-picture.png"
echo "demo-picture: $here/demo-picture.png from $sheet"

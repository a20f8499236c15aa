#!/usr/bin/env bash
# Opens a replay page (`agent replay --html`) in headless Chromium and checks that it renders:
# the page must report data-status="ok" (no JavaScript error, first frame drawn), and its screenshot
# must be non-blank and show the scene's colours (table, gripper, goal; block if the page has one).
#
# Usage: bash tools/browser_check/check.sh FILE.html OUT.png
# Needs chromium (installed with apt-get when missing and running as root) and python3.
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 FILE.html OUT.png" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
html=$(realpath "$1")
png=$(realpath -m "$2")
[ -f "$html" ] || { echo "browser check: $1: no such file" >&2; exit 1; }

browser=""
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done
if [ -z "$browser" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "browser check: installing chromium" >&2
    apt-get update -qq >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    browser=chromium
  else
    echo "browser check: no chromium found (apt-get install chromium)" >&2
    exit 1
  fi
fi

profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking
  --disable-component-update --disable-sync --hide-scrollbars --user-data-dir="$profile" --window-size=1024,768)

# 1. The DOM after the page played for 1 s (virtual time): the page sets data-status to "ok" or
#    "error: ...", and its readout shows the step, which must have moved on from 0.
dom=$(timeout 120 "$browser" "${flags[@]}" --virtual-time-budget=1000 --dump-dom "file://$html" 2>"$profile/dom.log") || {
  echo "browser check: chromium --dump-dom failed:" >&2; tail -5 "$profile/dom.log" >&2; exit 1; }
status=$(printf '%s' "$dom" | grep -o 'data-status="[^"]*"' | head -1 | sed 's/^data-status="//; s/"$//')
if [ "$status" != "ok" ]; then
  echo "browser check: $1: page status is '${status:-missing}', expected 'ok'" >&2
  exit 1
fi
readout=$(printf '%s' "$dom" | grep -o 'step [0-9]*/[0-9]*' | head -1)
case "$readout" in
  "step 0/0") ;;  # a single frame: nothing to play
  "step 0/"* | "") echo "browser check: $1: playback does not advance (readout '${readout}')" >&2; exit 1 ;;
esac
expect_block=0
if grep -q '"name":"block"\|"name":"puck"' "$html"; then expect_block=1; fi

# 2. The screenshot, after 1 s of playback.
rm -f "$png"
timeout 120 "$browser" "${flags[@]}" --virtual-time-budget=1000 --screenshot="$png" "file://$html" 2>"$profile/shot.log" || {
  echo "browser check: chromium --screenshot failed:" >&2; tail -5 "$profile/shot.log" >&2; exit 1; }
[ -s "$png" ] || { echo "browser check: no screenshot written to $2" >&2; exit 1; }
python3 "$here/check_png.py" "$png" "$expect_block"
echo "browser check: $1 ok (screenshot $2)"

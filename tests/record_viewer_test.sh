#!/bin/sh
# The Foxglove view of a recording (README "Recording and replaying", --record-viewer foxglove): the
# perception graph recorded with it has one foxglove::CompressedImage channel per image edge, as many
# messages as frames, JPEG data; the view channels do not disturb replays or checks of the same file;
# the graph file's record: section can ask for the view too. (What the images hold, and that Foxglove's
# own schema decodes them, is checked by tests/oracle/mcap.)
# Usage: record_viewer_test.sh SGFLOW SOURCE_DIR (run in a scratch directory).
set -u
sgflow=$1
src=$2
graph=$src/graphs/tabletop_perception.yaml
fail() { echo "FAIL: $*"; exit 1; }

"$sgflow" run "$graph" --quiet --no-stats --deterministic --set world.views=2 --record view.mcap --record-viewer foxglove || fail "the recording run failed"
info=$("$sgflow" record info view.mcap) || fail "record info failed: $info"
echo "$info"
echo "$info" | grep -Eq "^[0-9]+ +world\.frames/image +foxglove::CompressedImage +2 " || fail "no world.frames/image channel with 2 images"
echo "$info" | grep -Eq "^[0-9]+ +world\.frames +sgflow\.msg\.RgbdFrame +2 " || fail "the frames themselves are not recorded"
first=$("$sgflow" record cat view.mcap --channel world.frames/image --limit 1) || fail "record cat of the view channel failed"
echo "$first"
echo "$first" | grep -q '"frame_id":"camera_optical","data":{"size":[1-9][0-9]*},"format":"jpeg"' || fail "the view message is not a JPEG of the camera frame"

out=$("$sgflow" replay --check view.mcap "$graph" --from detect --deterministic --quiet --set world.views=2 2>&1)
code=$?
echo "$out"
[ "$code" -eq 0 ] || fail "replay --check of a recording with a view channel failed (exit $code)"
echo "$out" | grep -q "^same  detect.detections " || fail "detect.detections was not compared"
echo "$out" | grep -q "world.frames/image" && fail "the view channel was taken for an edge"

# A record: section asking for the view.
sed 's#^stages:#record: {path: section_view.mcap, edges: [world.frames], viewer: foxglove}\nstages:#' "$graph" > section.yaml
sed -i "s#\.\./examples/#$src/examples/#g" section.yaml
"$sgflow" run section.yaml --quiet --no-stats --set world.views=1 || fail "the graph with a record: section did not run"
info=$("$sgflow" record info section_view.mcap) || fail "the record: section did not record: $info"
echo "$info" | grep -Eq "^[0-9]+ +world\.frames/image +foxglove::CompressedImage +1 " || fail "the section's viewer: foxglove made no view channel"
echo "$info" | grep -q "detect.detections" && fail "the section's edges were not applied"
echo "PASS"

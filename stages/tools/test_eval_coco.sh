#!/bin/sh
# sgflow eval detector --coco on files written here.
#   usage: test_eval_coco.sh SGFLOW_EVAL
# 1. The hand-made set of test_coco_eval.cpp (CocoEval.HandMadeSetOfFourImagesAndTwoCategories, whose
#    comments work the values out) as a COCO annotation file and a results file: --results scores them.
#    By hand: AP (740/1010 + 134/303)/2 = 0.587, AP50 (1 + 134/303)/2 = 0.721, AP75 (56/101 + 134/303)/2
#    = 0.498, small 0, medium (740/1010 + .5)/2 = 0.616, large 1; cup 0.733 / 1 / 0.554, bowl 0.442.
# 2. Bad input: exit 1 and the file and element named.
# 3. Where the shared data is (../shared/data/yolo-fastest-1.1), detector.darknet on its two photos with
#    boxes drawn by hand (approximate, so only "it finds them": AP50 of dog and person well above 0).
eval_cli="$1"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

cat > "$d/ann.json" <<'EOF'
{"images": [{"id": 1, "file_name": "a.png", "width": 320, "height": 240}, {"id": 2, "file_name": "b.png", "width": 320, "height": 240},
            {"id": 3, "file_name": "c.png", "width": 320, "height": 240}, {"id": 4, "file_name": "d.png", "width": 320, "height": 240}],
 "categories": [{"id": 1, "name": "cup"}, {"id": 2, "name": "bowl"}],
 "annotations": [
  {"id": 1, "image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
  {"id": 2, "image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40], "area": 1600, "iscrowd": 0},
  {"id": 3, "image_id": 2, "category_id": 2, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
  {"id": 4, "image_id": 3, "category_id": 1, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
  {"id": 5, "image_id": 3, "category_id": 1, "bbox": [100, 100, 100, 100], "area": 10000, "iscrowd": 1},
  {"id": 6, "image_id": 4, "category_id": 2, "bbox": [0, 0, 100, 100], "area": 10000, "iscrowd": 0},
  {"id": 7, "image_id": 4, "category_id": 2, "bbox": [200, 0, 20, 20], "area": 400, "iscrowd": 0}]}
EOF
cat > "$d/det.json" <<'EOF'
[{"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.9},
 {"image_id": 1, "category_id": 1, "bbox": [108, 0, 40, 40], "score": 0.8},
 {"image_id": 2, "category_id": 2, "bbox": [200, 200, 40, 40], "score": 0.9},
 {"image_id": 2, "category_id": 2, "bbox": [0, 0, 40, 40], "score": 0.5},
 {"image_id": 3, "category_id": 1, "bbox": [110, 110, 30, 30], "score": 0.95},
 {"image_id": 3, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.7},
 {"image_id": 4, "category_id": 2, "bbox": [0, 0, 100, 100], "score": 0.6}]
EOF
table=$("$eval_cli" detector --coco "$d/ann.json" --results "$d/det.json") || fail "exit $?"
echo "$table"
echo "$table" | grep -q 'AP@\[.5:.95\] 0.587  AP50 0.721  AP75 0.498  AP small 0.000  medium 0.616  large 1.000' || fail "the summary line is not the hand-computed one"
echo "$table" | grep -Eq '^  cup +3 +4 +0.733 +1.000 +0.554$' || fail "cup row"
echo "$table" | grep -Eq '^  bowl +3 +3 +0.442 +0.442 +0.442$' || fail "bowl row"
"$eval_cli" detector --coco "$d/ann.json" --results "$d/det.json" --json | grep -q '"AP": 0.58745[0-9]*, "AP50": 0.72112[0-9]*' || fail "--json"

expect_error() {  # expect_error PATTERN ARGS...
  pattern="$1"; shift
  msg=$("$eval_cli" detector "$@" 2>&1); rc=$?
  [ "$rc" -eq 1 ] || fail "exit $rc, not 1, for: $msg"
  echo "$msg" | grep -q "$pattern" || fail "expected '$pattern' in: $msg"
  echo "bad input: $msg"
}
sed 's/"bbox": \[100, 0, 40, 40\]/"bbox": [100, 0, 40]/' "$d/ann.json" > "$d/bad.json"
expect_error "bad.json: annotations\[1\].bbox: expected \[x, y, width, height\]" --coco "$d/bad.json" --results "$d/det.json"
echo '[{"image_id": 1, "category_id": 1, "bbox": [0, 0, 4, 4]}]' > "$d/bad_det.json"
expect_error "bad_det.json: \[0\]: no \"score\"" --coco "$d/ann.json" --results "$d/bad_det.json"
expect_error "/nonexistent/ann.json: cannot read" --coco /nonexistent/ann.json --results "$d/det.json"
expect_error "$d/none: not a folder of images" --coco "$d/ann.json" --images "$d/none"
mkdir -p "$d/img"
expect_error "$d/img/a.png: no such image" --coco "$d/ann.json" --images "$d/img"
echo "not a PNG" > "$d/img/a.png"
expect_error "$d/img/a.png: cannot read the image" --coco "$d/ann.json" --images "$d/img"

yolo="../shared/data/yolo-fastest-1.1"
if [ -f "$yolo/yolo-fastest-1.1.weights" ]; then
  # dog.jpg (768x576): bicycle, dog, truck; person.jpg (640x424): person, dog, horse. Boxes by eye.
  cat > "$d/photos.json" <<'EOF'
{"images": [{"id": 1, "file_name": "dog.jpg"}, {"id": 2, "file_name": "person.jpg"}],
 "categories": [{"id": 2, "name": "bicycle"}, {"id": 8, "name": "truck"}, {"id": 18, "name": "dog"}, {"id": 1, "name": "person"}, {"id": 19, "name": "horse"}],
 "annotations": [
  {"id": 1, "image_id": 1, "category_id": 2, "bbox": [120, 125, 450, 300]},
  {"id": 2, "image_id": 1, "category_id": 18, "bbox": [130, 220, 185, 320]},
  {"id": 3, "image_id": 1, "category_id": 8, "bbox": [465, 75, 225, 95]},
  {"id": 4, "image_id": 2, "category_id": 1, "bbox": [190, 95, 85, 285]},
  {"id": 5, "image_id": 2, "category_id": 18, "bbox": [60, 265, 145, 85]},
  {"id": 6, "image_id": 2, "category_id": 19, "bbox": [400, 140, 200, 200]}]}
EOF
  table=$("$eval_cli" detector --coco "$d/photos.json" --images "$yolo" --detector detector.darknet --param cfg="$yolo/yolo-fastest-1.1.cfg" \
          --param weights="$yolo/yolo-fastest-1.1.weights" --param classes="$yolo/coco.names" --write-results "$d/yolo.json") || fail "darknet: exit $?"
  echo "$table"
  [ -s "$d/yolo.json" ] || fail "--write-results wrote nothing"
  echo "$table" | grep -Eq '^  dog +2 +[1-9][0-9]* +[0-9.]+ +(0\.[5-9]|1\.0)' || fail "darknet: the dogs are not found (AP50 < 0.5)"
  echo "$table" | grep -Eq '^  person +1 +[1-9][0-9]* +[0-9.]+ +(0\.[5-9]|1\.0)' || fail "darknet: the person is not found (AP50 < 0.5)"
else
  echo "skipped the detector.darknet run: $yolo is absent (the shared data is not in a user's clone)"
fi
echo "eval detector --coco: hand-computed figures, bad input named"

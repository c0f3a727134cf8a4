#!/bin/sh
# sgflow track on a tiny MOTChallenge sequence written here (seqinfo.ini, det/det.txt, gt/gt.txt), then
# sgflow eval mot on its result file; and bad input answered with file:line and exit 1.
#   usage: test_track_public_detections.sh SGFLOW   (the sgflow program; `sgflow track` runs sgflow-track)
#
# The sequence: 8 frames, two objects. A (id 1) moves right 10 px a frame, B (id 2) left 5 px a frame.
# det.txt has every ground-truth box at conf 0.9 except B in frame 6 (a miss), plus a false positive
# at conf 0.2 in frames 3-5 far from both. With --min-conf 0.5 and min_hits=1, by hand:
#   GT 16 boxes; TP 15 (B missed once), FN 1, FP 0, IDSW 0 (B's track resumes at frame 7);
#   MOTA = 1 - (FN + FP + IDSW) / GT = 1 - 1/16 = 93.75; IDF1 = 2*15 / (16 + 15) = 96.77.
# Without --min-conf the false positive is a track of three frames: FP 3, MOTA = 1 - 4/16 = 75.00.
sgflow="$1"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

seq="$d/data/tiny01"
mkdir -p "$seq/det" "$seq/gt"
printf '[Sequence]\nname=tiny01\nimDir=img1\nframeRate=10\nseqLength=8\nimWidth=640\nimHeight=480\nimExt=.jpg\n' > "$seq/seqinfo.ini"
: > "$seq/gt/gt.txt"
: > "$seq/det/det.txt"
for f in 1 2 3 4 5 6 7 8; do
  ax=$((40 + 10 * f)); bx=$((405 - 5 * f))
  echo "$f,1,$ax,100,40,80,1,1,1" >> "$seq/gt/gt.txt"
  echo "$f,2,$bx,200,50,100,1,1,1" >> "$seq/gt/gt.txt"
  echo "$f,-1,$ax,100,40,80,0.9,-1,-1,-1" >> "$seq/det/det.txt"
  [ "$f" -ne 6 ] && echo "$f,-1,$bx,200,50,100,0.9,-1,-1,-1" >> "$seq/det/det.txt"
  case $f in 3|4|5) echo "$f,-1,250,350,30,30,0.2,-1,-1,-1" >> "$seq/det/det.txt" ;; esac
done

# --min-conf 0.5: the false positive is left out.
"$sgflow" track --det "$d/data" --out "$d/out" --min-conf 0.5 --param min_hits=1 || fail "sgflow track exited $?"
[ -f "$d/out/tiny01.txt" ] || fail "no result file tiny01.txt"
rows=$(grep -c . "$d/out/tiny01.txt")
[ "$rows" -eq 15 ] || fail "expected 15 result rows (16 boxes, one missed), got $rows"
grep -Eq '^1,[0-9]+,50\.000,100\.000,40\.000,80\.000,0\.9000,-1,-1,-1$' "$d/out/tiny01.txt" || fail "frame 1's row of A is not frame,id,x,y,w,h,conf,-1,-1,-1"
table=$("$sgflow" eval mot --gt "$d/data" --results "$d/out") || fail "sgflow eval mot exited $?"
echo "$table"
#                      HOTA      DetA      AssA      LocA      MOTA   MOTP      IDF1   GT  FP FN IDSW
echo "$table" | grep -Eq 'tiny01 +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +93\.75 +[0-9.]+ +96\.77 +16 +0 +1 +0$' || fail "tiny01: expected MOTA 93.75, IDF1 96.77, GT 16, FP 0, FN 1, IDSW 0"

# Without --min-conf: three false positives.
"$sgflow" track --det "$d/data" --out "$d/all" --param min_hits=1 -q || fail "sgflow track (all detections) exited $?"
table=$("$sgflow" eval mot --gt "$d/data" --results "$d/all") || fail "sgflow eval mot exited $?"
echo "$table" | grep -Eq 'tiny01 +[0-9.]+ +[0-9.]+ +[0-9.]+ +[0-9.]+ +75\.00 +[0-9.]+ +[0-9.]+ +16 +3 +1 +0$' || { echo "$table"; fail "all detections: expected MOTA 75.00, FP 3, FN 1"; }

# Bad input: exit 1 and a message naming file:line.
expect_error() {  # expect_error PATTERN ARGS...
  pattern="$1"; shift
  msg=$("$sgflow" track "$@" 2>&1); rc=$?
  [ "$rc" -eq 1 ] || fail "exit $rc, not 1, for: $msg"
  echo "$msg" | grep -q "$pattern" || fail "expected '$pattern' in: $msg"
  echo "bad input: $msg"
}
cp -r "$seq" "$d/bad"
sed -i '2s/.*/2,-1,abc,100,40,80,0.9/' "$d/bad/det/det.txt"
expect_error "bad/det/det.txt:2: " --det "$d/bad" --out "$d/o2"
[ ! -e "$d/o2/bad.txt" ] || fail "a result file was written for bad input"
sed -i '2s/.*/9,-1,50,100,40,80,0.9/' "$d/bad/det/det.txt"
expect_error "bad/det/det.txt:2: frame 9 is not a whole number in \[1, 8\]" --det "$d/bad" --out "$d/o2"
rm "$d/bad/det/det.txt"
expect_error "bad/det/det.txt: no such file" --det "$d/bad" --out "$d/o2"
cp "$seq/det/det.txt" "$d/bad/det/det.txt"
sed -i 's/^seqLength=8/seqLength=eight/' "$d/bad/seqinfo.ini"
expect_error "bad/seqinfo.ini:5: seqLength 'eight' is not a positive number" --det "$d/bad" --out "$d/o2"
sed -i '/^seqLength/d' "$d/bad/seqinfo.ini"
expect_error "bad/seqinfo.ini: no seqLength= line" --det "$d/bad" --out "$d/o2"
expect_error "no MOTChallenge sequence" --det "$d/out" --out "$d/o2"
echo "sgflow track: public detections tracked, scored as computed by hand; bad input named"

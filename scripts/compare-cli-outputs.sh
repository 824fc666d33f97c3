#!/bin/sh
# Checks that two fmloc executables (before and after a change to the command-line handling) write
# exactly the same output: a fixed battery of commands runs with each executable in its own scratch
# folder, and everything each wrote is compared: stdout, stderr, the exit code and every file, byte
# for byte (maps included). The battery covers, on the synthetic office floor (synthetic:office-floor,
# the sequences `fmloc demo` writes) and on the test photos with the random-weight model tiny-a:
# demo; map build (options, resume, refusal, --rebuild, --profile), info, export, add-labels;
# localize in every --mode and --filter (with and without --online) and with --top-n, --min-score,
# --theta, --top-k, --landmarks / --landmark-rule / --landmark-empty and --config; eval (plain and
# --compare, with and without --filter); landmarks learn; align (given poses on the synthetic floor,
# image pairs on photos rendered from the test photos); report; embed; tokenize; and error cases
# (bad values, unknown flags, missing flags, bad TOML files), whose stderr and exit code must match.
# Every --help text goes to a separate section: its differences are shown but are not a failure.
#
# usage: scripts/compare-cli-outputs.sh OLD_FMLOC NEW_FMLOC
#   FMLOC_SHARED_DIR  the shared folder with testdata/clip (default: ../shared beside the checkout)
#   COMPARE_KEEP=DIR  copy the scratch folders to DIR before they are removed (to inspect them)
#
# Only what genuinely depends on timing or on the scratch folder's path is normalised (see mask_timing
# and the symlink comparison below): images/s and "s left" in progress lines, the seconds of
# map build --profile, and the scratch folder's path in the targets of the links fmloc align writes.
# Intermediate progress lines are switched off (FMLOC_PROGRESS_INTERVAL), as how many appear depends
# on the speed; each step's final progress line is kept.
# Needs: sh, sed, awk, diff, cmp, find, and Python 3 with OpenCV (python3-opencv, which
# scripts/install-deps.sh installs) to render the image pairs of the align step.
set -eu
[ $# -eq 2 ] || { echo "usage: $0 OLD_FMLOC NEW_FMLOC" >&2; exit 2; }
export LC_ALL=C

absolute() {
  case $1 in
    /*) printf '%s\n' "$1" ;;
    */*) printf '%s/%s\n' "$(cd "$(dirname "$1")" && pwd)" "$(basename "$1")" ;;
    *) command -v "$1" ;;
  esac
}
old=$(absolute "$1") new=$(absolute "$2")
for exe in "$old" "$new"; do
  [ -x "$exe" ] || { echo "$0: $exe is not an executable" >&2; exit 2; }
done
root=$(cd "$(dirname "$0")/.." && pwd)
shared=${FMLOC_SHARED_DIR:-$root/../shared}
clip=$(cd "$shared/testdata/clip" 2>/dev/null && pwd) ||
  { echo "$0: $shared/testdata/clip is missing (set FMLOC_SHARED_DIR)" >&2; exit 2; }
python=
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null 2>&1 && "$p" -c 'import cv2, numpy' 2>/dev/null; then python=$p; break; fi
done
[ -n "$python" ] || { echo "$0: needs Python 3 with OpenCV and numpy (apt-get install python3-opencv)" >&2; exit 2; }

work=$(mktemp -d)
cleanup() {
  if [ -n "${COMPARE_KEEP:-}" ]; then mkdir -p "$COMPARE_KEEP" && cp -a "$work/." "$COMPARE_KEEP/"; fi
  chmod -R u+w "$work" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Only each step's final progress line: the number of intermediate ones depends on the speed.
export FMLOC_PROGRESS_INTERVAL=1000000000
# No answer cache, Hugging Face cache or home of the user's (each side gets its own, in its scratch
# folder, so that whatever fmloc writes there is compared too), and no server's key.
unset HF_HUB_CACHE HF_ENDPOINT HF_TOKEN FMLOC_LLM_API_KEY OPENAI_API_KEY

# ---------------------------------------------------------------------------------------------------
# Inputs both executables share (written once, read only through relative paths ../../inputs).
in="$work/inputs"
mkdir -p "$in/office/reference" "$in/office/query" "$in/cfg"

# The office of examples/python/office_of_test_photos.py: five test photos twice as the reference
# run (poses one metre apart, rooms alternating), and as the query run its three photos and two more.
header="image,tx,ty,tz,qx,qy,qz,qw,room"
{
  echo "$header"
  x=0
  for copy in 0 1; do
    for photo in pillow_flower.jpg pillow_hopper.jpg pillow_dogs_progressive.jpg vpr_q1.jpg pillow_transparent_rgba.png; do
      cp "$clip/images/$photo" "$in/office/reference/${copy}_$photo"
      if [ $((x % 2)) -eq 0 ]; then room=kitchen; else room=office; fi
      echo "${copy}_$photo,$x,0,0,0,0,0,1,$room"
      x=$((x + 1))
    done
  done
} >"$in/office/reference/poses.csv"
{
  echo "$header"
  for row in pillow_hopper_gray.jpg,1.2,office derived_crop_235x224.png,0.5,kitchen vpr_q3_portrait.jpg,3.1,office \
             pillow_hopper_palette.png,7.4,kitchen derived_tiny_q4_41x24.jpg,5.9,office; do
    photo=${row%%,*} rest=${row#*,}
    cp "$clip/images/$photo" "$in/office/query/$photo"
    echo "$photo,${rest%,*},0.3,0,0,0,0,1,${rest#*,}"
  done
} >"$in/office/query/poses.csv"

# Places for fmloc align, as tests/align/align_images_test.cpp makes them: each test photo is a reference
# camera's 640x480 view; the query camera's view is rendered through the homographies of two planes
# meeting like a room's corner under a known motion; the query run lives in another frame (moved by
# a similarity of scale 0.4). pairs.csv pairs each query view with its photo (no relative pose).
"$python" - "$clip/images" "$in/places" <<'EOF'
import math, os, sys
import cv2
import numpy as np
photos, out = sys.argv[1], sys.argv[2]
K = np.array([[520.0, 0, 320], [0, 520, 240], [0, 0, 1]])
def rotation(v):
    return cv2.Rodrigues(np.array(v, dtype=np.float64))[0]
def quaternion(r):
    v = cv2.Rodrigues(r)[0].ravel()
    a = float(np.linalg.norm(v))
    if a == 0:
        return [0.0, 0.0, 0.0, 1.0]
    s = math.sin(a / 2) / a
    return [v[0] * s, v[1] * s, v[2] * s, math.cos(a / 2)]
def view_of(name):
    photo = cv2.imread(os.path.join(photos, name), cv2.IMREAD_COLOR)
    h, w = photo.shape[:2]
    width = min(w, h * 4 // 3)
    height = width * 3 // 4
    x0, y0 = (w - width) // 2, (h - height) // 2
    return cv2.resize(photo[y0:y0 + height, x0:x0 + width], (640, 480), interpolation=cv2.INTER_AREA)
def render(ref, r, t, tilt, depth):
    out = np.zeros_like(ref)
    for side in (-1, 1):
        n = np.array([side * math.sin(tilt), 0.0, math.cos(tilt)])
        h = K @ (r + np.outer(t, n) / (depth * math.cos(tilt))) @ np.linalg.inv(K)
        half = np.zeros(ref.shape[:2], np.uint8)
        if side < 0:
            half[:, :320] = 255
        else:
            half[:, 320:] = 255
        warped = cv2.warpPerspective(ref, h, (640, 480), flags=cv2.INTER_LINEAR)
        mask = cv2.warpPerspective(half, h, (640, 480), flags=cv2.INTER_NEAREST)
        out[mask > 0] = warped[mask > 0]
    return out
rng = np.random.RandomState(3)
u = lambda: rng.uniform(-1, 1)
move_r, move_t, move_s = rotation([0.3, 1.9, -0.4]), np.array([12.0, -4, 2]), 0.4
os.makedirs(os.path.join(out, "reference"))
os.makedirs(os.path.join(out, "query"))
header = "image,tx,ty,tz,qx,qy,qz,qw\n"
ref_csv, query_csv, pairs = header, header, "query,reference\n"
row = lambda name, c, r: name + "," + ",".join(repr(float(x)) for x in list(c) + quaternion(r)) + "\n"
for i, photo in enumerate(["vpr_q1.jpg", "pillow_flower.jpg", "vpr_q3_portrait.jpg", "pillow_dogs_progressive.jpg"]):
    view = view_of(photo)
    r = rotation([0.03 * u(), 0.1 * u(), 0.03 * u()])
    t = np.array([0.5 * u(), 0.1 * u(), 0.3 * u()])
    name = "place%d.png" % i
    cv2.imwrite(os.path.join(out, "reference", name), view)
    cv2.imwrite(os.path.join(out, "query", name), render(view, r, t, math.radians(35), 4.0))
    r_ref = rotation([0, 1.2 * i, 0.1 * u()])
    c_ref = np.array([3.0 * i, 0.2 * u(), 1.5 * u()])
    r_q = r_ref @ r.T                        # the query camera: relative pose (R^T, -R^T t)
    c_q = r_ref @ (-(r.T @ t)) + c_ref
    ref_csv += row(name, c_ref, r_ref)
    query_csv += row(name, move_s * (move_r @ c_q) + move_t, move_r @ r_q)
    pairs += "%s,%s\n" % (name, name)
for name, text in (("reference/poses.csv", ref_csv), ("query/poses.csv", query_csv), ("pairs.csv", pairs)):
    with open(os.path.join(out, name), "w") as f:
        f.write(text)
EOF

printf 'espresso grinder\n# a comment\n\naquarium tank\nvending machine\n' >"$in/extra-labels.txt"
printf 'kitchen\noffice\nconference room\nhallway\ncorridor\nbathroom\n' >"$in/rooms.txt"
printf 'mode = "joint"\ntop-n = 3\ntheta = 0.7\nfilter = "hmm"\nfilter-motion = 1.5\nonline = true\n' >"$in/cfg/localize.toml"
printf 'top-k = 4\nprompt = "a photo of the {}"\nroom-prompt = "I see a {l1} and a {l2}. This is a "\ntheta = 0.8\nno-local-features = true\nbatch-size = 16\n' \
  >"$in/cfg/build.toml"
printf 'search = "greedy"\nmin-gain = 0.2\nholdout = 0.5\nlandmark-rule = "restrict"\n' >"$in/cfg/landmarks.toml"
printf 'top-n = 2\nfilter = "hmm-smooth"\nrecall-n = "1,2"\nrecall-distance = 2.5\n' >"$in/cfg/compare.toml"
printf 'mode = "local"\ncolour = "blue"\n' >"$in/cfg/unknown-key.toml"
printf 'config = "other.toml"\n' >"$in/cfg/config-key.toml"
printf 'help = true\n' >"$in/cfg/help-key.toml"
printf 'mode = \n' >"$in/cfg/syntax.toml"
printf 'top-n = [1, 2]\n' >"$in/cfg/array.toml"
printf 'online = "yes"\n' >"$in/cfg/flag-string.toml"
printf 'theta = "high"\n' >"$in/cfg/theta-string.toml"
# local scores of the office's query photos against its references, as Patch-NetVLAD's would come
# (a header row of reference names, a row per query), and one with a negative score
scores() {
  awk -F, -v bad="$1" 'FNR == 1 { next } FILENAME == ARGV[1] { r[++nr] = $1; next } { q[++nq] = $1 }
    END { printf "query"; for (j = 1; j <= nr; j++) printf ",%s", r[j]; print ""
          for (i = 1; i <= nq; i++) { printf "%s", q[i]
            for (j = 1; j <= nr; j++) printf ",%s", (bad && i == 2 && j == 3) ? "-1" : (i * 7 + j * 3) % 11 / 2
            print "" } }' "$in/office/reference/poses.csv" "$in/office/query/poses.csv"
}
scores 0 >"$in/office/scores.csv"
scores 1 >"$in/office/bad-scores.csv"
chmod -R a-w "$in"
inputs_sum() { (cd "$in" && find . -type f -exec cksum {} + | sort); }
inputs_sum >"$work/inputs.sum"

# ---------------------------------------------------------------------------------------------------
# The battery. Each step runs in the side's scratch folder ($work/SIDE/run, relative paths only);
# its stdout, stderr and exit code go to $work/SIDE/log/NNN-NAME.{out,err,rc}.

# mask_timing: the parts of a progress line that depend on the speed (images/s and the time left).
mask_timing() { sed -E 's/[0-9]+(\.[0-9]+)? images\/s(, [0-9]+ s left)?/<rate> images\/s/g'; }
# mask_profile: the seconds map build --profile prints (stage times and the steady-state rate).
mask_profile() {
  sed -E -e 's/^(  .{16}) *[0-9]+\.[0-9]{3}/\1<seconds>/' \
    -e 's/^(steady state +[0-9]+ frames in )[0-9.]+ s, [0-9.]+ images\/s/\1<seconds> s, <rate> images\/s/'
}

# step [-p] NAME ARGS...: runs the executable with ARGS (-p: stdout is a --profile table)
step() {
  profile=
  if [ "$1" = -p ]; then profile=1; shift; fi
  n=$((n + 1))
  name=$(printf '%03d-%s' "$n" "$1")
  shift
  rc=0
  "$exe" "$@" >"$log/$name.out" 2>"$log/$name.raw" </dev/null || rc=$?
  mask_timing <"$log/$name.raw" >"$log/$name.err"
  rm "$log/$name.raw"
  if [ -n "$profile" ]; then mask_profile <"$log/$name.out" >"$log/$name.tmp" && mv "$log/$name.tmp" "$log/$name.out"; fi
  echo "$rc" >"$log/$name.rc"
  printf 'fmloc %s\n' "$*" >"$side/commands/$name"
}

# fails NAME ARGS...: a step that must fail (a battery whose error cases pass is not testing them)
fails() {
  step "$@"
  if [ "$(cat "$log/$name.rc")" = 0 ]; then echo "note: an error case succeeded: $name" >>"$side/unexpected.txt"; fi
}

# help_text ARGS...: a help text (stdout, stderr and exit code in one file, compared separately)
help_text() {
  file="$side/help/fmloc$(if [ $# -gt 0 ]; then printf '_%s' "$@"; fi).txt"
  rc=0
  "$exe" "$@" >"$file" 2>&1 </dev/null || rc=$?
  echo "exit code $rc" >>"$file"
}

battery() {
  side="$work/$1" exe=$2 n=0
  log="$side/log"
  mkdir -p "$side/run/.home" "$log" "$side/help" "$side/commands"
  export HOME="$side/run/.home" XDG_CACHE_HOME="$side/run/.home/.cache" HF_HOME="$side/run/.home/.cache/huggingface"
  cd "$side/run"
  i=../../inputs
  S=synthetic:office-floor T="$clip/tiny-a"
  mkdir -p loc lm eval cmp report align-syn align-img

  # --- the synthetic office floor: the demo writes the sequences -------------------------------------
  step demo demo --out-dir demo
  ref=demo/reference q=demo/query labels=demo/labels.txt
  step version --version
  step syn-build map build --model "$S" --sequence "$ref" --labels "$labels" --out syn.sqlite
  step syn-build-resume map build --model "$S" --sequence "$ref" --labels "$labels" --out syn.sqlite
  step syn-build-options map build --model "$S" --sequence "$ref" --labels "$labels" --extra-labels "$i/extra-labels.txt" \
    --top-k 3 --theta 0.8 --room-candidates 3 --room-labels "$i/rooms.txt" --prompt "a picture of a {}" \
    --room-prompt "I see a {l1}, {l2} and {l3}. This is a " --batch-size 7 --threads 1 --no-local-features \
    --out syn-options.sqlite
  step syn-build-features-later map build --model "$S" --sequence "$ref" --labels "$labels" \
    --extra-labels "$i/extra-labels.txt" --top-k 3 --theta 0.8 --room-candidates 3 --room-labels "$i/rooms.txt" \
    --prompt "a picture of a {}" --room-prompt "I see a {l1}, {l2} and {l3}. This is a " --batch-size 7 \
    --threads 1 --out syn-options.sqlite
  fails syn-build-refused map build --model "$S" --sequence "$ref" --labels "$labels" --prompt "a picture of a {}" \
    --out syn.sqlite
  cp syn-options.sqlite syn-rebuilt.sqlite
  step syn-build-rebuild map build --model "$S" --sequence "$ref" --labels "$labels" --top-k 6 --rebuild \
    --out syn-rebuilt.sqlite
  step syn-build-default-labels map build --model "$S" --sequence "$ref" --out syn-default-labels.sqlite
  step syn-build-config map build --model "$S" --sequence "$ref" --labels "$labels" --config "$i/cfg/build.toml" \
    --top-k 2 --out syn-config.sqlite
  step -p syn-build-profile map build --model "$S" --sequence "$ref" --labels "$labels" --profile --batch-size 50 \
    --out syn-profile.sqlite
  for m in syn syn-options syn-rebuilt syn-default-labels syn-config; do
    step "syn-info-$m" map info "$m.sqlite"
    step "syn-export-$m" map export "$m.sqlite" --out "$m.csv"
  done
  cp syn.sqlite syn-labels.sqlite
  step syn-add-labels map add-labels syn-labels.sqlite "$i/extra-labels.txt"
  step syn-add-labels-info map info syn-labels.sqlite
  step syn-add-labels-export map export syn-labels.sqlite --out syn-labels.csv
  fails syn-add-labels-again map add-labels syn-labels.sqlite "$i/extra-labels.txt"

  for mode in semantic local joint clip-global; do
    for filter in none hmm hmm-smooth; do
      step "syn-localize-$mode-$filter" localize --map syn.sqlite --sequence "$q" --mode "$mode" --filter "$filter" \
        --out "loc/syn-$mode-$filter.csv"
    done
    step "syn-localize-$mode-online" localize --map syn.sqlite --sequence "$q" --mode "$mode" --online \
      --out "loc/syn-$mode-online.csv"
    step "syn-localize-$mode-hmm-online" localize --map syn.sqlite --sequence "$q" --mode "$mode" --filter hmm \
      --online --out "loc/syn-$mode-hmm-online.csv"
  done
  step syn-localize-default localize --map syn.sqlite --sequence "$q" --out loc/syn-default.csv
  step syn-localize-top-n-1 localize --map syn.sqlite --sequence "$q" --top-n 1 --out loc/syn-top-n-1.csv
  step syn-localize-top-n-12 localize --map syn.sqlite --sequence "$q" --top-n=12 --out loc/syn-top-n-12.csv
  step syn-localize-min-score localize --map syn.sqlite --sequence "$q" --min-score 2.5 --out loc/syn-min-score.csv
  step syn-localize-min-score-hmm localize --map syn.sqlite --sequence "$q" --filter hmm --min-score 0.5 \
    --out loc/syn-min-score-hmm.csv
  step syn-localize-theta-1 localize --map syn.sqlite --sequence "$q" --theta 1 --out loc/syn-theta-1.csv
  step syn-localize-theta-0.5 localize --map syn.sqlite --sequence "$q" --theta 0.5 --out loc/syn-theta-0.5.csv
  step syn-localize-top-k-2 localize --map syn.sqlite --sequence "$q" --top-k 2 --out loc/syn-top-k-2.csv
  step syn-localize-top-k-8 localize --map syn.sqlite --sequence "$q" --top-k 8 --mode joint --out loc/syn-top-k-8.csv
  step syn-localize-candidates localize --map syn.sqlite --sequence "$q" --mode local --local-candidates 5 \
    --out loc/syn-candidates.csv
  step syn-localize-filter-options localize --map syn.sqlite --sequence "$q" --filter hmm --filter-motion 1.5 \
    --filter-temperature 0.3 --out loc/syn-filter-options.csv
  step syn-localize-repeated localize --map syn.sqlite --sequence "$q" --top-n 2 --top-n 4 --mode local \
    --mode semantic --out loc/ignored.csv --out loc/syn-repeated.csv
  step syn-localize-options-map localize --map syn-options.sqlite --sequence "$q" --mode joint --filter hmm-smooth \
    --out loc/syn-options-map.csv
  step syn-localize-config localize --map syn.sqlite --sequence "$q" --config "$i/cfg/localize.toml" \
    --out loc/syn-config.csv
  step syn-localize-config-cli-wins localize --map syn.sqlite --sequence "$q" --config "$i/cfg/localize.toml" \
    --mode semantic --top-n 1 --out loc/syn-config-cli-wins.csv

  step syn-learn landmarks learn --map syn.sqlite --sequence "$q" --out lm/syn-loo.txt
  step syn-learn-holdout landmarks learn --map syn.sqlite --sequence "$q" --holdout 0.5 --out lm/syn-holdout.txt
  step syn-learn-greedy landmarks learn --map syn.sqlite --sequence "$q" --search greedy --holdout 0.5 \
    --min-gain 0.05 --out lm/syn-greedy.txt
  step syn-learn-restrict landmarks learn --map syn.sqlite --sequence "$q" --landmark-rule restrict \
    --landmark-empty room --holdout 0.5 --out lm/syn-restrict.txt
  step syn-learn-unknown landmarks learn --map syn.sqlite --sequence "$q" --landmark-empty unknown --min-gain 0.02 \
    --out lm/syn-unknown.txt
  step syn-learn-from-map landmarks learn --map syn.sqlite --from-map --exclude-radius 3 --out lm/syn-from-map.txt
  step syn-learn-test landmarks learn --map syn.sqlite --sequence "$q" --holdout 0.3 --test "$q" --top-k 4 \
    --theta 0.8 --out lm/syn-test.txt
  step syn-learn-config landmarks learn --map syn.sqlite --sequence "$q" --config "$i/cfg/landmarks.toml" \
    --out lm/syn-config.txt

  step syn-localize-landmarks localize --map syn.sqlite --sequence "$q" --landmarks lm/syn-loo.txt \
    --out loc/syn-landmarks.csv
  for empty in fallback room unknown; do
    step "syn-localize-landmarks-$empty" localize --map syn.sqlite --sequence "$q" --landmarks lm/syn-holdout.txt \
      --landmark-empty "$empty" --out "loc/syn-landmarks-$empty.csv"
  done
  step syn-localize-landmarks-restrict localize --map syn.sqlite --sequence "$q" --landmarks lm/syn-restrict.txt \
    --landmark-rule restrict --out loc/syn-landmarks-restrict.csv
  step syn-localize-landmarks-greedy localize --map syn.sqlite --sequence "$q" --landmarks lm/syn-greedy.txt \
    --landmark-rule intersect --mode joint --filter hmm --out loc/syn-landmarks-greedy.csv
  step syn-localize-landmarks-rule localize --map syn.sqlite --sequence "$q" --landmarks lm/syn-from-map.txt \
    --landmark-rule intersect --landmark-empty room --mode clip-global --out loc/syn-landmarks-rule.csv

  # a plain predictions file (query,reference; rank-1 only) from a results file
  awk -F, 'NR == 1 { print "reference,query"; next } $2 == 1 { print $3 "," $1 }' loc/syn-local-none.csv \
    >loc/syn-predictions.csv
  step syn-eval eval --map syn.sqlite --results loc/syn-semantic-none.csv --sequence "$q"
  step syn-eval-out-dir eval --map syn.sqlite --results loc/syn-joint-hmm.csv --sequence "$q" --out-dir eval/joint-hmm
  step syn-eval-recall eval --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --recall-distance 2.5 \
    --recall-n 1,2,3 --out-dir eval/recall
  step syn-eval-landmarks eval --map syn.sqlite --results loc/syn-landmarks-fallback.csv --sequence "$q" \
    --out-dir eval/landmarks
  step syn-eval-unknown eval --map syn.sqlite --results loc/syn-min-score.csv --sequence "$q" --out-dir eval/unknown
  step syn-eval-predictions eval --map syn.sqlite --results loc/syn-predictions.csv --sequence "$q" \
    --out-dir eval/predictions
  step syn-compare eval --compare --map syn.sqlite --sequence "$q" --out-dir cmp/syn
  step syn-compare-hmm eval --compare --map syn.sqlite --sequence "$q" --filter hmm --out-dir cmp/syn-hmm
  step syn-compare-filters eval --compare --map syn.sqlite --sequence "$q" --filter hmm --filter hmm-smooth \
    --filter-motion 1.5 --results mine=loc/syn-theta-0.5.csv --results loc/syn-predictions.csv --top-n 3 \
    --out-dir cmp/syn-filters
  step syn-compare-options eval --compare --map syn.sqlite --sequence "$q" --online --top-k 3 --theta 0.8 \
    --landmarks lm/syn-loo.txt --landmark-empty room --local-candidates 8 --recall-n 1,4 --out-dir cmp/syn-options
  step syn-compare-config eval --compare --map syn.sqlite --sequence "$q" --config "$i/cfg/compare.toml" \
    --out-dir cmp/syn-config

  # align: every 4th reference frame as a query run in another frame (a 90 degree turn about z, a
  # shift, and for --similarity a scale of 2), each paired with its own frame (identity relative pose)
  mkdir -p align-syn/rigid align-syn/similar
  for s in 1 2; do
    if [ "$s" = 1 ]; then d=align-syn/rigid; else d=align-syn/similar; fi
    awk -F, -v s="$s" -v pairs="$d/pairs.csv" 'BEGIN { OFS = ","; c = sqrt(0.5) }
      NR == 1 { for (k = 1; k <= NF; k++) col[$k] = k; print "image,tx,ty,tz,qx,qy,qz,qw"
                print "query,reference,tx,ty,tz,qx,qy,qz,qw" >pairs; next }
      (NR - 2) % 4 == 0 {
        x = $col["tx"]; y = $col["ty"]; z = $col["tz"]; qx = $col["qx"]; qy = $col["qy"]; qz = $col["qz"]; qw = $col["qw"]
        printf "%s,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", $col["image"], s * -y + 5, s * x - 3, s * z + 0.5,
          c * qx - c * qy, c * qy + c * qx, c * qz + c * qw, c * qw - c * qz
        print $col["image"], $col["image"], 0, 0, 0, 0, 0, 0, 1 >pairs }' "$ref/poses.csv" >"$d/poses.csv"
  done
  step syn-align align --reference "$ref" --query align-syn/rigid --pairs align-syn/rigid/pairs.csv \
    --out align-syn/rigid-out
  step syn-align-similarity align --reference "$ref" --query align-syn/similar --pairs align-syn/similar/pairs.csv \
    --similarity --inlier-distance 0.5 --inlier-angle 3 --out align-syn/similar-out
  step syn-align-rigid-on-scaled align --reference "$ref" --query align-syn/similar \
    --pairs align-syn/similar/pairs.csv --out align-syn/rigid-on-scaled-out
  step syn-align-localize localize --map syn.sqlite --sequence align-syn/rigid --out loc/syn-aligned.csv
  step syn-align-eval-unaligned eval --map syn.sqlite --results loc/syn-aligned.csv --sequence align-syn/rigid \
    --out-dir eval/unaligned
  step syn-align-eval eval --map syn.sqlite --results loc/syn-aligned.csv --sequence align-syn/rigid-out \
    --out-dir eval/aligned
  fails syn-align-out-is-query align --reference "$ref" --query align-syn/rigid --pairs align-syn/rigid/pairs.csv \
    --out align-syn/rigid

  step syn-report report --map syn.sqlite --results loc/syn-semantic-none.csv --sequence "$q" --out report/syn
  step syn-report-options report --map syn.sqlite --results loc/syn-min-score.csv --sequence "$q" --plane xz \
    --gallery 5 --reference "$ref" --out report/syn-options
  step syn-report-yz report --map syn.sqlite --results loc/syn-landmarks-unknown.csv --sequence "$q" --plane yz \
    --out report/syn-yz

  # --- the test photos with tiny-a (random weights) ------------------------------------------------
  oref="$i/office/reference" oq="$i/office/query" images="$clip/images"
  step photo-build map build --model "$T" --sequence "$oref" --out photo.sqlite
  step photo-build-open-clip map build --model "$T" --sequence "$oref" --layout open_clip --batch-size 3 --threads 1 \
    --out photo-open-clip.sqlite
  step photo-build-hf map build --model "$T" --sequence "$oref" --layout hf --precision fp32 --no-local-features \
    --top-k 3 --theta 0.9 --extra-labels "$i/extra-labels.txt" --room-labels "$i/rooms.txt" --room-candidates 2 \
    --room-prompt "{l1}, {l2} and {l3}: this place is a " --out photo-hf.sqlite
  step photo-build-labels map build --model "$T" --sequence "$oref" --labels "$i/extra-labels.txt" --top-k 2 \
    --room-prompt "I think I see a {objects} here. Therefore, this place is most probably a " --out photo-labels.sqlite
  step photo-build-images map build --model "$T" --sequence "$images" --max-pixels 1000000 --out photo-images.sqlite
  step -p photo-build-profile map build --model "$T" --sequence "$oref" --profile --out photo-profile.sqlite
  step photo-build-config map build --model "$T" --sequence "$oref" --config "$i/cfg/build.toml" \
    --out photo-config.sqlite
  for m in photo photo-open-clip photo-hf photo-labels photo-images photo-config; do
    step "photo-info-$m" map info "$m.sqlite"
    step "photo-export-$m" map export "$m.sqlite" --out "$m.csv"
  done
  cp photo.sqlite photo-added.sqlite
  step photo-add-labels map add-labels photo-added.sqlite "$i/extra-labels.txt" --model "$T" --threads 1
  step photo-add-labels-info map info photo-added.sqlite
  step photo-add-labels-export map export photo-added.sqlite --out photo-added.csv

  for mode in semantic local joint clip-global; do
    for filter in none hmm hmm-smooth; do
      step "photo-localize-$mode-$filter" localize --map photo.sqlite --sequence "$oq" --mode "$mode" \
        --filter "$filter" --out "loc/photo-$mode-$filter.csv"
    done
    step "photo-localize-$mode-online" localize --map photo.sqlite --sequence "$oq" --mode "$mode" --online \
      --out "loc/photo-$mode-online.csv"
    step "photo-localize-$mode-hmm-online" localize --map photo.sqlite --sequence "$oq" --mode "$mode" --filter hmm \
      --online --out "loc/photo-$mode-hmm-online.csv"
    step "photo-localize-images-$mode" localize --map photo-images.sqlite --sequence "$oref" --mode "$mode" \
      --filter hmm-smooth --out "loc/photo-images-$mode.csv"
  done
  step photo-localize-folder localize --map photo.sqlite --sequence "$images" --top-n 3 --out loc/photo-folder.csv
  step photo-localize-top-n localize --map photo.sqlite --sequence "$oq" --top-n 10 --out loc/photo-top-n.csv
  step photo-localize-min-score localize --map photo.sqlite --sequence "$oq" --min-score 1.5 --out loc/photo-min-score.csv
  step photo-localize-theta localize --map photo.sqlite --sequence "$oq" --theta 0.6 --out loc/photo-theta.csv
  step photo-localize-top-k localize --map photo.sqlite --sequence "$oq" --top-k 2 --mode joint \
    --out loc/photo-top-k.csv
  step photo-localize-engine localize --map photo.sqlite --sequence "$oq" --model "$T" --threads 1 --batch-size 2 \
    --precision fp32 --max-pixels 400000 --out loc/photo-engine.csv
  step photo-localize-local-scores localize --map photo.sqlite --sequence "$oq" --mode local \
    --local-scores "$i/office/scores.csv" --out loc/photo-local-scores.csv
  step photo-localize-local-distances localize --map photo.sqlite --sequence "$oq" --mode joint --filter hmm \
    --local-scores "$i/office/scores.csv" --local-scores-are-distances --out loc/photo-local-distances.csv
  step photo-localize-answer-cache localize --map photo.sqlite --sequence "$oq" --answer-cache answers.sqlite \
    --out loc/photo-answer-cache.csv
  step photo-localize-config localize --map photo.sqlite --sequence "$oq" --config "$i/cfg/localize.toml" \
    --out loc/photo-config.csv
  step photo-learn landmarks learn --map photo.sqlite --sequence "$oq" --min-gain 0.01 --out lm/photo.txt
  step photo-learn-greedy landmarks learn --map photo.sqlite --sequence "$oq" --search greedy --landmark-rule restrict \
    --out lm/photo-greedy.txt
  step photo-learn-from-map landmarks learn --map photo.sqlite --from-map --exclude-radius 1.5 --test "$oq" \
    --out lm/photo-from-map.txt
  step photo-localize-landmarks localize --map photo.sqlite --sequence "$oq" --landmarks lm/photo.txt \
    --landmark-empty unknown --out loc/photo-landmarks.csv
  step photo-localize-landmarks-restrict localize --map photo.sqlite --sequence "$oq" --landmarks lm/photo-greedy.txt \
    --landmark-empty room --out loc/photo-landmarks-restrict.csv
  step photo-eval eval --map photo.sqlite --results loc/photo-semantic-none.csv --sequence "$oq" --out-dir eval/photo
  step photo-eval-landmarks eval --map photo.sqlite --results loc/photo-landmarks.csv --sequence "$oq" \
    --recall-n 1,2 --recall-distance 0.75 --out-dir eval/photo-landmarks
  step photo-compare eval --compare --map photo.sqlite --sequence "$oq" --out-dir cmp/photo
  step photo-compare-local-scores eval --compare --map photo.sqlite --sequence "$oq" \
    --local-scores "$i/office/scores.csv" --top-n 2 --out-dir cmp/photo-local-scores
  step photo-compare-hmm eval --compare --map photo.sqlite --sequence "$oq" --filter hmm --filter hmm-smooth \
    --results tiny=loc/photo-joint-none.csv --out-dir cmp/photo-hmm
  step photo-report report --map photo.sqlite --results loc/photo-semantic-none.csv --sequence "$oq" \
    --reference "$oref" --out report/photo
  step photo-report-gallery report --map photo.sqlite --results loc/photo-min-score.csv --sequence "$oq" --gallery 2 \
    --plane xz --out report/photo-gallery
  step photo-embed embed --model "$T" --image "$oq/pillow_hopper_gray.jpg" --image "$images/pillow_transparent_rgba.png" \
    --text "a photo of a cat" --text= --text=-- --threads 1 --out embed.safetensors
  step photo-embed-open-clip embed --model "$T" --layout open_clip --text "a whiteboard" --out embed-text.safetensors
  step photo-tokenize tokenize --model "$T" -- "a photo of a cat" "-x" "" "DON'T  stop"

  pl="$i/places"
  step align-auto align --reference "$pl/reference" --query "$pl/query" --intrinsics 520,520,320,240 --similarity \
    --out align-img/auto
  step align-pairs align --reference "$pl/reference" --query "$pl/query" --pairs "$pl/pairs.csv" \
    --intrinsics 520,520,320,240 --similarity --out align-img/pairs
  step align-stride align --reference "$pl/reference" --query "$pl/query" --intrinsics 520,520,320,240 --query-stride 2 \
    --similarity --min-inliers 20 --inlier-distance 1 --inlier-angle 10 --out align-img/stride
  fails align-rigid align --reference "$pl/reference" --query "$pl/query" --pairs "$pl/pairs.csv" \
    --intrinsics 520,520,320,240 --out align-img/rigid
  fails align-no-intrinsics align --reference "$pl/reference" --query "$pl/query" --pairs "$pl/pairs.csv" \
    --out align-img/none
  fails align-auto-no-intrinsics align --reference "$pl/reference" --query "$pl/query" --out align-img/none
  fails align-min-inliers align --reference "$pl/reference" --query "$pl/query" --intrinsics 520,520,320,240 \
    --min-inliers 100000 --out align-img/none
  for bad in 1,2,3 1,2,3,4,5 a,b,c,d 520,520,320,nan 520,,320,240; do
    fails "align-intrinsics-$bad" align --reference "$pl/reference" --query "$pl/query" --intrinsics "$bad" \
      --out align-img/none
  done

  # --- error cases: stderr and exit code ----------------------------------------------------------
  L="localize --map syn.sqlite --sequence $q --out loc/error.csv"
  # shellcheck disable=SC2086  # $L is a list of arguments (no spaces inside them)
  {
    for v in 0 -1 three 2.5 "" 99999999999; do fails "err-top-k-$v" $L --top-k "$v"; done
    for v in 0 -2 x; do fails "err-top-n-$v" $L --top-n "$v"; done
    for v in high nan inf 0.5x "" 1e999; do fails "err-theta-$v" $L --theta "$v"; done
    for v in fast Semantic "" clip_global; do fails "err-mode-$v" $L --mode "$v"; done
    for v in kalman HMM ""; do fails "err-filter-$v" $L --filter "$v"; done
    fails err-filter-motion $L --filter hmm --filter-motion fast
    fails err-filter-temperature $L --filter hmm --filter-temperature x
    fails err-online-smooth $L --filter hmm-smooth --online
    fails err-min-score $L --min-score low
    fails err-local-candidates $L --mode local --local-candidates 0
    for v in both ""; do fails "err-landmark-rule-$v" $L --landmark-rule "$v"; done
    fails err-landmark-empty $L --landmark-empty drop
    fails err-landmark-rule-mismatch $L --landmarks lm/syn-loo.txt --landmark-rule restrict
    fails err-landmarks-missing $L --landmarks lm/none.txt
    fails err-local-scores-missing $L --mode local --local-scores none.csv
    fails err-local-scores-negative localize --map photo.sqlite --sequence "$oq" --mode local \
      --local-scores "$i/office/bad-scores.csv" --out loc/error.csv
    fails err-local-scores-names $L --mode local --local-scores "$i/office/scores.csv"
    fails err-layout-identity localize --map photo.sqlite --sequence "$oq" --layout open_clip --out loc/error.csv
    for v in fp16 BF16 ""; do fails "err-precision-$v" $L --precision "$v"; done
    for v in onnx HF; do fails "err-layout-$v" $L --layout "$v"; done
    fails err-threads $L --threads -2
    fails err-batch-size $L --batch-size 0
    for v in 0 lots 1.5; do fails "err-max-pixels-$v" $L --max-pixels "$v"; done
    step max-pixels-negative $L --max-pixels -5  # stoull takes -5 as 2^64 - 5: accepted
    fails err-unknown-flag $L --frobnicate
    fails err-unknown-flag-value $L --frobnicate=3
    step single-dash-positional $L -x  # not an option: a positional argument, which localize ignores
    fails err-flag-with-value $L --online=yes
    fails err-missing-value $L --top-n
    fails err-missing-out localize --map syn.sqlite --sequence "$q"
    fails err-missing-map localize --sequence "$q" --out loc/error.csv
    fails err-missing-sequence localize --map syn.sqlite --out loc/error.csv
    fails err-no-such-map localize --map none.sqlite --sequence "$q" --out loc/error.csv
    fails err-no-such-sequence localize --map syn.sqlite --sequence nowhere --out loc/error.csv
    fails err-model-mismatch localize --map photo.sqlite --sequence "$oq" --model "$clip/tiny-b" --out loc/error.csv
    fails err-max-pixels-images localize --map photo.sqlite --sequence "$oq" --max-pixels 1000 --out loc/error.csv
    for c in unknown-key config-key help-key syntax array flag-string theta-string; do
      fails "err-toml-$c" $L --config "$i/cfg/$c.toml"
    done
    fails err-toml-missing $L --config "$i/cfg/none.toml"
    fails err-toml-build-key map build --model "$S" --sequence "$ref" --out e.sqlite --config "$i/cfg/localize.toml"
  }
  B="map build --model $S --sequence $ref --out error.sqlite"
  # shellcheck disable=SC2086
  {
    fails err-build-top-k $B --top-k 0
    fails err-build-theta $B --theta x
    fails err-build-layout $B --layout foo
    fails err-build-precision $B --precision fp64
    fails err-build-room-candidates $B --room-candidates 0
    fails err-build-labels $B --labels none.txt
    fails err-build-room-prompt $B --room-prompt "{l1} {l2} {l3} {l4} {l5} {l6}" --top-k 3
    fails err-build-unknown-flag $B --online
    fails err-build-llm-samples $B --llm-samples 0
    fails err-build-llm-temperature $B --llm-temperature hot
    fails err-build-server-deadline $B --server-deadline soon
    fails err-build-llm-model-missing $B --llm-url http://127.0.0.1:9
    fails err-build-llm-url-missing $B --llm-model m
    fails err-build-embed-model-missing $B --embed-url http://127.0.0.1:9
    fails err-build-llm-api $B --llm-url http://127.0.0.1:9 --llm-model m --llm-api foo
  }
  fails err-build-missing-model map build --sequence "$ref" --out error.sqlite
  fails err-build-missing-sequence map build --model "$S" --out error.sqlite
  fails err-build-no-model map build --model "$clip/none" --sequence "$oref" --out error.sqlite
  fails err-build-images-layout map build --model "$T" --sequence "$oref" --layout open-clip --out error.sqlite
  fails err-build-images-precision map build --model "$T" --sequence "$oref" --precision half --out error.sqlite
  fails err-eval-filter eval --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --filter hmm
  fails err-eval-filter-motion eval --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --filter-motion 2
  fails err-eval-compare-filter eval --compare --map syn.sqlite --sequence "$q" --filter kalman --out-dir cmp/error
  fails err-eval-recall-n eval --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --recall-n 0,a
  fails err-eval-recall-distance eval --map syn.sqlite --results loc/syn-default.csv --sequence "$q" \
    --recall-distance far
  fails err-eval-missing-results eval --map syn.sqlite --sequence "$q"
  fails err-eval-no-poses eval --map photo.sqlite --results loc/photo-folder.csv --sequence "$images"
  fails err-learn-search landmarks learn --map syn.sqlite --sequence "$q" --search random --out lm/error.txt
  fails err-learn-both landmarks learn --map syn.sqlite --sequence "$q" --from-map --out lm/error.txt
  fails err-learn-neither landmarks learn --map syn.sqlite --out lm/error.txt
  fails err-learn-holdout landmarks learn --map syn.sqlite --sequence "$q" --holdout half --out lm/error.txt
  fails err-learn-min-gain landmarks learn --map syn.sqlite --sequence "$q" --min-gain x --out lm/error.txt
  fails err-learn-mode landmarks learn --map syn.sqlite --sequence "$q" --mode joint --out lm/error.txt
  fails err-report-plane report --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --plane ab --out report/e
  fails err-report-gallery report --map syn.sqlite --results loc/syn-default.csv --sequence "$q" --gallery 0 \
    --out report/e
  fails err-report-missing-out report --map syn.sqlite --results loc/syn-default.csv --sequence "$q"
  fails err-map-subcommand map frobnicate
  fails err-map-info-missing map info
  fails err-map-info-no-file map info none.sqlite
  fails err-map-export-missing-out map export syn.sqlite
  fails err-add-labels-args map add-labels syn.sqlite
  fails err-add-labels-precision map add-labels photo-added.sqlite "$i/extra-labels.txt" --precision bf8
  fails err-landmarks-subcommand landmarks forget
  fails err-landmarks-none landmarks
  fails err-labels-none labels
  fails err-labels-missing-url labels suggest --out labels.txt
  fails err-labels-per-room labels suggest --llm-url http://127.0.0.1:9 --llm-model m --out labels.txt --per-room 0
  fails err-labels-samples labels suggest --llm-url http://127.0.0.1:9 --llm-model m --out labels.txt --llm-samples x
  fails err-models-subcommand models push
  fails err-models-pull-none models pull
  fails err-models-pull-two models pull a/b c/d
  fails err-bench-subcommand bench gpu
  fails err-embed-missing-out embed --model "$T" --text hi
  fails err-embed-batch-size embed --model "$T" --text hi --batch-size x --out e.safetensors
  fails err-tokenize-missing-model tokenize hi
  fails err-demo-unknown-flag demo --out demo-error --frobnicate
  fails err-unknown-command frobnicate

  # --- help texts (compared, reported, never a failure) --------------------------------------------
  help_text --help
  help_text -h
  help_text
  for c in demo map localize eval align report landmarks labels models embed tokenize bench; do
    help_text "$c" --help
  done
  for c in "map build" "map info" "map export" "map add-labels" "landmarks learn" "labels suggest" "models pull" \
           "bench clip" "bench localize"; do
    # shellcheck disable=SC2086  # two words: the command and its subcommand
    help_text $c --help
  done
  help_text map -h
  help_text models
  help_text map

  cd "$work"
}

start=$(date +%s)
battery old "$old"
middle=$(date +%s)
battery new "$new"
end=$(date +%s)
inputs_sum | cmp -s - "$work/inputs.sum" ||
  { echo "$0: the battery changed its shared inputs ($in); fix the battery" >&2; exit 2; }

# ---------------------------------------------------------------------------------------------------
# Comparison.
report="$work/differences.txt"
: >"$report"
# show_difference OLD NEW LABEL: the first lines of the difference of two files
show_difference() {
  echo "=== $3" >>"$report"
  if [ -L "$1" ] || [ -L "$2" ]; then
    printf 'link: %s\n  vs: %s\n' "$(readlink "$1" | sed "s|$work/old/run|<scratch>|")" \
      "$(readlink "$2" | sed "s|$work/new/run|<scratch>|")" >>"$report"
  elif grep -Iq . "$1" 2>/dev/null && grep -Iq . "$2" 2>/dev/null || [ ! -s "$1" ] || [ ! -s "$2" ]; then
    diff -u --label "old/$3" --label "new/$3" "$1" "$2" | head -n 40 >>"$report" || true
  else
    cmp "$1" "$2" >>"$report" 2>&1 || true
    case $3 in
      *.sqlite)
        if command -v sqlite3 >/dev/null 2>&1; then
          sqlite3 "$1" .dump >"$work/old.dump" 2>&1 || true
          sqlite3 "$2" .dump >"$work/new.dump" 2>&1 || true
          diff "$work/old.dump" "$work/new.dump" | cut -c 1-300 | head -n 20 >>"$report" || true
        fi ;;
    esac
  fi
}

# Each step's stdout, stderr and exit code, in the battery's order.
step_differences=0 steps=0
: >"$work/differing.txt"
for a in "$work"/old/log/*; do
  f=${a##*/}
  b="$work/new/log/$f"
  case $f in *.rc) steps=$((steps + 1)) ;; esac
  cmp -s "$a" "$b" && continue
  step_differences=$((step_differences + 1))
  echo "$f" >>"$work/differing.txt"
  case $f in
    *.rc) printf '=== %s: exit code %s, now %s\n' "$f" "$(cat "$a")" "$(cat "$b" 2>/dev/null || echo none)" >>"$report" ;;
    *) show_difference "$a" "$b" "$f" ;;
  esac
  sed 's/^/    command: /' "$work/old/commands/${f%.*}" >>"$report"
done

# The files each side's battery wrote: the same names, types and contents. Links compare by their
# target, with the scratch folder's own path (which fmloc align's absolute links contain) replaced.
listing() {
  (cd "$1" && find . -mindepth 1 \( -type l -printf 'l %p\n' \) -o \( -type f -printf 'f %p\n' \) -o -printf 'd %p\n' | sort)
}
listing "$work/old/run" >"$work/old.files"
listing "$work/new/run" >"$work/new.files"
file_differences=0 files=0
if ! cmp -s "$work/old.files" "$work/new.files"; then
  file_differences=$((file_differences + 1))
  echo "(the lists of files written)" >>"$work/differing.txt"
  echo "=== the files written differ (< old only, > new only)" >>"$report"
  diff "$work/old.files" "$work/new.files" | grep '^[<>]' | head -n 40 >>"$report" || true
fi
while read -r type path; do
  [ "$type" != d ] || continue
  a="$work/old/run/$path" b="$work/new/run/$path"
  [ -e "$b" ] || [ -L "$b" ] || continue
  files=$((files + 1))
  if [ "$type" = l ]; then
    [ "$(readlink "$a" | sed "s|$work/old/run|<scratch>|")" != "$(readlink "$b" | sed "s|$work/new/run|<scratch>|")" ] ||
      continue
  else
    ! cmp -s "$a" "$b" || continue
  fi
  file_differences=$((file_differences + 1))
  echo "${path#./}" >>"$work/differing.txt"
  show_difference "$a" "$b" "${path#./}"
done <"$work/old.files"

helps=0 help_differences=0
: >"$work/help.txt"
for a in "$work"/old/help/*; do
  helps=$((helps + 1))
  b="$work/new/help/${a##*/}"
  if ! cmp -s "$a" "$b"; then
    help_differences=$((help_differences + 1))
    h=${a##*/}
    h=$(printf '%s' "${h%.txt}" | tr _ ' ')
    diff -u --label "old: $h" --label "new: $h" "$a" "$b" >>"$work/help.txt" || true
  fi
done

cat "$work/old/unexpected.txt" "$work/new/unexpected.txt" 2>/dev/null | sort -u | head -n 10 || true

if [ "$help_differences" -gt 0 ]; then
  echo "help texts: $help_differences of $helps differ (allowed, not a failure):"
  head -n 200 "$work/help.txt"
fi
echo "battery: $((middle - start)) s with $old, $((end - middle)) s with $new"
if [ $((step_differences + file_differences)) -gt 0 ]; then
  {
    echo "DIFFERENT: $step_differences outputs of the $steps commands (stdout, stderr, exit code) and" \
      "$file_differences of their $files files differ:"
    head -n 60 "$work/differing.txt" | sed 's/^/  /'
    [ "$(wc -l <"$work/differing.txt")" -le 60 ] || echo "  ..."
    echo "the first differences:"
    head -n 150 "$report"
  } >&2
  exit 1
fi
echo "identical: $steps commands (stdout, stderr, exit code) and $files files; help texts: $((helps - help_differences)) of $helps identical"

#!/bin/sh
# Checks that two fmloc executables (before and after a change to map building) build the same maps:
# byte-identical `map export` and the same stored local features and room labels, for a build with
# local features, one without, one of uneven batches (--batch-size 3), one that adds the local
# features to a map built without them, and one resumed after it was stopped at every third frame.
# usage: scripts/compare-map-builds.sh OLD_FMLOC NEW_FMLOC SEQUENCE MODEL
set -eu
[ $# -eq 4 ] || { echo "usage: $0 OLD_FMLOC NEW_FMLOC SEQUENCE MODEL" >&2; exit 2; }
old=$1 new=$2 sequence=$3 model=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# build EXE MAP ARGS...: one map build, quiet
build() {
  exe=$1 map=$2
  shift 2
  "$exe" map build --model "$model" --sequence "$sequence" --out "$map" "$@" 2>"$work/log" ||
    { cat "$work/log" >&2; return 1; }
}

# contents EXE MAP OUT: what the two maps must share
contents() {
  "$1" map export "$2" --out "$3"
  sqlite3 "$2" "SELECT name, extractor, hex(features) FROM local_features ORDER BY name;" >>"$3"
  sqlite3 "$2" "SELECT text, hex(embedding) FROM room_labels ORDER BY text;" >>"$3"
}

# variant NAME STEPS...: each step is one build's arguments, run in order on one map per executable;
# a step starting with "kill:" is killed after 2 seconds (and may have finished by then)
variant() {
  name=$1
  shift
  for side in old new; do
    eval exe=\$$side
    map="$work/$name-$side.sqlite"
    for step in "$@"; do
      case $step in
        kill:*)
          # shellcheck disable=SC2086  # a step is a list of arguments
          timeout -s KILL 2 "$exe" map build --model "$model" --sequence "$sequence" --out "$map" ${step#kill:} \
            2>/dev/null || true ;;
        *)
          # shellcheck disable=SC2086
          build "$exe" "$map" $step ;;
      esac
    done
    contents "$exe" "$map" "$work/$name-$side.txt"
  done
  if cmp -s "$work/$name-old.txt" "$work/$name-new.txt"; then
    echo "same: $name ($(wc -l <"$work/$name-new.txt") lines)"
  else
    echo "DIFFERENT: $name" >&2
    diff "$work/$name-old.txt" "$work/$name-new.txt" | head -20 >&2
    exit 1
  fi
}

variant local-features ""
variant no-local-features "--no-local-features"
variant uneven-batches "--batch-size 3"
variant features-later "--no-local-features" ""
variant killed "kill:--batch-size 3" "--batch-size 3"

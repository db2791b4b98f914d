#!/usr/bin/env bash
# Runs the scenes of scenes.py with the braidmesh binary of two revisions and compares the
# results (compare.py): `scripts/compare-revisions/run.sh OLD [NEW]` (NEW defaults to the
# work tree as it is). Each revision is built with `cargo build` (the dev profile) in a
# worktree of its own under $OUT (default /tmp/braidmesh-compare); the results go to
# $OUT/OLD and $OUT/NEW. Not part of CI: a check to run when the solver's core changes.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(git -C "$here" rev-parse --show-toplevel)"
old="$1"; new="${2:-}"
out="${OUT:-/tmp/braidmesh-compare}"
mkdir -p "$out"
python3 "$here/scenes.py" "$out/scenes" >/dev/null

binary_of() {  # rev -> path of its dev binary
  local rev="$1" tree
  if [ -z "$rev" ]; then tree="$repo"; else
    tree="$out/tree-$rev"
    [ -d "$tree" ] || git -C "$repo" worktree add --detach "$tree" "$rev" >/dev/null
  fi
  (cd "$tree" && cargo build --quiet --bin braidmesh) >&2
  echo "$tree/target/debug/braidmesh"
}

run_all() {  # binary, results folder
  local bin="$1" dir="$2"
  rm -rf "$dir"; mkdir -p "$dir"
  for scene in "$out"/scenes/*.toml; do
    name="$(basename "$scene" .toml)"
    start=$(date +%s%N)
    if "$bin" run "$scene" --out "$dir/$name" >"$dir/$name.log" 2>&1; then status=0; else status=$?; fi
    echo "$name exit $status $(( ($(date +%s%N) - start) / 1000000 )) ms"
  done
}

old_bin="$(binary_of "$old")"; new_bin="$(binary_of "$new")"
echo "== $old"; run_all "$old_bin" "$out/old"
echo "== ${new:-work tree}"; run_all "$new_bin" "$out/new"
python3 "$here/compare.py" "$out/old" "$out/new" 1e-9

# Sourced by the bench scripts that measure another commit beside this checkout:
#   export_rev DIR REV      git archive REV into DIR (created); DIR/numba_cache is its cache
#   run_at DIR CMD ARGS...  CMD with that commit's sources on PYTHONPATH and its numba cache,
#                           run from DIR (CMD is e.g. "$PY" docs/bench/step_breakdown.py ...)
#   sango_at DIR ARGS...    that commit's `sango ARGS...`
export_rev() {
  mkdir -p "$1"
  git archive "$2" | tar -x -C "$1"
}
run_at() {
  local dir="$1"; shift
  (cd "$dir" && PYTHONPATH="$dir/sango_sim:$dir/sango_grouping:$dir/sango_policy:$dir/sango_msgs_py:$dir/ros_ws/src/sango_tools" \
    NUMBA_CACHE_DIR="$dir/numba_cache" "$@")
}
sango_at() {
  local dir="$1"; shift
  run_at "$dir" "$PY" -c "import sys; from sango_tools.cli.main import main; sys.exit(main())" "$@"
}

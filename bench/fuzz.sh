#!/usr/bin/env bash
# Runs every fuzz target (libFuzzer, fuzz/; and the Python source-parser property test) for a
# time or a number of executions; prints executions, crashes, corpus size and time per target
# and writes out/reliability/fuzz.json. Usage: bench/fuzz.sh [SECONDS | --runs N] [TARGET...]
#   FUZZ_PARALLEL=N  run N targets at once (default 1); each is one process under nice -n 10
#   FUZZ_EXAMPLES=N  examples of the hypothesis test (default: the --runs count, capped 200000)
#   FUZZ_SOURCE=campaign  the source target through bench/fuzz_source.py instead of pytest:
#                    the same property, the --runs count uncapped (FUZZ_INSTANCE applies too)
#   FUZZ_MAX_SECONDS=S  with --runs: stop a target after S seconds even if N is not reached
#   FUZZ_ACCUMULATE=1   add this run's figures to the target's previous ones (see below)
#   FUZZ_INSTANCE=K  a second (third...) process on the same target and corpus at the same
#                    time, e.g. one per core: its own log (out/fuzz/<target>-K.log) and crash
#                    files (prefix iK-); with FUZZ_ACCUMULATE each adds its own figures
# The grown corpus is kept in out/fuzz/corpus/<target> (seeded from fuzz/corpus/<target>),
# crashing inputs land in out/fuzz/artifacts/<target>/: see docs/fuzzing.md to turn one into
# a regression test.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=time
amount=60
if [ $# -gt 0 ] && [ "$1" = "--runs" ]; then
  mode=runs
  amount=${2:?--runs needs a count}
  shift 2
elif [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then
  amount=$1
  shift
fi
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(firmware table store scene source)
PARALLEL=${FUZZ_PARALLEL:-1}

declare -A MAXLEN=([firmware]=4096 [table]=13300 [store]=16384 [scene]=8192)

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "${JOBS:-2}" >/dev/null
BIN=build/fuzz/fuzz
RES=out/fuzz/results
mkdir -p "$RES" out/reliability
# Others' figures are kept; with FUZZ_ACCUMULATE=1 a target's new run adds to its previous
# one (a campaign in several runs, e.g. resumed after a fix): execs, crashes and seconds sum.
if [ -z "${FUZZ_ACCUMULATE:-}" ]; then
  for t in "${targets[@]}"; do rm -f "$RES/$t.json"; done
fi
accumulate() { # accumulate FILE JSON-LINE: write the line, added to FILE's figures if kept
  # (under a lock: instances of one target may finish at the same moment)
  exec 9>"$1.lock"
  flock 9
  if [ -n "${FUZZ_ACCUMULATE:-}" ] && [ -f "$1" ]; then
    .venv/bin/python - "$1" "$2" <<'PY'
import json, sys
old, new = json.load(open(sys.argv[1])), json.loads(sys.argv[2])
for k in ("execs", "crashes", "seconds"):
    new[k] = round(old[k] + new[k], 1) if k == "seconds" else old[k] + new[k]
open(sys.argv[1], "w").write(json.dumps(new) + "\n")
PY
  else
    echo "$2" >"$1"
  fi
  flock -u 9
}

run_libfuzzer() { # run_libfuzzer TARGET: one fuzzer, its figures into $RES/TARGET.json
  local inst=${FUZZ_INSTANCE:-}
  local t=$1 work=out/fuzz/corpus/$1 art=out/fuzz/artifacts/$1 log=out/fuzz/$1${inst:+-$inst}.log
  local pfx=${inst:+i$inst-} limit dict=() t0 t1 execs crashes corpus
  mkdir -p "$work" "$art"
  cp -n fuzz/corpus/"$t"/* "$work"/ 2>/dev/null || true
  [ -f fuzz/dict/"$t".dict ] && dict=(-dict=fuzz/dict/"$t".dict)
  if [ "$mode" = runs ]; then limit=(-runs="$amount"); else limit=(-max_total_time="$amount"); fi
  [ -n "${FUZZ_MAX_SECONDS:-}" ] && limit+=(-max_total_time="$FUZZ_MAX_SECONDS")
  local before
  # Crashes only: libFuzzer also writes slow-unit-* files (a unit slower than 10 s of wall time,
  # which on a loaded machine says more about the machine than about the input).
  before=$(find "$art" -type f \( -name "${pfx}crash-*" -o -name "${pfx}leak-*" \
    -o -name "${pfx}timeout-*" -o -name "${pfx}oom-*" \) | wc -l)
  t0=$(date +%s.%N)
  # -timeout: a unit slower than 60 s is reported (the targets bound their own work, see
  # fuzz_common.h); libFuzzer stops at the first crash, which is then counted below.
  nice -n 10 "$BIN/fuzz_$t" "${limit[@]}" "${dict[@]}" -max_len="${MAXLEN[$t]}" -timeout=60 \
    -print_final_stats=1 -artifact_prefix="$art/$pfx" "$work" >"$log" 2>&1 || true
  t1=$(date +%s.%N)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashes=$(($(find "$art" -type f \( -name "${pfx}crash-*" -o -name "${pfx}leak-*" \
    -o -name "${pfx}timeout-*" -o -name "${pfx}oom-*" \) | wc -l) - before))
  corpus=$(find "$work" -type f | wc -l)
  accumulate "$RES/$t.json" "$(printf '{"name": "%s", "execs": %s, "crashes": %s, "seconds": %.1f, "corpus": %s}' \
    "$t" "${execs:-0}" "$crashes" "$(awk "BEGIN {print $t1 - $t0}")" "$corpus")"
}

run_hypothesis() { # the compiler's source parser: tests/python/test_source_fuzz.py's property
  # under pytest (its test engine), or with FUZZ_SOURCE=campaign through bench/fuzz_source.py
  # (the same strategy and oracle, millions of examples in constant memory)
  local inst=${FUZZ_INSTANCE:-} n log t0 t1 rc=0 execs secs
  log=out/fuzz/source${inst:+-$inst}.log
  t0=$(date +%s.%N)
  if [ "${FUZZ_SOURCE:-pytest}" = campaign ]; then
    if [ "$mode" = runs ]; then n=$amount secs=${FUZZ_MAX_SECONDS:-0}; else n=1000000000 secs=$amount; fi
    nice -n 10 .venv/bin/python bench/fuzz_source.py --examples "$n" --seconds "$secs" >"$log" 2>&1 ||
      rc=$?
  else
    if [ "$mode" = runs ]; then n=$((amount < 200000 ? amount : 200000)); else n=200000; fi
    n=${FUZZ_EXAMPLES:-$n}
    SMA_FUZZ_EXAMPLES=$n SMA_FUZZ_SECONDS=$([ "$mode" = time ] && echo "$amount" || echo 0) \
      nice -n 10 .venv/bin/python -m pytest -q -s tests/python/test_source_fuzz.py >"$log" 2>&1 ||
      rc=$?
  fi
  t1=$(date +%s.%N)
  execs=$(sed -n 's/.*source fuzz: \([0-9]*\) examples.*/\1/p' "$log" | awk '{s += $1} END {print s + 0}')
  accumulate "$RES/source.json" "$(printf '{"name": "source", "execs": %s, "crashes": %s, "seconds": %.1f, "corpus": %s}' \
    "$execs" "$([ $rc -eq 0 ] && echo 0 || echo 1)" "$(awk "BEGIN {print $t1 - $t0}")" 0)"
}

running=0
for t in "${targets[@]}"; do
  if [ "$t" = source ]; then run_hypothesis & else run_libfuzzer "$t" & fi
  running=$((running + 1))
  if [ "$running" -ge "$PARALLEL" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

printf '%-10s %12s %8s %9s %8s\n' target execs crashes seconds corpus
{
  echo '{"targets": ['
  first=1
  for t in firmware table store scene source; do
    f=$RES/$t.json
    [ -f "$f" ] || continue
    [ $first -eq 1 ] || echo ','
    first=0
    tr -d '\n' <"$f"
  done
  echo ']}'
} >out/reliability/fuzz.json
.venv/bin/python - <<'EOF'
import json
for t in json.load(open("out/reliability/fuzz.json"))["targets"]:
    print(f"{t['name']:<10} {t['execs']:>12} {t['crashes']:>8} {t['seconds']:>9.1f} {t['corpus']:>8}")
EOF
echo "wrote out/reliability/fuzz.json"

#!/usr/bin/env bash
# fsmc-batch in slices: a campaign run as 3 slices (--shard K/N, in separate processes) and joined
# with --merge writes runs.csv, summary.csv and summary.md byte for byte as the unsharded run; the
# progress line appears on a terminal (script(1) gives it one), never in a pipe or a file unless
# asked for with --progress always; the merge's refusals are one error line each.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
batch="$CLI_BIN/fsmc-batch"
grid=(--seeds 4 --controller fsmc --controller smc --noise-dbw 1 --no-noise --mismatch 0.3 --jxz 0.001)

"$batch" -q "${grid[@]}" --out "$tmp/all" --threads 2 2>"$tmp/all.err" || fail "unsharded run"
[ -s "$tmp/all.err" ] && fail "unsharded run, stderr not a terminal: expected no progress, got: $(head -c 200 "$tmp/all.err")" || ok
for k in 1 2 3; do
  "$batch" -q "${grid[@]}" --shard "$k/3" --out "$tmp/part$k" --threads 1 || fail "shard $k/3"
done
[ "$(($(wc -l <"$tmp/part1/runs.csv") + $(wc -l <"$tmp/part2/runs.csv") + $(wc -l <"$tmp/part3/runs.csv")))" = 19 ] \
  && ok || fail "the slices hold 16 runs and 3 headers"
[ ! -e "$tmp/part1/summary.csv" ] && ok || fail "a slice writes no summary of its own"
"$batch" -q --merge "$tmp/part2" "$tmp/part3" "$tmp/part1" --out "$tmp/merged" || fail "merge"
for f in runs.csv summary.csv summary.md; do
  cmp -s "$tmp/all/$f" "$tmp/merged/$f" && ok || fail "merged $f differs from the unsharded run's"
done
[ "$(wc -l <"$tmp/merged/runs.csv")" = 17 ] && ok || fail "merged runs.csv: 16 runs"
"$batch" --merge "$tmp/part1" "$tmp/part2" "$tmp/part3" --out "$tmp/merged2" >"$tmp/merge.out" || fail "merge with table"
grep -q "16 runs merged" "$tmp/merge.out" && grep -q "| fsmc | off |" "$tmp/merge.out" && ok || fail "merge prints its table"

# Progress: on a terminal (script gives the program one), with --progress always in a file, never with never.
script -qec "'$batch' -q ${grid[*]} --out '$tmp/tty' --threads 1" /dev/null >"$tmp/tty.log" </dev/null || fail "run on a terminal"
grep -q "fsmc-batch: 16/16 runs, .* runs/s, done in" "$tmp/tty.log" && ok || fail "no progress on a terminal: $(head -c 300 "$tmp/tty.log")"
grep -q $'\r' "$tmp/tty.log" && ok || fail "the terminal's progress line is not redrawn in place"
cmp -s "$tmp/all/runs.csv" "$tmp/tty/runs.csv" && ok || fail "the run on a terminal differs"
script -qec "'$batch' -q ${grid[*]} --out '$tmp/tty2' --progress never" /dev/null >"$tmp/tty2.log" </dev/null || fail "--progress never"
[ ! -s "$tmp/tty2.log" ] && ok || fail "--progress never on a terminal printed: $(head -c 200 "$tmp/tty2.log")"
"$batch" -q "${grid[@]}" --out "$tmp/always" --progress always 2>"$tmp/always.err" || fail "--progress always"
tail -1 "$tmp/always.err" | grep -q "^fsmc-batch: 16/16 runs, .* runs/s, done in [0-9]* s$" && ! grep -q $'\r' "$tmp/always.err" \
  && ok || fail "--progress always in a file: $(cat "$tmp/always.err")"

# Refusals.
expect_error fsmc-batch "shard not K/N"        "'3' is not K/N"        --out "$tmp/x" --shard 3
expect_error fsmc-batch "shard beyond N"       "'4/3' is not K/N"      --out "$tmp/x" --shard 4/3
expect_error fsmc-batch "shard zero"           "'0/2' is not K/N"      --out "$tmp/x" --shard 0/2
expect_error fsmc-batch "merge and a grid"     "excludes"              --out "$tmp/x" --merge "$tmp/part1" --seeds 3
expect_error fsmc-batch "merge and a shard"    "excludes"              --out "$tmp/x" --merge "$tmp/part1" --shard 1/2
expect_error fsmc-batch "merge, a slice short" "has 3 shards; 2 folders given" --out "$tmp/x" --merge "$tmp/part1" "$tmp/part2"
expect_error fsmc-batch "merge, one twice"     "are both shard 2/3"    --out "$tmp/x" --merge "$tmp/part1" "$tmp/part2" "$tmp/part2"
expect_error fsmc-batch "merge, not a slice"   "is it a folder written by fsmc-batch --shard" --out "$tmp/x" --merge "$tmp/part1" "$tmp/all" "$tmp/part3"
"$batch" -q "${grid[@]}" --success-by 6 --shard 2/3 --out "$tmp/other2" || fail "other campaign's slice"
expect_error fsmc-batch "merge, other campaign" "is a slice of another campaign" --out "$tmp/x" --merge "$tmp/part1" "$tmp/other2" "$tmp/part3"
cp -r "$tmp/part3" "$tmp/cut3"
sed -i '$d' "$tmp/cut3/runs.csv"
expect_error fsmc-batch "merge, a lost row"    "has 4 runs; shard 3/3 has 5" --out "$tmp/x" --merge "$tmp/part1" "$tmp/part2" "$tmp/cut3"
[ ! -e "$tmp/x" ] && ok || fail "a refused merge left $tmp/x"
cli_summary

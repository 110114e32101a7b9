#!/usr/bin/env bash
# fsmc-tune end to end: a small budget tunes the paper's SMC so that it settles; the written
# config.json runs unchanged in fsmc-sil and settles there too; tune.json and history.csv say what
# was done; the progress line appears only on a terminal; bad input is one error line.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
tune="$CLI_BIN/fsmc-tune"
sil="$CLI_BIN/fsmc-sil"
small=(--controller smc --budget 12 --train-seeds 1 --eval-seeds 2 --mismatch 0.3)
tiny=(--controller smc --budget 3 --train-seeds 1 --eval-seeds 1 --mismatch 0.3)

"$tune" "${small[@]}" --out "$tmp/smc" --threads 2 >"$tmp/smc.out" 2>"$tmp/smc.err" || fail "fsmc-tune smc: $(cat "$tmp/smc.err")"
[ -s "$tmp/smc.err" ] && fail "stderr not a terminal: expected no progress, got $(head -c 200 "$tmp/smc.err")" || ok
grep -q "^fsmc-tune: smc, 12 evaluations (MAXEVAL_REACHED, NLopt sbplx)" "$tmp/smc.out" && ok || fail "summary line: $(head -1 "$tmp/smc.out")"
[ "$(wc -l <"$tmp/smc/history.csv")" = 13 ] && ok || fail "history.csv: a header and 12 evaluations"
head -1 "$tmp/smc/history.csv" | grep -q '^evaluation,cost,"eta_const (all axes)","epsilon (all axes)","delta"$' && ok \
  || fail "history.csv header: $(head -1 "$tmp/smc/history.csv")"
read -r eta0 eta1 tc0 tc1 ec0 ec1 < <(python3 -c "import json,sys; t=json.load(open(sys.argv[1]))
p=t['parameters'][0]; print(p['initial'], p['tuned'], t['training_cost']['initial'], t['training_cost']['tuned'], t['held_out_cost']['initial'], t['held_out_cost']['tuned'])" "$tmp/smc/tune.json")
python3 -c "import sys; e0,e1,a,b,c,d=map(float,sys.argv[1:]); sys.exit(0 if abs(e0-0.05)<1e-12 and e1>0.05 and b<a/2 and d<c/2 else 1)" \
  "$eta0" "$eta1" "$tc0" "$tc1" "$ec0" "$ec1" && ok || fail "tune.json: eta $eta0 -> $eta1, training $tc0 -> $tc1, held out $ec0 -> $ec1"
# The tuned configuration runs unchanged in fsmc-sil and settles every axis (the paper's SMC never settles psi).
"$sil" -q --config "$tmp/smc/config.json" --out "$tmp/sil" || fail "fsmc-sil --config tuned config.json"
python3 -c "import json,sys; s=json.load(open(sys.argv[1])); sys.exit(0 if s['controller']=='smc' and all(s['axes'][a]['settled'] for a in ('phi','theta','psi')) else 1)" \
  "$tmp/sil/summary.json" && ok || fail "the tuned SMC does not settle in fsmc-sil"
"$sil" -q --controller smc --out "$tmp/paper" || fail "fsmc-sil paper smc"
python3 -c "import json,sys; s=json.load(open(sys.argv[1])); sys.exit(0 if not s['axes']['psi']['settled'] else 1)" \
  "$tmp/paper/summary.json" && ok || fail "the paper's SMC settles psi (the comparison above is void)"
# The same inputs give the same tuning.
"$tune" "${small[@]}" --out "$tmp/smc2" --threads 1 -q || fail "second tuning"
cmp -s "$tmp/smc/history.csv" "$tmp/smc2/history.csv" && cmp -s "$tmp/smc/config.json" "$tmp/smc2/config.json" && ok \
  || fail "tuning is not deterministic"
# Progress on a terminal.
script -qec "'$tune' ${tiny[*]} --out '$tmp/tty' -q" /dev/null >"$tmp/tty.log" </dev/null || fail "on a terminal"
grep -q "fsmc-tune: 3/3 evaluations, .* evaluations/s, done in" "$tmp/tty.log" && ok || fail "no progress on a terminal: $(head -c 300 "$tmp/tty.log")"

expect_error fsmc-tune "no output folder"    "--out"                --budget 2
expect_error fsmc-tune "unknown controller"  "--controller"         --out "$tmp/x" --controller lqr
expect_error fsmc-tune "bad algorithm"       "--algorithm"          --out "$tmp/x" --algorithm simplex
expect_error fsmc-tune "zero budget"         "0 is outside"         --out "$tmp/x" --budget 0
expect_error fsmc-tune "non-numeric budget"  "'many' is not a whole number" --out "$tmp/x" --budget many
expect_error fsmc-tune "negative weight"     "--weight-rms"         --out "$tmp/x" --weight-rms -1
expect_error fsmc-tune "seeds overlap"       "overlap the training seeds" --out "$tmp/x" --train-seeds 10 --eval-first-seed 5
expect_error fsmc-tune "missing config"      "nope.json"            --out "$tmp/x" --config "$tmp/nope.json"
[ ! -e "$tmp/x" ] && ok || fail "a refused tuning left $tmp/x"
cli_summary

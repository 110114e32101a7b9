#!/usr/bin/env bash
# tools/plot_paper.py on two short real runs: every figure and the report are written, the report's
# table carries the runs' numbers, and a missing input is one error line with exit 2.
set -u
sil="$1"; src="$2"
py=/usr/bin/python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
check() { if eval "$2"; then passes=$((passes + 1)); else fails=$((fails + 1)); echo "FAIL: $1"; fi; }

# 3 s: phi settles at 1.46 s, and must then be seen inside its band for 1 s (metrics.hpp kSettleHold)
"$sil" -q --duration 3 --controller fsmc --out "$tmp/fsmc"
"$sil" -q --duration 3 --controller smc --out "$tmp/smc"
"$py" "$src/tools/plot_paper.py" --fsmc "$tmp/fsmc" --smc "$tmp/smc" --out "$tmp/rep" >"$tmp/stdout" 2>"$tmp/stderr"
check "plot_paper exits 0" "[ $? -eq 0 ]"
for f in fig4_angles fig5_rates fig6_sliding_surfaces fig7_fsmc_moments fig8_smc_moments \
         fig9_fuzzy_eta fig10_noise compare_fsmc_smc; do
  check "$f.png written" "[ -s '$tmp/rep/figures/$f.png' ] && head -c 8 '$tmp/rep/figures/$f.png' | grep -q PNG"
done
# The FSMC phi settling time of the run must appear, to 4 significant digits, in the report.
settle=$("$py" -c "import json,sys; print('%.4g' % json.load(open(sys.argv[1]))['axes']['phi']['settling_time_s'])" "$tmp/fsmc/summary.json")
check "report carries the FSMC phi settling time ($settle)" "grep -q '| FSMC | φ (l) | 0.3 | $settle |' '$tmp/rep/report.md'"
check "stdout carries the table" "grep -q 'FSMC' '$tmp/stdout'"

"$py" "$src/tools/plot_paper.py" --fsmc "$tmp/nope" --smc "$tmp/smc" --out "$tmp/rep2" >/dev/null 2>"$tmp/err"
rc=$?
check "missing run folder: exit 2, one line" "[ $rc -eq 2 ] && [ \$(wc -l <'$tmp/err') -eq 1 ] && grep -q '^plot_paper: error:' '$tmp/err'"

echo "$passes passed, $fails failed"
[ "$fails" -eq 0 ]

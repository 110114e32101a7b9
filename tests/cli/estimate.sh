#!/usr/bin/env bash
# tests/cli/estimate.sh BIN_DIR SOURCE_DIR (CTest tools.estimate): tools/estimate --quick on the
# built programs (--bin: nothing is built). The frame-free error of an estimate (tilt of the thrust
# axis, heading about it) on known rotations; the report's tables carry the runs' own numbers
# (summary.json, fsmc-batch's summary.csv); with a build that flies sensors imu, the imu columns,
# the estimator's cases (the wrong start converges later than the aligned one) and the cut-off
# sweep; bad command lines are one error line and exit 2.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
src=$(cd "$2" && pwd) || { echo "FAIL: no source folder '$2'"; exit 2; }
py=/usr/bin/python3
tool="$src/tools/estimate"
check() { if eval "$2"; then ok "$1"; else fail "$1"; fi; }

# expect_line NEEDLE ARGS...: tools/estimate ARGS exits 2, one stderr line with NEEDLE, no stdout.
expect_line() {
  local needle=$1; shift
  timeout -k 2 20 "$py" "$tool" "$@" >"$tmp/out" 2>"$tmp/err" </dev/null
  local rc=$? why=""
  if [[ $rc -ne 2 ]]; then why="exit $rc, want 2"
  elif [[ $(wc -l <"$tmp/err") -ne 1 ]]; then why="$(wc -l <"$tmp/err") stderr lines"
  elif ! grep -q "^tools/estimate: error: " "$tmp/err"; then why="the line does not start 'tools/estimate: error: '"
  elif ! grep -qF -- "$needle" "$tmp/err"; then why="no '$needle' in the line"
  elif [[ -s $tmp/out ]]; then why="output on stdout"
  fi
  if [[ -z $why ]]; then ok "$*"; else fail "tools/estimate $*: $why"; sed 's/^/    stderr: /' "$tmp/err" | head -n 3; fi
}

# The error decomposition on rotations whose answer is known (degrees to 1e-9).
"$py" - "$tool" <<'EOF' >"$tmp/geom" 2>&1
import importlib.machinery, importlib.util, math, sys
loader = importlib.machinery.SourceFileLoader("est", sys.argv[1])
spec = importlib.util.spec_from_loader("est", loader); m = importlib.util.module_from_spec(spec); loader.exec_module(m)
d = math.radians
cases = [((0, 0, 0), (d(30), 0, 0), 30, 0), ((0, 0, 0), (0, 0, d(90)), 0, -90), ((0, 0, 0), (d(30), 0, d(90)), 30, -90),
         ((d(10), d(20), d(170)), (d(10), d(20), d(-170)), 0, -20), ((0, d(40), 0), (0, d(10), 0), 30, 0)]
for true, est, tilt, head in cases:
    t, h = m.tilt_heading_error(true, est)
    ok = abs(math.degrees(t) - tilt) < 1e-9 and abs(math.degrees(h) - head) < 1e-9
    print(("ok" if ok else "BAD"), true, est, math.degrees(t), math.degrees(h))
t, tl, hd = [0.0, 1.0, 2.0, 3.0], [0.5, 0.01, 0.001, 0.002], [0.0, 0.0, 0.0, 0.0]
print("ok" if m.convergence(t, tl, hd)[0] == 1.0 else "BAD convergence", m.convergence(t, tl, hd))
EOF
check "tilt/heading error and convergence on known rotations" "! grep -q BAD '$tmp/geom' && [ \$(grep -c '^ok' '$tmp/geom') -eq 6 ]"
[[ $fails -eq 0 ]] || sed 's/^/    /' "$tmp/geom"

# Bad command lines.
expect_line "--sensors: unknown 'truth'" --bin "$CLI_BIN" --sensors truth --out "$tmp/x"
expect_line "--laws: unknown 'lqr'" --bin "$CLI_BIN" --laws fsmc,lqr --out "$tmp/x"
expect_line "a cut-off is >= 0 Hz" --bin "$CLI_BIN" --cutoffs 20,-5 --out "$tmp/x"
expect_line "--seeds must be at least 1" --bin "$CLI_BIN" --seeds 0 --out "$tmp/x"
expect_line "invalid int value: 'many'" --bin "$CLI_BIN" --seeds many --out "$tmp/x"
expect_line "no fsmc-sil in" --bin "$tmp/nothing" --out "$tmp/x"
mkdir -p "$tmp/tune/fsmc"
expect_line "does not hold fsmc/, smc/ and pid/config.json" --bin "$CLI_BIN" --sensors state --tuned "$tmp/tune" --out "$tmp/x"

# Does this build fly sensors imu?
echo '{"sensors": "imu", "transport": "can", "actuators": "airframe"}' >"$tmp/imu.json"
if "$CLI_BIN/fsmc-sil" --config "$tmp/imu.json" --print-config >/dev/null 2>&1; then imu=1; sensors=state,ideal,imu; else imu=0; sensors=state; fi

timeout -k 2 120 "$py" "$tool" --quick --bin "$CLI_BIN" --sensors "$sensors" --threads 2 --out "$tmp/q" >"$tmp/out" 2>"$tmp/err" </dev/null
rc=$?
check "tools/estimate --quick --sensors $sensors exits 0 (rc $rc)" "[ $rc -eq 0 ]"
[[ $rc -eq 0 ]] || sed 's/^/    stderr: /' "$tmp/err" | head -n 5
check "estimate.md and estimate.json written" "[ -s '$tmp/q/estimate.md' ] && $py -c 'import json,sys; json.load(open(sys.argv[1]))' '$tmp/q/estimate.json'"
# The paper scenario's FSMC tilt settling on the truth, from its own summary.json, in the table.
for s in ${sensors//,/ }; do
  v=$("$py" -c "import json,sys; t=json.load(open(sys.argv[1]))['tilt']['settling_time_s']; print('never' if t is None else '%.2f' % t)" "$tmp/q/paper/fsmc-$s/summary.json" 2>/dev/null)
  case $s in state) text="state (truth)" ;; ideal) text="imu, ideal sensors" ;; *) text="imu, datasheet sensors" ;; esac
  check "paper table carries FSMC $s tilt settling ($v)" "[ -n '$v' ] && grep -qF '| FSMC | $text | $v / ' '$tmp/q/estimate.md'"
  # The 1 dBW cell's PID TV p50 from fsmc-batch's summary.csv, in the cell table.
  tv=$("$py" -c "import csv,sys; r=next(csv.DictReader(open(sys.argv[1]))); print('%.3g' % float(r['tv_p50']))" "$tmp/q/cells/pid-$s-disturbance_and_inertia/summary.csv" 2>/dev/null)
  check "cell table carries PID $s moment TV p50 ($tv)" "[ -n '$tv' ] && grep -E '^\| moment TV p50 \[N m\] \|' '$tmp/q/estimate.md' | grep -qF '| $tv |'"
done
if [[ $imu -eq 1 ]]; then
  check "imu - state columns" "grep -q 'FSMC imu - state' '$tmp/q/estimate.md'"
  for f in estimator_error gyro_cutoff; do
    check "figures/$f.png written" "[ -s '$tmp/q/figures/$f.png' ] && head -c 8 '$tmp/q/figures/$f.png' | grep -q PNG"
  done
  check "the wrong start converges later than the aligned start" "$py -c \"
import json,sys
e=json.load(open(sys.argv[1]))['estimator']
a,w=e['aligned']['converged_s'],e['wrong start']['converged_s']
sys.exit(0 if a is not None and (w is None or w > a + 0.1) else 1)\" '$tmp/q/estimate.json'"
  check "cut-off rows for 20 Hz and off" "grep -q '^| FSMC ([a-z]*) | 20 Hz |' '$tmp/q/estimate.md' && grep -q '^| FSMC ([a-z]*) | off |' '$tmp/q/estimate.md'"
fi
cli_summary

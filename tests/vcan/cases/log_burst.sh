#!/bin/sh
# tests/vcan/cases/log_burst.sh: "nothing lost". fsmc-log records a 10 s burst at the full frame
# rate of a 1 Mbit/s classic CAN bus, every frame carrying a sequence counter, and loses none; a
# SIGTERM or SIGINT in the middle of a burst leaves a complete, parseable log that holds a gap-free
# prefix of the sequence; a logger that does lose frames (frozen with SIGSTOP, its socket queue
# overflows) reports the kernel's drop count (SO_RXQ_OVFL) and exits 3; a write error (/dev/full)
# is one error line and a non-zero exit.
#
# The rate: an 8-byte standard data frame is 111 bits without stuffing (up to ~135 with worst-case
# stuffing), so a saturated 1 Mbit/s bus carries at most 1e6/111 = 9,009 frames/s (~7,400 with
# worst-case stuffing). vcan has no bit rate: vcan_burst (tests/vcan/vcan_burst.cpp) paces
# 9,000 frames/s on absolute 1 ms deadlines. The payload is a 64-bit little-endian counter from 0
# (the layout of cangen -D i; cangen itself cannot hold the rate here: its -g gaps are relative
# sleeps, ~750 frames/s for -g 0.111 under TCG).
#
# The log is checked three ways: vcan_burst check (the project's parser, CandumpReader: count,
# consecutive counters, 8 bytes, no torn last line), fsmc-log --decode (frame count), and can-utils'
# log2asc (a strict standard parser: it stops with status 1 on a malformed line).
#
# POSIX sh; run it through tests/vcan/run_case.sh. Last line "N passed, M failed"; exit 0 or 1.
set -u
pass=0; fail=0
ok()  { pass=$((pass + 1)); echo "ok: $*"; }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
work=$(mktemp -d "${TMPDIR:-/tmp}/vcan-burst.XXXXXX") || exit 1
trap 'rm -rf "$work"' EXIT

RATE=9000          # frames/s: 1 Mbit/s / 111 bits, rounded down
SECONDS_BURST=10
ID=7A5             # not a protocol ID: fsmc-log counts these as unknown and only logs them
TOTAL=$((RATE * SECONDS_BURST))

# now_cs: uptime in centiseconds (busybox date has no %N).
now_cs() { read -r up _ </proc/uptime; echo "${up%.*}${up#*.}" | sed 's/^0*//;s/^$/0/'; }
case_t0=$(now_cs)

# wait_listeners IFACE N: until N CAN_RAW receivers are bound on IFACE (at most ~3 s).
wait_listeners() {
  i=0
  while [ "$i" -lt 60 ]; do
    if [ -r /proc/net/can/rcvlist_all ]; then
      [ "$(grep -c "^ *$1 " /proc/net/can/rcvlist_all)" -ge "$2" ] && return 0
    else
      sleep 0.5; return 0
    fi
    sleep 0.05
    i=$((i + 1))
  done
  return 1
}

# stop_and_time PID SIGNAL: send SIGNAL, wait for PID; sets rc and took_cs (signal to exit).
stop_and_time() {
  t=$(now_cs)
  kill "-$2" "$1"
  wait "$1"; rc=$?
  took_cs=$(($(now_cs) - t))
}

# log_checks NAME LOG MODE: the three parsers on LOG; MODE is "--count N" or "--prefix".
log_checks() {
  name=$1 log=$2; shift 2
  if vcan_burst check "$log" "$ID" "$@" >"$work/check.txt"; then ok "$name: $(cat "$work/check.txt")"
  else bad "$name: $(cat "$work/check.txt")"; fi
  lines=$(wc -l <"$log")
  if fsmc-log --decode "$log" >"$work/decode.txt" && grep -q "^fsmc-log: $lines frames, $lines of unknown IDs" "$work/decode.txt"; then
    ok "$name: fsmc-log --decode reads all $lines lines"
  else bad "$name: fsmc-log --decode does not read the $lines lines"; fi
  if log2asc -I "$log" -O "$work/log.asc" vcan0 2>"$work/asc.err"; then
    n=$(grep -c ' Rx ' "$work/log.asc")
    [ "$n" -eq "$lines" ] && ok "$name: log2asc converts all $n frames" || bad "$name: log2asc converted $n of $lines"
  else bad "$name: log2asc rejects the log: $(head -n 1 "$work/asc.err")"; fi
}

# --- 1. The full-rate burst: every frame logged.
fsmc-log --can vcan0 --out "$work/burst.log" >"$work/burst.sum" 2>"$work/burst.err" &
log_pid=$!
wait_listeners vcan0 1 || echo "note: fsmc-log not seen listening on vcan0"
t=$(now_cs)
vcan_burst send vcan0 "$RATE" "$SECONDS_BURST" "$ID" >"$work/send.txt" || bad "vcan_burst send failed"
send_cs=$(($(now_cs) - t))
echo "sender: $(cat "$work/send.txt")"
sleep 0.5
stop_and_time "$log_pid" TERM
[ "$rc" -eq 0 ] && ok "burst: fsmc-log exit 0 on SIGTERM after the burst" || bad "burst: fsmc-log exit $rc: $(cat "$work/burst.err")"
echo "fsmc-log: $(tr '\n' ' ' <"$work/burst.sum")"
drops=$(sed -n 's/.*socket drops (SO_RXQ_OVFL) \([0-9]*\).*/\1/p' "$work/burst.sum")
[ "${drops:-x}" = 0 ] && ok "burst: the socket dropped nothing (SO_RXQ_OVFL 0)" || bad "burst: socket drops '${drops:-not reported}'"
log_checks burst "$work/burst.log" --count "$TOTAL"
burst_cs=$(($(now_cs) - case_t0))

# --- 2. SIGTERM and SIGINT in the middle of a burst: two loggers on the same burst, one stopped
# by each signal; each log is complete and a gap-free prefix of the sequence. And a third logger
# that cannot keep up (frozen): the frames it loses are counted and reported.
fsmc-log --can vcan0 --out "$work/term.log" -q 2>"$work/term.err" &
term_pid=$!
fsmc-log --can vcan0 --out "$work/int.log" -q 2>"$work/int.err" &
int_pid=$!
# A third logger, frozen (SIGSTOP) for most of the burst, overflows its socket's receive queue:
# it must say so (exit 3, one line on stderr) and account for every frame: logged + dropped = sent.
fsmc-log --can vcan0 --out "$work/slow.log" >"$work/slow.sum" 2>"$work/slow.err" &
slow_pid=$!
wait_listeners vcan0 3 || echo "note: the three loggers not seen listening on vcan0"
vcan_burst send vcan0 "$RATE" 4 "$ID" >"$work/send2.txt" &
send_pid=$!
sleep 0.3
kill -STOP "$slow_pid"
sleep 1.2
stop_and_time "$term_pid" TERM
term_rc=$rc term_cs=$took_cs
sleep 1
stop_and_time "$int_pid" INT
int_rc=$rc int_cs=$took_cs
wait "$send_pid" || bad "vcan_burst send (signal burst) failed"
echo "sender: $(cat "$work/send2.txt")"
kill -CONT "$slow_pid"
sleep 0.5
stop_and_time "$slow_pid" TERM
slow_drops=$(sed -n 's/.*socket drops (SO_RXQ_OVFL) \([0-9]*\).*/\1/p' "$work/slow.sum")
slow_n=$(wc -l <"$work/slow.log")
echo "frozen logger: exit $rc, $slow_n frames logged, socket drops ${slow_drops:-?}; stderr: $(cat "$work/slow.err")"
if [ "$rc" -eq 3 ] && [ "${slow_drops:-0}" -gt 0 ] && [ "$(wc -l <"$work/slow.err")" -eq 1 ] &&
   grep -q "^fsmc-log: error: the kernel dropped $slow_drops frames on vcan0" "$work/slow.err"; then
  ok "overflow: fsmc-log reports the $slow_drops frames the kernel dropped (exit 3, one error line)"
else
  bad "overflow: exit $rc, drops '${slow_drops:-}', stderr: $(cat "$work/slow.err")"
fi
[ $((slow_n + ${slow_drops:-0})) -eq $((RATE * 4)) ] && ok "overflow: logged $slow_n + dropped ${slow_drops:-0} = sent $((RATE * 4))" \
  || bad "overflow: logged $slow_n + dropped ${slow_drops:-0} != sent $((RATE * 4))"
for s in term int; do
  eval "r=\$${s}_rc c=\$${s}_cs"
  S=$(echo "$s" | tr a-z A-Z)
  [ "$r" -eq 0 ] && ok "SIG$S: fsmc-log exit 0" || bad "SIG$S: fsmc-log exit $r: $(cat "$work/$s.err")"
  [ "$c" -le 200 ] && ok "SIG$S: fsmc-log exited $((c * 10)) ms after the signal" || bad "SIG$S: fsmc-log took $((c * 10)) ms to exit"
  n=$(wc -l <"$work/$s.log")
  [ "$n" -gt 0 ] && [ "$n" -lt $((RATE * 4)) ] && ok "SIG$S: mid-burst ($n of $((RATE * 4)) frames)" || bad "SIG$S: $n frames: not mid-burst"
  log_checks "SIG$S" "$work/$s.log" --prefix
done
[ "$(wc -l <"$work/term.log")" -lt "$(wc -l <"$work/int.log")" ] && ok "the SIGINT logger, stopped later, holds more" \
  || bad "the SIGTERM log is not shorter than the SIGINT one"

# --- 3. A write error: /dev/full as the log or the CSV is one error line and exit 1.
for which in out csv; do
  if [ "$which" = out ]; then set -- --out /dev/full; else set -- --out "$work/ok.log" --csv /dev/full; fi
  fsmc-log --can vcan0 "$@" -q 2>"$work/full.err" &
  full_pid=$!
  wait_listeners vcan0 1 || true
  vcan_burst send vcan0 "$RATE" 0.5 "$ID" >/dev/null
  sleep 0.2
  stop_and_time "$full_pid" TERM
  if [ "$rc" -ne 0 ] && [ "$(wc -l <"$work/full.err")" -eq 1 ] && grep -q '^fsmc-log: error: .*/dev/full.*No space left on device' "$work/full.err"; then
    ok "--$which /dev/full: exit $rc, '$(cat "$work/full.err")'"
  else
    bad "--$which /dev/full: exit $rc, stderr: $(cat "$work/full.err")"
  fi
done

total_cs=$(($(now_cs) - case_t0))
echo "figures: sent $TOTAL frames at $RATE frames/s in $((send_cs / 100)).$((send_cs % 100)) s (wall, in the VM), logged $(wc -l <"$work/burst.log"), socket drops ${drops:-?}; SIGTERM exit after $((term_cs * 10)) ms ($(wc -l <"$work/term.log") frames), SIGINT after $((int_cs * 10)) ms ($(wc -l <"$work/int.log") frames); frozen logger $slow_n logged + ${slow_drops:-?} dropped; part 1 took $((burst_cs / 100)) s, the case $((total_cs / 100)) s"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]

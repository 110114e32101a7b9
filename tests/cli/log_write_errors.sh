#!/usr/bin/env bash
# fsmc-log's write errors, on this host (no vcan needed): a CSV that cannot be written (disk full:
# /dev/full; a directory that does not exist) gives one clear error line naming the file and the
# reason, and exit status 1, never a silently truncated file. Both a small log (the error shows at
# the final flush) and one whose CSV outgrows the 1 MiB buffer (the error shows mid-run) are tried.
# The recording side (--can IF --out /dev/full) needs SocketCAN: tests/vcan/cases/log_burst.sh.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$(dirname "$1")"
log_tool="$CLI_BIN/fsmc-log"
CLI_VERBOSE=${CLI_VERBOSE-1}  # print every pass (set CLI_VERBOSE= to silence)

# log_error CASE NEEDLE ARGS...: fsmc-log ARGS exits 1 with exactly one line
# "fsmc-log: error: ...NEEDLE..." (and the rest of lib.sh's expect_error).
log_error() { expect_error --status 1 fsmc-log "$@"; }

# A small log (3 frames: a few hundred bytes of CSV) and a large one (40,000 frames of an unknown
# ID: ~1.3 MB of CSV, more than the 1 MiB stdio buffer).
printf '(0000000001.000000) vcan0 7A5#0000000000000000\n(0000000001.000111) vcan0 7A5#0100000000000000\n(0000000001.000222) vcan0 123#\n' >"$tmp/small.log"
awk 'BEGIN { for (i = 0; i < 40000; ++i) printf "(0000000001.%06d) vcan0 7A5#%02X00000000000000\n", i, i % 256 }' >"$tmp/large.log"

for log in small large; do
  log_error "$log log, disk full"      "cannot write CSV '/dev/full': No space left on device" --decode "$tmp/$log.log" --csv /dev/full
  log_error "$log log, disk full, -q"  "cannot write CSV '/dev/full': No space left on device" --decode "$tmp/$log.log" --csv /dev/full -q
done
log_error "CSV in a missing folder" "cannot open CSV '$tmp/no/such/dir/x.csv' for writing: No such file or directory" \
  --decode "$tmp/small.log" --csv "$tmp/no/such/dir/x.csv"

# The same logs to a writable CSV: exit 0, every frame decoded, the CSV complete.
if "$log_tool" --decode "$tmp/large.log" --csv "$tmp/large.csv" >"$tmp/out" 2>"$tmp/err" \
   && grep -q '^fsmc-log: 40000 frames, 40000 of unknown IDs' "$tmp/out" && [ ! -s "$tmp/err" ] \
   && [ "$(wc -l <"$tmp/large.csv")" -eq 40001 ] && [ "$(tail -c 1 "$tmp/large.csv" | od -An -c | tr -d ' ')" = '\n' ]; then
  ok "fsmc-log --decode large.log --csv large.csv: 40,000 rows, complete"
else
  fail "fsmc-log --decode to a writable CSV: $(cat "$tmp/out" "$tmp/err")"
fi

cli_summary

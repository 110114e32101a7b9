#!/usr/bin/env bash
# Integer options of every program: an option bound to an unsigned type (UINT in its --help)
# refuses a negative value and one beyond 64 bits with one error line naming the option and the
# value, exit 2 (CLI11 alone reads "--seed -1" as 18446744073709551615 and saturates
# 99999999999999999999); a value is read as decimal ("010" is 10, not octal 8; "0x10" is not a
# whole number), for signed options too; the largest uint64 seed goes through unchanged.
#
#   tests/cli/integer_options.sh BIN_DIR SOURCE_DIR
#
# The table `unsigned_options` lists every unsigned option, one "PROGRAM --OPTION" per line, and
# gets two cases each (-1, 2^64). The script reads every program's --help and fails when a UINT
# option is missing from the table (add it) or the table names one the program no longer has.
set -u
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
root=$(cd "$2" && pwd)
bin=$CLI_BIN

programs=(fsmc-sil fsmc-fc fsmc-plant fsmc-send fsmc-log fsmc-pil fsmc-batch fsmc-tune)
unsigned_options=(
  "fsmc-sil --seed"
  "fsmc-sil --fault-seed"
  "fsmc-sil --mavlink-sysid"
  "fsmc-sil --mavlink-local-port"
  "fsmc-fc --spin-us"
  "fsmc-fc --mavlink-sysid"
  "fsmc-fc --mavlink-local-port"
  "fsmc-plant --seed"
  "fsmc-plant --spin-us"
  "fsmc-pil --seed"
  "fsmc-batch --seeds"
  "fsmc-batch --first-seed"
  "fsmc-batch --threads"
  "fsmc-tune --budget"
  "fsmc-tune --train-seeds"
  "fsmc-tune --train-first-seed"
  "fsmc-tune --eval-seeds"
  "fsmc-tune --eval-first-seed"
  "fsmc-tune --threads"
  "fsmc-tune --starts"
)

# What the programs' --help say (CLI11: "  --seed UINT  ..." or "  -s,--seed UINT:in [0, 9]  ...").
found=()
for p in "${programs[@]}"; do
  if ! "$bin/$p" --help >"$tmp/help" 2>&1; then fail "$p --help (exit $?)"; continue; fi
  while read -r opt; do found+=("$p $opt"); done < <(
    sed -nE 's/^ +(-[A-Za-z0-9],)?(--[a-z0-9-]+) UINT([: ].*)?$/\2/p' "$tmp/help")
done
[ "${#found[@]}" -gt 0 ] || fail "no UINT option in any --help (has CLI11's help format changed?)"
for f in "${found[@]}"; do
  if printf '%s\n' "${unsigned_options[@]}" | grep -qxF -- "$f"; then ok "listed: $f"; else
    fail "$f is an unsigned option with no case: add it to unsigned_options in ${BASH_SOURCE[0]##*/}"; fi
done
for u in "${unsigned_options[@]}"; do
  if printf '%s\n' "${found[@]}" | grep -qxF -- "$u"; then ok "in --help: $u"; else
    fail "$u is in unsigned_options but not a UINT option of its --help"; fi
done

# Two cases per unsigned option: negative, and beyond 64 bits. The option alone: its check comes
# before any missing required option.
for u in "${unsigned_options[@]}"; do
  read -r p opt <<<"$u"
  expect_error --status 2 "$p" "$opt -1"     "$opt: -1 is "                     "$opt" -1
  expect_error --status 2 "$p" "$opt 2^64"   "$opt: 18446744073709551616 is "   "$opt" 18446744073709551616
done
# The messages themselves: an unbounded unsigned option, one with its own range, a narrower type.
expect_error --status 2 fsmc-sil   "negative seed"          "--seed: -1 is negative"       --seed -1
expect_error --status 2 fsmc-sil   "seed beyond 64 bits"    "--seed: 99999999999999999999 is outside [0, 18446744073709551615]" --seed 99999999999999999999
expect_error --status 2 fsmc-sil   "hexadecimal seed"       "--seed: '0x10' is not a whole number" --seed 0x10
expect_error --status 2 fsmc-sil   "fractional seed"        "--seed: '1.5' is not a whole number"  --seed 1.5
expect_error --status 2 fsmc-sil   "exponent seed"          "--seed: '1e3' is not a whole number"  --seed 1e3
expect_error --status 2 fsmc-batch "negative seeds (range)" "--seeds: -1 is outside [1, 100000]" --seeds -1
expect_error --status 2 fsmc-batch "seeds beyond 64 bits"   "--seeds: 18446744073709551616 is outside [1, 100000]" --seeds 18446744073709551616
expect_error --status 2 fsmc-batch "threads beyond 32 bits" "--threads: 4294967296 is too large for this option" --threads 4294967296
# Signed integer options: decimal only, range as before.
expect_error --status 2 fsmc-sil   "hexadecimal substeps"   "--substeps: '0x10' is not a whole number" --substeps 0x10
expect_error --status 2 fsmc-sil   "substeps beyond int"    "--substeps: 4294967296 is too large for this option" --substeps 4294967296
expect_error --status 2 fsmc-send  "counter 0x1"            "--counter: '0x1' is not a whole number" --print --counter 0x1 --arm

# Good values: read as written (print-config shows what would run).
printed() {  # printed WHAT JSON_NEEDLE ARGS...: fsmc-sil --print-config ARGS prints JSON_NEEDLE
  local what="$1" needle="$2"; shift 2
  if "$bin/fsmc-sil" --print-config "$@" >"$tmp/printed.json" 2>"$tmp/printed.err" && grep -qF -- "$needle" "$tmp/printed.json"; then
    ok "fsmc-sil / $what"; else fail "fsmc-sil / $what: no '$needle' in"; head -c 600 "$tmp/printed.json" "$tmp/printed.err"; fi
}
printed "largest seed"          '"seed": 18446744073709551615' --seed 18446744073709551615
printed "seed 010 is ten"       '"seed": 10,'                  --seed 010
printed "seed +7"               '"seed": 7,'                   --seed +7
printed "seed -0 is zero"       '"seed": 0,'                   --seed -0
printed "fault seed 08 is eight" '"seed": 8,'                  --transport can --fault-seed 08 --fault-loss MOMENT_CMD=0.1
printed "substeps 010 is ten"   '"substeps": 10'               --substeps 010
# fsmc-send --counter 010: counter 10 (not octal 8) in the frame's alive-counter nibble.
if a=$("$bin/fsmc-send" --print --counter 010 --arm 2>"$tmp/err") && b=$("$bin/fsmc-send" --print --counter 10 --arm 2>>"$tmp/err") \
   && [ -n "$a" ] && [ "$a" = "$b" ]; then ok "fsmc-send / --counter 010 is ten"; else
  fail "fsmc-send / --counter 010 is ten: '$a' vs '$b'"; cat "$tmp/err"; fi

# tools/bench-rt's counts and numbers: one error line before anything is built or run.
CLI_BIN=$root
expect_error --status 2 tools/bench-rt "negative runs"    "--runs"     --runs -1
expect_error --status 2 tools/bench-rt "runs not a count" "--runs"     --runs many
expect_error --status 2 tools/bench-rt "negative spin"    "--spin-us"  --spin-us -5
expect_error --status 2 tools/bench-rt "priority 0"       "--priority" --priority 0
expect_error --status 2 tools/bench-rt "negative duration" "--duration" --duration -1
cli_summary

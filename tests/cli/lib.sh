# Shared by the CLI test scripts (cli_errors.sh, can_tools.sh, fault_options.sh,
# log_write_errors.sh): a temporary folder, pass/fail counters and their summary, and the one
# checker for bad input. Source it from bash, then call cli_setup:
#
#   . "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
#   cli_setup BIN_DIR     # the folder holding the programs (fsmc-sil, fsmc-log, ...)
#
#   $tmp                  a fresh folder, removed when the script exits
#   ok [WHAT]             count a pass ("ok: WHAT" is printed if CLI_VERBOSE is set)
#   fail WHAT...          count a failure and print "FAIL: WHAT..."
#   expect_error [--status N] [--absent PATH]... TOOL CASE NEEDLE ARGS...
#                         run BIN_DIR/TOOL ARGS (stdin /dev/null, from $tmp so a core lands there,
#                         at most CLI_TIMEOUT s, default 10) and count one case "TOOL / CASE". It
#                         passes only if: the exit status is N (by default: any non-zero status);
#                         it did not hang (timeout: 124, or 137 after the kill) nor die of a signal
#                         (status >= 128); stderr is exactly one line, starting "TOOL: error: " and
#                         containing NEEDLE ("" for any message); there is no crash text (an
#                         uncaught exception, an abort, a sanitizer report); stdout is empty; no
#                         core was dumped; and no PATH given by --absent exists afterwards.
#                         ARGS that are paths must be absolute (the program runs in $tmp).
#   cli_result TOOL CASE WHY
#                         count case "TOOL / CASE": passed if WHY is empty, else failed (or, if
#                         CLI_KNOWN["TOOL/CASE"] is set, a known failure: XFAIL, not a failure; a
#                         known failure that passes is reported as XPASS). expect_error uses it.
#   cli_run TOOL ARGS...  run as expect_error does: into $tmp/out, $tmp/err and $rc
#   cli_summary           print "N passed, M failed" (and ", K known failures" if any are
#                         declared); its status is 0 only if nothing failed (end the script with it)
#
# The counters are $passes, $fails and $xfails.

cli_setup() {  # cli_setup BIN_DIR
  CLI_BIN=$(cd "$1" && pwd) || { echo "FAIL: no program folder '$1'"; exit 2; }
  tmp=$(mktemp -d) || exit 2
  trap 'rm -rf "$tmp"' EXIT
  passes=0; fails=0; xfails=0
  declare -gA CLI_KNOWN=()
}

ok() {  # ok [WHAT]
  passes=$((passes + 1))
  if [ -n "${CLI_VERBOSE:-}" ] && [ $# -gt 0 ]; then echo "ok: $*"; fi
  return 0
}

fail() {  # fail WHAT...
  fails=$((fails + 1))
  echo "FAIL: $*"
  return 0
}

cli_result() {  # cli_result TOOL CASE WHY; returns 1 on a (not known) failure
  local key="$1/$2" name="$1 / $2" why="$3"
  local known="${CLI_KNOWN[$key]:-}"
  if [ -z "$why" ]; then
    passes=$((passes + 1))
    if [ -n "$known" ]; then echo "XPASS: $name now passes: remove it from the known failures"; fi
  elif [ -n "$known" ]; then
    xfails=$((xfails + 1))
    echo "XFAIL: $name: $why (known: $known)"
  else
    fails=$((fails + 1))
    echo "FAIL: $name: $why"
    return 1
  fi
  return 0
}

cli_run() {  # cli_run TOOL ARGS...: into $tmp/out, $tmp/err, $rc; never longer than CLI_TIMEOUT (10) s
  local tool="$1"; shift
  (cd "$tmp" && exec timeout -k 2 "${CLI_TIMEOUT:-10}" "$CLI_BIN/$tool" "$@") >"$tmp/out" 2>"$tmp/err" </dev/null
  rc=$?
}

expect_error() {  # expect_error [--status N] [--absent PATH]... TOOL CASE NEEDLE ARGS...
  local want="" absent=()
  while [ $# -gt 0 ]; do
    case "$1" in
      --status) want="$2"; shift 2 ;;
      --absent) absent+=("$2"); shift 2 ;;
      *) break ;;
    esac
  done
  local tool="$1" what="$2" needle="$3"; shift 3
  rm -f "$tmp"/core*
  cli_run "$tool" "$@"
  local lines; lines=$(wc -l <"$tmp/err")
  local why="" p
  if [ "$rc" -eq 0 ]; then why="exit 0"
  elif [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then why="hung (killed after ${CLI_TIMEOUT:-10} s)"
  elif [ "$rc" -ge 128 ]; then why="killed by signal $((rc - 128))"
  elif [ -n "$want" ] && [ "$rc" -ne "$want" ]; then why="exit $rc, want $want"
  elif [ "$lines" -ne 1 ]; then why="$lines stderr lines"
  elif ! grep -q "^$tool: error: " "$tmp/err"; then why="line does not start '$tool: error: '"
  elif ! grep -qF -- "$needle" "$tmp/err"; then why="no '$needle' in the line"
  elif grep -qE "terminate called|what\(\)|Aborted|Sanitizer|runtime error:" "$tmp/err"; then why="crash text"
  elif [ -s "$tmp/out" ]; then why="output on stdout"
  elif ls "$tmp"/core* >/dev/null 2>&1; then why="core dumped"
  else
    for p in ${absent[@]+"${absent[@]}"}; do
      if [ -e "$p" ]; then why="left $p behind"; break; fi
    done
  fi
  if [ -z "$why" ] && [ -n "${CLI_VERBOSE:-}" ]; then echo "ok: $tool / $what: rc=$rc: $(cat "$tmp/err")"; fi
  if ! cli_result "$tool" "$what" "${why:+$why (rc=$rc)}"; then
    echo "    args: $*"
    head -c 2000 "$tmp/err" | sed 's/^/    stderr: /'
    head -c 500 "$tmp/out" | sed 's/^/    stdout: /'
    return 1
  fi
  return 0
}

cli_summary() {
  if [ "$xfails" -gt 0 ] || [ "${#CLI_KNOWN[@]}" -gt 0 ]; then
    echo "$passes passed, $fails failed, $xfails known failures"
  else
    echo "$passes passed, $fails failed"
  fi
  [ "$fails" -eq 0 ]
}

#!/usr/bin/env bash
# tools/dsdl_signature.py on bad input, and the signature's invariants on edited copies of dsdl/.
#
#   tests/dsdl/tool_errors.sh SOURCE_DIR
#
# Bad input (unknown type, bad name, missing root or file, parse errors): exit 1 and exactly one
# line on stderr, "dsdl_signature: error: ..." with the expected words. Edits that the normalised
# definition ignores (comments, blank lines, whitespace, constants, an explicit default cast mode,
# [<X] for [<=X-1], a full name for a short one, CRLF line ends) keep every signature of the table;
# edits that matter (a field renamed, a type changed, a cast mode changed, fields swapped, an
# array bound changed, a nested type changed) make --check fail. Uses Debian's /usr/bin/python3.
set -u
src=$1
py=/usr/bin/python3
tool="$src/tools/dsdl_signature.py"
table="$src/tests/dsdl/signatures.txt"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
ok() { [ -n "${DSDL_VERBOSE:-}" ] && echo "ok: $1"; return 0; }
fail() { echo "FAIL: $1"; failures=$((failures + 1)); }

# expect_error "CASE" NEEDLE ARGS...: exit 1, one stderr line "dsdl_signature: error: ...NEEDLE..."
expect_error() {
  local name=$1 needle=$2
  shift 2
  "$py" "$tool" "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  local lines
  lines=$(wc -l <"$tmp/err")
  if [ "$rc" -eq 1 ] && [ "$lines" -eq 1 ] && grep -q "^dsdl_signature: error: .*$needle" "$tmp/err"; then
    ok "$name"
  else
    fail "$name (rc=$rc, $lines stderr lines)"
    cat "$tmp/err"
  fi
}

# A scratch namespace for the parse errors: bad CASE NEEDLE FILE CONTENT
mkdir -p "$tmp/bad/x"
bad() {
  local name=$1 needle=$2 file=$3 content=$4
  rm -f "$tmp/bad/x/"*
  printf "$content" >"$tmp/bad/x/$file"
  expect_error "$name" "$needle" --root "$tmp/bad" x.T
}

expect_error "unknown type" "unknown type fsmc.Nope" --root "$src/dsdl" fsmc.Nope
expect_error "type without namespace" "bad type name 'AttitudeTarget'" --root "$src/dsdl" AttitudeTarget
expect_error "bad type name" "bad type name 'fsmc..X'" --root "$src/dsdl" fsmc..X
expect_error "missing root" "root directory $tmp/none not found" --root "$tmp/none" fsmc.AttitudeTarget
expect_error "missing table" "cannot read $tmp/none.txt" --root "$src/dsdl" --check "$tmp/none.txt"
bad "no such primitive" "no such type 'uint1'" 1.T.uavcan 'uint1 a\n'
bad "float8" "no such type 'float8'" 1.T.uavcan 'float8 a\n'
bad "empty array" "less than one item" 1.T.uavcan 'uint8[<1] a\n'
bad "2-D array" "bad field type" 1.T.uavcan 'uint8[3][4] a\n'
bad "void with cast" "void field takes no cast" 1.T.uavcan 'truncated void3\n'
bad "name twice" "name 'a' used twice" 1.T.uavcan 'uint8 a\nuint8 A = 1\nuint8 a\n'
bad "late @union" "@union must come before" 1.T.uavcan 'uint8 a\n@union\nuint8 b\n'
bad "one-field union" "at least two fields" 1.T.uavcan '@union\nuint8 a\n'
bad "unknown directive" "unknown directive '@foo'" 1.T.uavcan '@foo\n'
bad "unknown nested type" "unknown type x.Nope" 1.T.uavcan 'Nope a\n'
bad "recursive type" "nests itself" 1.T.uavcan 'T a\n'
bad "constant overflow" "does not fit uint8" 1.T.uavcan 'uint8 A = 256\n'
bad "two response markers" "second service response marker" 1.T.uavcan 'uint8 a\n---\n---\n'
bad "service ID" "service ID 300 beyond 255" 300.T.uavcan 'uint8 a\n---\n'
bad "cast on nested" "cast mode on nested type" T.uavcan 'saturated x.T a\n'
bad "bad field name" "bad field name '9a'" 1.T.uavcan 'uint8 9a\n'
bad "non-ASCII" "non-ASCII" 1.T.uavcan 'uint8 \xc3\xa9\n'
rm -f "$tmp/bad/x/"*
printf 'uint8 a\n---\n' >"$tmp/bad/x/2.S.uavcan"
printf 'S s\n' >"$tmp/bad/x/T.uavcan"
expect_error "nested service" "service type x.S cannot be nested" --root "$tmp/bad" x.T

# check_table ROOT CASE want(pass|fail)
check_table() {
  local root=$1 name=$2 want=$3
  "$py" "$tool" --root "$root" --check "$table" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  if { [ "$want" = pass ] && [ "$rc" -eq 0 ]; } || { [ "$want" = fail ] && [ "$rc" -eq 1 ] && grep -q MISMATCH "$tmp/out"; }; then
    ok "$name"
  else
    fail "$name: --check should $want (rc=$rc)"
    grep -v '^ok ' "$tmp/out"
    cat "$tmp/err"
  fi
}
# edited CASE want FILE SED_SCRIPT: --check on a copy of dsdl/ with FILE edited by sed
edited() {
  local name=$1 want=$2 file=$3 script=$4
  rm -rf "$tmp/copy"
  cp -r "$src/dsdl" "$tmp/copy"
  sed -i -e "$script" "$tmp/copy/$file"
  if cmp -s "$src/dsdl/$file" "$tmp/copy/$file"; then fail "$name: the edit changed nothing"; return; fi
  check_table "$tmp/copy" "$name" "$want"
}
ns=uavcan/protocol/341.NodeStatus.uavcan
gni=uavcan/protocol/1.GetNodeInfo.uavcan
att=fsmc/20720.AttitudeTarget.uavcan
check_table "$src/dsdl" "the table as committed" pass
edited "comments and blank lines" pass "$ns" 's/^uint32 uptime_sec$/\n   # note\nuint32 uptime_sec   # s/'
edited "whitespace" pass "$ns" 's/^uint2 health$/  uint2\t   health   /'
edited "constant changed and added" pass "$ns" 's/= 3000/= 2500/; s/^uint2 health$/uint8 NEW_CONST = 7\nuint2 health/'
edited "explicit default cast" pass "$att" 's/^float32 pitch/saturated float32 pitch/'
edited "[<X] for [<=X-1]" pass "$gni" 's/uint8\[<=80\] name/uint8[<81] name/'
edited "hex array bound" pass "$gni" 's/uint8\[<=80\] name/uint8[<=0x50] name/'
edited "full nested name" pass "$gni" 's/^NodeStatus status/uavcan.protocol.NodeStatus status/'
edited "CRLF line ends" pass "$ns" 's/$/\r/'
edited "field renamed" fail "$ns" 's/^uint32 uptime_sec/uint32 uptime_s/'
edited "field type changed" fail "$att" 's/^float32 yaw/float16 yaw/'
edited "cast mode changed" fail "$att" 's/^float32 roll/truncated float32 roll/'
edited "array bound changed" fail "$gni" 's/uint8\[<=80\] name/uint8[<=81] name/'
edited "dynamic to static array" fail "$gni" 's/uint8\[<=80\] name/uint8[80] name/'
edited "response field moved to request" fail "$gni" 's/^---$/uint8 x\n---/'
edited "nested type changed (SoftwareVersion in GetNodeInfo)" fail uavcan/protocol/SoftwareVersion.uavcan 's/^uint32 vcs_commit/uint32 vcs_revision/'
edited "nested Command in ArrayCommand" fail uavcan/equipment/actuator/Command.uavcan 's/^float16 command_value/float32 command_value/'
edited "void width" fail uavcan/protocol/param/11.GetSet.uavcan '0,/^void5$/s//void6/'

if [ "$failures" -ne 0 ]; then echo "$failures case(s) failed"; exit 1; fi
echo "all dsdl_signature.py cases pass"

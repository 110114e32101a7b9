#!/usr/bin/env bash
# tools/boards, the one list of boards: the project's presets give the STM32F405's and the
# STM32F205's lines (preset, board, core, images); a preset inherits a board's variables; a board
# preset without FSMC_CPU or FSMC_FW_VARIANTS, an unknown parent, a missing, empty or bad file
# each get one error line and exit 1.
#   tests/cli/boards.sh SOURCE_DIR
set -u
src="$1"; boards=("$src/tools/boards")
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok: $1"; }
bad() { fail=$((fail + 1)); echo "FAIL: $1"; }

want='stm32f4 stm32f405 cortex-m4 float;q16;dronecan-float;dronecan-q16;bxcan-float;bxcan-q16;bxcan-dronecan-float;bxcan-dronecan-q16;float-imu;q16-imu;dronecan-float-imu;dronecan-q16-imu;bxcan-dronecan-q16-imu
stm32f2 stm32f205 cortex-m3 float;q16;dronecan-q16;bxcan-float;bxcan-q16;bxcan-dronecan-float;bxcan-dronecan-q16;q16-imu;dronecan-q16-imu'
got=$("${boards[@]}" 2>"$tmp/err"); rc=$?
if [ "$rc" = 0 ] && [ "$got" = "$want" ] && [ ! -s "$tmp/err" ]; then ok "the project's two boards"; else bad "the project's boards: rc $rc, got: $got"; fi

cat >"$tmp/inherits.json" <<'J'
{"version": 6, "configurePresets": [
  {"name": "host", "cacheVariables": {"CMAKE_BUILD_TYPE": "Release"}},
  {"name": "base", "hidden": true, "cacheVariables": {"FSMC_BOARD": "stm32f405", "FSMC_CPU": "cortex-m4",
   "FSMC_FW_VARIANTS": "float;q16"}},
  {"name": "f407", "inherits": "base", "cacheVariables": {"FSMC_BOARD": {"type": "STRING", "value": "stm32f407"}}}]}
J
got=$("${boards[@]}" "$tmp/inherits.json" 2>&1); rc=$?
if [ "$rc" = 0 ] && [ "$got" = "f407 stm32f407 cortex-m4 float;q16" ]; then ok "inherited variables, the preset's own win, hidden presets skipped"; else bad "inheritance: rc $rc, got: $got"; fi

refuse() {  # refuse NAME JSON MESSAGE-PART
  printf '%s' "$2" >"$tmp/$1.json"
  "${boards[@]}" "$tmp/$1.json" >"$tmp/$1.out" 2>"$tmp/$1.err"; rc=$?
  if [ "$rc" = 1 ] && [ ! -s "$tmp/$1.out" ] && [ "$(wc -l <"$tmp/$1.err")" = 1 ] && grep -q "^tools/boards: error: .*$3" "$tmp/$1.err"; then
    ok "$1: $(cat "$tmp/$1.err")"
  else
    bad "$1: rc $rc, stdout $(cat "$tmp/$1.out"), stderr $(cat "$tmp/$1.err")"
  fi
}
refuse no_cpu '{"configurePresets": [{"name": "b", "cacheVariables": {"FSMC_BOARD": "x", "FSMC_FW_VARIANTS": "q16"}}]}' "sets FSMC_BOARD but not FSMC_CPU"
refuse no_variants '{"configurePresets": [{"name": "b", "cacheVariables": {"FSMC_BOARD": "x", "FSMC_CPU": "cortex-m3"}}]}' "not FSMC_FW_VARIANTS"
refuse unknown_parent '{"configurePresets": [{"name": "b", "inherits": ["nope"]}]}' "inherits nope"
refuse bad_json '{"configurePresets": [' "cannot read"
refuse empty_file '' "cannot read"
refuse not_presets '[1, 2]' "not a CMake presets file"
refuse nameless '{"configurePresets": [{"cacheVariables": {}}]}' "not a CMake presets file"
"${boards[@]}" "$tmp/none.json" >"$tmp/none.out" 2>"$tmp/none.err"; rc=$?
if [ "$rc" = 1 ] && grep -q "^tools/boards: error: cannot read .*none.json" "$tmp/none.err"; then ok "missing file: $(cat "$tmp/none.err")"; else bad "missing file: rc $rc"; fi
"${boards[@]}" a b >"$tmp/args.out" 2>"$tmp/args.err"; rc=$?
if [ "$rc" = 2 ] && [ "$(cat "$tmp/args.err")" = "tools/boards: error: usage: tools/boards [PRESETS_JSON]" ]; then ok "two arguments: exit 2, the usage"; else bad "two arguments: rc $rc"; fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]

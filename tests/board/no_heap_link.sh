#!/usr/bin/env bash
# The board has no heap: an image that calls malloc or operator new must fail to link with the
# project's linker script and start-up code, and the same image without them must link.
set -u
src="$1"; cmake="${2:-cmake}"  # SRC [CMAKE]
cxx=arm-none-eabi-g++
command -v "$cxx" >/dev/null || { echo "no arm-none-eabi-g++ (run tools/setup)"; echo "0 passed, 1 failed"; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
common=(-std=c++20 -mthumb -O2 -fno-exceptions -fno-rtti
        -ffunction-sections -fdata-sections --specs=nano.specs -nostartfiles -Wl,--gc-sections)
pass=0; fail=0
try() {  # try NAME EXPECT(link|fail) BODY   (with $flags of the board)
  printf '#include <cstdlib>\nextern "C" int appMain() { %s return 0; }\n' "$3" >"$tmp/$1.cpp"
  if "$cxx" "${flags[@]}" "$src/firmware/board/startup.cpp" "$tmp/$1.cpp" -o "$tmp/$1.elf" >"$tmp/$1.log" 2>&1; then
    got=link; else got=fail; fi
  if [ "$got" = "$2" ]; then pass=$((pass + 1)); echo "ok: $1 -> $got"; else
    fail=$((fail + 1)); echo "FAIL: $1 -> $got, expected $2"; tail -3 "$tmp/$1.log"; fi
}
# Each board (tools/boards: the board presets of CMakePresets.json): its core's flags (FSMC_CPU,
# as hal/stm32f4/arm-cpu.cmake gives them to the toolchain) and its linker script.
boards=$(/usr/bin/python3 "$src/tools/boards") || { echo "FAIL: no board list"; echo "0 passed, 1 failed"; exit 1; }
while read -r _ board cpu _; do
  mcu=$("$cmake" -DFSMC_CPU="$cpu" -P "$src/hal/stm32f4/arm-cpu.cmake") || { fail=$((fail + 1)); echo "FAIL: $board: no flags for FSMC_CPU=$cpu"; continue; }
  read -r -a mcu_flags <<<"$mcu"
  flags=("${common[@]}" "${mcu_flags[@]}" -T"$src/linker/$board.ld")
  try "$board-plain" link 'volatile int x = 1; (void)x;'
  try "$board-malloc" fail 'void* volatile p = std::malloc(16); (void)p;'
  try "$board-operator_new" fail 'int* volatile p = new int(3); (void)p;'
done <<<"$boards"
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]

#!/usr/bin/env bash
# No floating-point operation in the Q16 path: build it for a Cortex-M0 (no FPU, soft float) and
# list the undefined symbols of the object. Any soft-float helper or libm call fails the test.
set -u
cxx="$1"; nm="$2"; src="$3"; eigen="$4"
if ! command -v "$cxx" >/dev/null 2>&1; then
  echo "arm-none-eabi-g++ not found: run tools/setup (Debian gcc-arm-none-eabi, libstdc++-arm-none-eabi-newlib)"
  exit 1
fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
launcher=()  # ccache when installed (CCACHE_DISABLE=1: without it)
if command -v ccache >/dev/null 2>&1; then launcher=(ccache); fi
flags=(-std=c++20 -mcpu=cortex-m0 -mthumb -mfloat-abi=soft -O2 -fno-exceptions -fno-rtti
       -ffunction-sections -DEIGEN_NO_MALLOC -DFSMC_FIXED_NO_RUNTIME_FLOAT -Wall -Wextra -Werror
       -Wno-psabi -I"$src/firmware/include" -I"$src/hal/include" -isystem "$eigen")
float_re='__aeabi_(f|d|[iul]2[fd]|[fd]2|cf|cd)|__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord|fix|float|extend|trunc)[a-z]*[sd]f[0-9]?|(^| )(sin|cos|tan|tanh|exp|log|sqrt|pow|round|lround|floor|ceil|fabs|fmod)f?$'
fails=0
for tu in q16_path float_path; do
  "${launcher[@]}" "$cxx" "${flags[@]}" -c "$src/tests/nofloat/$tu.cpp" -o "$tmp/$tu.o" || { echo "FAIL: $tu does not compile"; exit 1; }
  "$nm" -u "$tmp/$tu.o" | awk '{print $NF}' >"$tmp/$tu.undef"
  grep -E "$float_re" "$tmp/$tu.undef" | sort -u >"$tmp/$tu.float"
  echo "$tu: $(wc -l <"$tmp/$tu.undef") undefined symbols, $(wc -l <"$tmp/$tu.float") floating-point: $(tr '\n' ' ' <"$tmp/$tu.float")"
done
if [ -s "$tmp/q16_path.float" ]; then echo "FAIL: the Q16 path calls floating-point code"; fails=1; fi
if [ ! -s "$tmp/float_path.float" ]; then echo "FAIL: the control (float path) shows no float helper: the check is blind"; fails=1; fi
[ "$fails" -eq 0 ] && echo "1 passed, 0 failed" || echo "0 passed, 1 failed"
exit "$fails"

#!/usr/bin/env bash
# The board image starts the independent watchdog and keeps reloading it from its superloop.
# QEMU (-M netduinoplus2) does not model the IWDG, so it cannot show the reset itself; it logs
# every access to the unmodelled block at 0x4000_3000 (-d unimp; QEMU names that block
# "I2S2ext"), and this test reads the log: the start sequence of RM0090 §21.3 (KR 0xCCCC, KR
# 0x5555, PR, RLR, SR polled, KR 0xAAAA) with the 50 ms setting (/4, RLR 399), then reloads
# (KR 0xAAAA) while the loop idles waiting for the host. Usage: watchdog_kicks.sh FW_DIR
set -u
fw="$1"
img="$fw/fsmc-fw-float.elf"
[ -f "$img" ] || { echo "FAIL: no $img (build the stm32f4 preset first)"; exit 1; }
command -v qemu-system-arm >/dev/null || { echo "FAIL: no qemu-system-arm (run tools/setup)"; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
timeout 3 qemu-system-arm -M netduinoplus2 -nographic -kernel "$img" -serial null -monitor none \
  -semihosting-config enable=on,target=native -d unimp -D "$tmp/unimp.log" >"$tmp/out.txt" 2>&1
grep -q "FSMC-READY" "$tmp/out.txt" || { echo "FAIL: the image did not start"; cat "$tmp/out.txt"; exit 1; }
# The accesses to the IWDG block, in order, as "w OFFSET VALUE" / "r OFFSET".
grep "^I2S2ext:" "$tmp/unimp.log" |
  sed -E 's/.*write \(size 4, offset (0x[0-9a-f]+), value (0x[0-9a-f]+)\)/w \1 \2/; s/.*read  \(size 4, offset (0x[0-9a-f]+)\)/r \1/' \
  >"$tmp/iwdg.txt"
start=$(head -n 6 "$tmp/iwdg.txt" | tr '\n' ' ')
want="w 0x000 0x0000cccc w 0x000 0x00005555 w 0x004 0x00000000 w 0x008 0x0000018f r 0x00c w 0x000 0x0000aaaa "
if [ "$start" != "$want" ]; then
  echo "FAIL: IWDG start sequence: got '$start', expected '$want'"; exit 1
fi
kicks=$(tail -n +7 "$tmp/iwdg.txt" | grep -c "^w 0x000 0x0000aaaa$")
other=$(tail -n +7 "$tmp/iwdg.txt" | grep -vc "^w 0x000 0x0000aaaa$")
echo "IWDG started (50 ms: PR /4, RLR 399); $kicks reloads in 3 s of QEMU, $other other accesses"
[ "$kicks" -ge 100 ] && [ "$other" -eq 0 ] || { echo "FAIL: expected >= 100 reloads and nothing else"; exit 1; }
echo "ok"

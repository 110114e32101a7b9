#!/usr/bin/env bash
# The protocol profile on the command line: DroneCAN's defaults (transport can, dt 2 ms, 2 RK4
# substeps) fill only what neither --config nor the command line sets, and the programs say so
# (--print-config on stderr, stdout staying config.json; a run's first line); a value the user set
# that breaks the profile's rule is refused with one line that says why, never rewritten.
# Usage: protocol_profile.sh BIN_DIR
. "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cli_setup "$1"
sil="$CLI_BIN/fsmc-sil"
field() { /usr/bin/python3 -c 'import json, sys; c = json.load(open(sys.argv[1])); print(c[sys.argv[2]])' "$@"; }

# ---- the defaults, shown
"$sil" --print-config --protocol dronecan >"$tmp/dc.json" 2>"$tmp/dc.err" || fail "--print-config --protocol dronecan"
if [ "$(field "$tmp/dc.json" dt)" = 0.002 ] && [ "$(field "$tmp/dc.json" substeps)" = 2 ] &&
   [ "$(field "$tmp/dc.json" transport)" = can ]; then ok; else fail "DroneCAN's defaults: $(head -c 300 "$tmp/dc.json")"; fi
want="fsmc-sil: protocol dronecan: transport can (DroneCAN's transfers travel as CAN frames), dt 0.002 s (500 Hz:"
if [ "$(wc -l <"$tmp/dc.err")" -eq 1 ] && grep -qF "$want" "$tmp/dc.err" && grep -qF "substeps 2 (the plant still steps 1 ms)" "$tmp/dc.err"
then ok; else fail "--print-config's line on stderr: $(cat "$tmp/dc.err")"; fi
"$sil" --print-config >"$tmp/fsmc.json" 2>"$tmp/fsmc.err" || fail "--print-config"
[ -s "$tmp/fsmc.err" ] && fail "the fsmc protocol has no defaults of its own, yet: $(cat "$tmp/fsmc.err")" || ok
# What --print-config printed feeds back as it is: every key set, no default applies, same run.
"$sil" --print-config --config "$tmp/dc.json" >"$tmp/again.json" 2>"$tmp/again.err" || fail "--config of the printed DroneCAN config"
cmp -s "$tmp/dc.json" "$tmp/again.json" && [ ! -s "$tmp/again.err" ] && ok || fail "printed config does not feed back unchanged"

# A run's first line; a key the user set is not among the defaults.
"$sil" --protocol dronecan --dt 0.004 --duration 0.2 --out "$tmp/run" >"$tmp/run.txt" 2>&1 || fail "run: $(cat "$tmp/run.txt")"
first=$(head -n 1 "$tmp/run.txt")
case "$first" in
  "fsmc-sil: protocol dronecan: transport can ("*"), substeps 2 (the plant still steps 1 ms): the profile's defaults for what the configuration does not set") ok ;;
  *) fail "the run's first line: $first" ;;
esac
case "$first" in *"dt "*) fail "dt was set (--dt 0.004), yet named a default: $first" ;; *) ok ;; esac
[ "$(field "$tmp/run/config.json" dt)" = 0.004 ] && [ "$(field "$tmp/run/config.json" substeps)" = 2 ] && ok || fail "the run's config.json"
"$sil" -q --protocol dronecan --duration 0.2 --out "$tmp/quiet" >"$tmp/quiet.txt" 2>&1 || fail "-q run"
[ -s "$tmp/quiet.txt" ] && fail "-q printed: $(cat "$tmp/quiet.txt")" || ok
"$sil" --transport can --duration 0.2 --out "$tmp/fsmc" >"$tmp/fsmc.txt" 2>&1 || fail "fsmc run"
case "$(head -n 1 "$tmp/fsmc.txt")" in "fsmc-sil: fsmc, 200 ticks of 0.001 s"*) ok ;; *) fail "fsmc run's first line: $(head -n 1 "$tmp/fsmc.txt")" ;; esac

# ---- a value the user set that breaks the profile's rule: refused, one line, why
printf '{"transport": "hal"}\n' >"$tmp/hal.json"
printf '{"dt": 0.001}\n' >"$tmp/dt1ms.json"
expect_error fsmc-sil "a file's transport hal with --protocol dronecan" 'needs transport "can": DroneCAN'"'"'s transfers travel as CAN frames' \
  --config "$tmp/hal.json" --protocol dronecan --out "$tmp/x1"
expect_error fsmc-sil "a file's dt 1 ms with --protocol dronecan" "DroneCAN at 'dt' 0.001 s and these rates loads a 1 Mbit/s bus to 112 %" \
  --config "$tmp/dt1ms.json" --protocol dronecan --out "$tmp/x2"
# (that run had transport can: its dt 1 ms is the first key DroneCAN refuses)
expect_error fsmc-sil "an fsmc run's config.json with --protocol dronecan" "DroneCAN at 'dt' 0.001 s" \
  --config "$tmp/fsmc/config.json" --protocol dronecan --out "$tmp/x3"
expect_error fsmc-sil "--dt 0.001 with --protocol dronecan" "above 60 %: lengthen 'dt' (the DroneCAN profile's default 0.002 s fits)" \
  --protocol dronecan --dt 0.001 --print-config
# The other programs read their configuration the same way (before they touch an interface).
expect_error fsmc-plant "a file's transport hal with --protocol dronecan" 'needs transport "can"' \
  --config "$tmp/hal.json" --protocol dronecan --can vcan9 --out "$tmp/x4"
expect_error fsmc-fc "a file's dt 1 ms with --protocol dronecan" "above 60 %" \
  --config "$tmp/dt1ms.json" --protocol dronecan --can vcan9
expect_error fsmc-pil "a file's dt 1 ms with --protocol dronecan" "above 60 %" \
  --config "$tmp/dt1ms.json" --protocol dronecan --image /dev/null --out "$tmp/x5"
# DroneCAN's redundant transport: two buses with DroneCAN only, the bus kill on two, in process only.
printf '{"dronecan": {"interfaces": 2}}\n' >"$tmp/two.json"
printf '{"faults": {"bus_kill": {"interface": 1, "t": 0.1}}}\n' >"$tmp/kill1.json"
expect_error fsmc-sil "dronecan.interfaces 2 with the fsmc protocol" "'dronecan.interfaces' 2 needs protocol \"dronecan\": the fsmc protocol's nodes have one CAN interface" \
  --config "$tmp/two.json" --transport can --out "$tmp/x6"
expect_error fsmc-sil "faults.bus_kill on one bus" "'faults.bus_kill' needs 'dronecan.interfaces' 2: killing the only bus leaves nothing to fly on" \
  --config "$tmp/kill1.json" --protocol dronecan --out "$tmp/x7"
expect_error fsmc-sil "dronecan.interfaces 2 over --bus" "'dronecan.interfaces' 2 runs only in fsmc-sil's in-process run" \
  -q --config "$tmp/two.json" --protocol dronecan --bus vcan9 --out "$tmp/x8"
expect_error fsmc-plant "dronecan.interfaces 2 in fsmc-plant" "'dronecan.interfaces' 2 runs only in fsmc-sil's in-process run" \
  --config "$tmp/two.json" --protocol dronecan --can vcan9 --out "$tmp/x9"

# ---- each protocol's bus-load rows
load=$("$sil" --print-bus-load | tail -n 1)
case "$load" in "| **all** | | | | | **45.5 %** |") ok ;; *) fail "fsmc protocol's bus load: $load" ;; esac
case "$("$sil" --print-bus-load | head -n 1)" in "| frame |"*) ok ;; *) fail "fsmc bus-load header" ;; esac
load=$("$sil" --print-bus-load --protocol dronecan | tail -n 1)
case "$load" in *"**58.0 %**"*) ok ;; *) fail "DroneCAN's bus load: $load" ;; esac
cli_summary

#!/usr/bin/env bash
# Build the libFuzzer harnesses with clang++ (ASan + UBSan, no recovery) and run each for a
# bounded time on a copy of its committed seed corpus. A crash, sanitizer report, leak, timeout
# or out-of-memory fails the run.
#
#   tests/fuzz/run_fuzzers.sh BUILD_DIR SOURCE_DIR SECONDS_EACH [HARNESS...]
#
# Binaries go to BUILD_DIR/fuzz/, the working corpora to BUILD_DIR/fuzz/work/<harness>/, crash
# inputs to BUILD_DIR/fuzz/artifacts/<harness>/. Exit status: 0 all passed, 1 a harness failed,
# 2 usage or build error. CXX overrides the compiler (default clang++, then clang++-14).
set -u -o pipefail

if [ $# -lt 3 ]; then
    echo "usage: $0 BUILD_DIR SOURCE_DIR SECONDS_EACH [HARNESS...]" >&2
    exit 2
fi
BUILD_DIR=$(mkdir -p "$1" && cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
SECS=$3
shift 3
HARNESSES=("$@")
[ ${#HARNESSES[@]} -eq 0 ] && HARNESSES=(fuzz_can_frames fuzz_slcan fuzz_candump fuzz_config fuzz_schedule fuzz_dronecan_rx fuzz_dronecan_dsdl fuzz_dronecan_fc fuzz_dronecan_dna fuzz_mavlink_parser)

CXX=${CXX:-}
if [ -z "$CXX" ]; then
    for c in clang++ clang++-14; do
        if command -v "$c" >/dev/null 2>&1; then CXX=$c; break; fi
    done
fi
if [ -z "$CXX" ]; then
    echo "run_fuzzers: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2
    exit 2
fi

# ccache in front of the compiler when it is installed (as the CMake build does); CCACHE_DISABLE=1
# compiles without it.
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(ccache); fi

OUT=$BUILD_DIR/fuzz
mkdir -p "$OUT/obj" "$OUT/generated/fsmc"
# fsmc/version.hpp and version.cpp are generated at configure time (firmware/CMakeLists.txt); make
# the same here (written only when they change, so the objects stay fresh).
version=$(sed -n 's/^project(fsmc VERSION \([0-9]*\)\.\([0-9]*\).*/\1 \2/p' "$SRC/CMakeLists.txt")
commit=$(git -C "$SRC" rev-parse --short=8 HEAD 2>/dev/null | grep -E '^[0-9a-f]+$' || echo 00000000)
for f in fsmc/version.hpp version.cpp; do
    sed -e "s/@PROJECT_VERSION_MAJOR@/${version% *}/" -e "s/@PROJECT_VERSION_MINOR@/${version#* }/" \
        -e "s/@FSMC_VCS_COMMIT@/$commit/" -e "s/@FSMC_VCS_DIRTY@/false/" \
        "$SRC/firmware/src/$(basename "$f").in" >"$OUT/generated/$f.tmp"
    if cmp -s "$OUT/generated/$f.tmp" "$OUT/generated/$f"; then
        rm -f "$OUT/generated/$f.tmp"
    else
        mv "$OUT/generated/$f.tmp" "$OUT/generated/$f"
    fi
done
# fsmc/dronecan/types.hpp is generated at build time from dsdl/ (firmware/CMakeLists.txt); the
# same here (tools/dsdl_codegen.py writes it only when it changes).
mkdir -p "$OUT/generated/fsmc/dronecan"
if ! /usr/bin/python3 "$SRC/tools/dsdl_codegen.py" --root "$SRC/dsdl" --list "$SRC/dsdl/types.txt" \
        --out "$OUT/generated/fsmc/dronecan/types.hpp"; then
    echo "run_fuzzers: cannot generate fsmc/dronecan/types.hpp" >&2
    exit 2
fi
# fsmc/mavlink/messages.hpp likewise, from mavlink/ (tools/mavlink_codegen.py; written only on change).
mkdir -p "$OUT/generated/fsmc/mavlink"
if ! /usr/bin/python3 "$SRC/tools/mavlink_codegen.py" --xml "$SRC/mavlink/common.xml" \
        --out "$OUT/generated/fsmc/mavlink/messages.hpp"; then
    echo "run_fuzzers: cannot generate fsmc/mavlink/messages.hpp" >&2
    exit 2
fi
FLAGS=(-std=c++20 -O1 -g -fno-omit-frame-pointer
       -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -I"$SRC/firmware/include" -I"$SRC/hal/include" -I"$SRC/hal/host/include"
       -I"$SRC/sim_host/core/include" -I"$SRC/sim_host/formats/include" -I"$OUT/generated"
       -isystem /usr/include/eigen3)

# Project sources each harness links (compiled once, shared; fuzzer-instrumented). The
# configuration's checks take the protocol profiles' rules (sim_host/core's profiles and what
# they use).
config="sim_host/core/src/sil_config.cpp sim_host/core/src/dronecan_load.cpp sim_host/core/src/bus_load.cpp sim_host/core/src/fsmc_profile.cpp sim_host/core/src/dronecan_profile.cpp sim_host/core/src/motor_model.cpp sim_host/core/src/fault_injection.cpp sim_host/core/src/noise.cpp"
declare -A DEPS=(
    [fuzz_can_frames]="sim_host/formats/src/frame_decoder.cpp $config hal/host/src/virtual_can_bus.cpp"
    [fuzz_slcan]=""
    [fuzz_candump]="sim_host/formats/src/candump_log.cpp"
    [fuzz_config]="$config sim_host/formats/src/config_json.cpp"
    [fuzz_schedule]="sim_host/formats/src/schedule.cpp sim_host/formats/src/number_parse.cpp"
    [fuzz_dronecan_rx]=""
    [fuzz_dronecan_dsdl]=""
    [fuzz_dronecan_fc]="hal/host/src/virtual_can_bus.cpp"
    [fuzz_dronecan_dna]=""
    [fuzz_mavlink_parser]=""
)

# Compile an object if its source is newer (headers are not tracked: a header change is picked up
# because every object is rebuilt when any project header is newer than it).
newest_header=$(find "$SRC/firmware/include" "$SRC/hal/include" "$SRC/hal/host/include" "$SRC/sim_host/core/include" "$SRC/sim_host/formats/include" "$OUT/generated" \
                -name '*.hpp' -printf '%T@\n' 2>/dev/null | sort -n | tail -1)
compile() {  # compile SRC_REL OBJ
    local src=$SRC/$1 obj=$2
    if [ -f "$obj" ]; then
        local t_obj t_src
        t_obj=$(stat -c %Y "$obj"); t_src=$(stat -c %Y "$src")
        if [ "$t_obj" -ge "$t_src" ] && [ "$t_obj" -ge "${newest_header%.*}" ] && [ "$t_obj" -ge "$(stat -c %Y "$0")" ]; then
            return 0
        fi
    fi
    "${launcher[@]}" "$CXX" "${FLAGS[@]}" -c "$src" -o "$obj.tmp" && mv "$obj.tmp" "$obj"
}

# Compile every needed object in parallel, then link.
declare -A WANT=()
for h in "${HARNESSES[@]}"; do
    if [ ! -f "$SRC/tests/fuzz/$h.cpp" ]; then
        echo "run_fuzzers: no harness $h" >&2
        exit 2
    fi
    WANT[tests/fuzz/$h.cpp]=1
    for s in ${DEPS[$h]:-}; do WANT[$s]=1; done
done
objname() { echo "$OUT/obj/$(echo "$1" | tr '/' '_').o"; }
pids=()
for s in "${!WANT[@]}"; do
    compile "$s" "$(objname "$s")" &
    pids+=($!)
done
# The commit (version.cpp, generated): linked into every harness.
version_obj=$OUT/obj/version.o
if [ ! -f "$version_obj" ] || [ "$OUT/generated/version.cpp" -nt "$version_obj" ]; then
    { "${launcher[@]}" "$CXX" "${FLAGS[@]}" -c "$OUT/generated/version.cpp" -o "$version_obj.tmp" \
        && mv "$version_obj.tmp" "$version_obj"; } &
    pids+=($!)
fi
build_failed=0
for p in "${pids[@]}"; do wait "$p" || build_failed=1; done
if [ $build_failed -eq 0 ]; then
    for h in "${HARNESSES[@]}"; do
        objs=("$(objname "tests/fuzz/$h.cpp")" "$version_obj")
        for s in ${DEPS[$h]:-}; do objs+=("$(objname "$s")"); done
        "$CXX" "${FLAGS[@]}" "${objs[@]}" -o "$OUT/$h" || build_failed=1
    done
fi
[ $build_failed -ne 0 ] && echo "run_fuzzers: build failed" >&2
[ $build_failed -ne 0 ] && exit 2

# One summary line per harness: executions (libFuzzer's stat::number_of_executed_units), the
# corpus at the end (inputs and bytes, from libFuzzer's last status line, and the seeds it started
# from), peak RSS.
lfstat() {  # lfstat NAME LOG: the value of libFuzzer's final "stat::NAME: V", or "?"
    local v
    v=$(grep -o "stat::$1: *[0-9.]*" "$2" | grep -o '[0-9.]*$' | tail -1)
    echo "${v:-?}"
}
human_bytes() {  # human_bytes N|Nb|Nkb|Nmb (libFuzzer's corp: size) -> "N B" / "N.N kB" / "N.N MB"
    case "$1" in
        *Mb) echo "${1%Mb} MB" ;;
        *Kb) echo "${1%Kb} kB" ;;
        *b) echo "${1%b} B" ;;
        *) echo "$1" ;;
    esac
}
passed=0
failed=0
total_execs=0
t_start=$(date +%s)
for h in "${HARNESSES[@]}"; do
    work=$OUT/work/$h
    art=$OUT/artifacts/$h
    rm -rf "$work" "$art"
    mkdir -p "$work" "$art"
    # A COPY of the seed corpus: the committed corpus is never written by a run.
    if [ -d "$SRC/tests/fuzz/corpus/$h" ]; then cp -r "$SRC/tests/fuzz/corpus/$h/." "$work/"; fi
    seeds=$(ls -A "$work" | wc -l)
    log=$OUT/$h.log
    t0=$(date +%s)
    "$OUT/$h" -max_total_time="$SECS" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
        -artifact_prefix="$art/" "$work" >"$log" 2>&1
    rc=$?
    wall=$(( $(date +%s) - t0 ))
    execs=$(lfstat number_of_executed_units "$log")
    rate=$(lfstat average_exec_per_sec "$log")
    rss=$(lfstat peak_rss_mb "$log")
    [ "$execs" != "?" ] && total_execs=$((total_execs + execs))
    # The last status line ("#N DONE cov: C ft: F corp: INPUTS/SIZE ...") has the corpus.
    corp=$(grep -o 'corp: [0-9]*/[0-9]*[A-Za-z]*' "$log" | tail -1 | sed 's/corp: //')
    inputs=${corp%%/*}
    inputs=${inputs:-$(ls -A "$work" | wc -l)}
    bytes=$(human_bytes "${corp#*/}")
    crash=$(ls -A "$art" 2>/dev/null | head -1)
    if [ $rc -eq 0 ] && [ -z "$crash" ]; then
        printf '%-16s PASS  %10s executions in %3ss (%s/s), corpus %s inputs (%s; %s seeds), peak RSS %s MB\n' \
            "$h" "$execs" "$wall" "$rate" "$inputs" "$bytes" "$seeds" "$rss"
        passed=$((passed + 1))
    else
        printf '%-16s FAIL  %10s executions in %3ss, exit %d, corpus %s inputs, input: %s\n' \
            "$h" "$execs" "$wall" "$rc" "$inputs" "${crash:+$art/$crash}"
        grep -m1 -E 'ERROR: |runtime error|fuzz_[a-z_]+: ' "$log" | sed 's/^/    /'
        echo "    full log: $log"
        failed=$((failed + 1))
    fi
done
echo "$passed passed, $failed failed; $total_execs executions in $(( $(date +%s) - t_start )) s wall"
[ $failed -eq 0 ]

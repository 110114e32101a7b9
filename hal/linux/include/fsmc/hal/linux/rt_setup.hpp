// What a real-time Linux program sets up before its loop, in one place: SCHED_FIFO at a priority,
// all memory locked (mlockall(MCL_CURRENT | MCL_FUTURE), the heap kept rather than returned to
// the kernel) with a pre-faulted stack, and the CPU the process runs on. fsmc-fc and fsmc-plant
// take these as --rt-priority, --lock-memory and --cpu (sim_host/cli: addRealtimeOptions).
//
// Nothing falls back silently: a request the kernel refuses is one sentence naming the request,
// the refusal and what it needs ("--rt-priority 50: SCHED_FIFO refused (EPERM): needs
// CAP_SYS_NICE or root, or RLIMIT_RTPRIO >= 50 (it is 0)"), and the program stops.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace fsmc::hal::linux_can {

struct RtSettings {
    int fifoPriority = 0;      ///< SCHED_FIFO priority 1..99; 0 keeps the default (SCHED_OTHER)
    bool lockMemory = false;   ///< mlockall(MCL_CURRENT | MCL_FUTURE), heap kept, stack pre-faulted
    int cpu = -1;              ///< pin the process to this CPU (sched_setaffinity); -1: any CPU
    std::size_t prefaultStackBytes = 256 * 1024;  ///< stack touched once when locking memory
    /// The pacers' busy-wait before each deadline [µs] (RtPacer, and the arrival wait of fsmc-fc):
    /// sleep until this long before it, then spin on the clock. 0: sleep to the deadline. Not a
    /// process setting: applyRealtime() does not use it.
    std::uint32_t spinUs = 0;

    [[nodiscard]] bool any() const noexcept { return fifoPriority != 0 || lockMemory || cpu >= 0; }
};

/// Apply `s` to the calling process (its thread, for the scheduler and the affinity): the CPU
/// first, then the memory lock and the stack, then SCHED_FIFO (so the faulting runs at the
/// normal priority). Returns false with one sentence in `error` at the first request refused;
/// what was applied before it stays applied.
[[nodiscard]] bool applyRealtime(const RtSettings& s, std::string& error);

/// The sentences applyRealtime() gives, from the request and the errno of the refusal (pure, for
/// the tests). `limit` is the relevant RLIMIT's soft value (RLIMIT_RTPRIO, RLIMIT_MEMLOCK in
/// bytes; a negative value: unlimited); `root` whether the effective user is 0.
[[nodiscard]] std::string fifoRefusal(int priority, int err, long long limit, bool root);
[[nodiscard]] std::string lockRefusal(int err, long long limitBytes, bool root);
[[nodiscard]] std::string cpuRefusal(int cpu, int err, const std::string& allowedCpus);

/// The CPUs this process may run on, as a list "0-1,4" ("" if it cannot be read).
[[nodiscard]] std::string allowedCpuList();

}  // namespace fsmc::hal::linux_can

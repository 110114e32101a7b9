#include "fsmc/hal/linux/rt_setup.hpp"

#include <malloc.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace fsmc::hal::linux_can {

namespace {

std::string errnoName(int err) {
    switch (err) {
        case EPERM: return "EPERM";
        case EINVAL: return "EINVAL";
        case ENOMEM: return "ENOMEM";
        case EAGAIN: return "EAGAIN";
        case ESRCH: return "ESRCH";
        default: return "errno " + std::to_string(err);
    }
}

long long softLimit(int resource) {
    rlimit rl{};
    if (getrlimit(resource, &rl) != 0) return -1;
    if (rl.rlim_cur == RLIM_INFINITY) return -1;
    return static_cast<long long>(rl.rlim_cur);
}

std::string limitText(long long v, const char* unit) {
    if (v < 0) return "unlimited";
    return std::to_string(v) + unit;
}

/// Touch `bytes` of stack once so that its pages are mapped (and, after mlockall, locked) before
/// the loop needs them: no page fault in a tick.
__attribute__((noinline)) void prefaultStack(std::size_t bytes) {
    constexpr std::size_t kChunk = 16 * 1024;
    unsigned char block[kChunk];
    std::memset(block, 0, kChunk);
    __asm__ __volatile__("" : : "r"(block) : "memory");  // the writes happen; no tail call below
    if (bytes > kChunk) prefaultStack(bytes - kChunk);
    __asm__ __volatile__("" : : "r"(block) : "memory");
}

}  // namespace

std::string fifoRefusal(int priority, int err, long long limit, bool root) {
    std::string s = "--rt-priority " + std::to_string(priority) + ": SCHED_FIFO refused (" + errnoName(err) + "): ";
    if (err == EPERM) {
        if (root) {
            s += "refused although running as root: the control group has no real-time budget "
                 "(cpu.rt_runtime_us) or a container dropped CAP_SYS_NICE";
        } else {
            s += "needs CAP_SYS_NICE or root, or RLIMIT_RTPRIO >= " + std::to_string(priority) + " (it is " +
                 limitText(limit, "") + ")";
        }
    } else if (err == EINVAL) {
        s += "the priority must be in 1..99";
    } else {
        s += std::strerror(err);
    }
    return s;
}

std::string lockRefusal(int err, long long limitBytes, bool root) {
    std::string s = "--lock-memory: mlockall refused (" + errnoName(err) + "): ";
    const std::string limit = limitBytes < 0 ? std::string("unlimited") : std::to_string(limitBytes / 1024) + " KiB";
    if (err == EPERM) {
        s += root ? std::string("refused although running as root (a container without CAP_IPC_LOCK?)")
                  : "needs CAP_IPC_LOCK or root, or an RLIMIT_MEMLOCK above 0 (it is " + limit + ")";
    } else if (err == ENOMEM || err == EAGAIN) {
        s += "the process is larger than RLIMIT_MEMLOCK (" + limit + "); raise it (ulimit -l) or run with CAP_IPC_LOCK";
    } else {
        s += std::strerror(err);
    }
    return s;
}

std::string cpuRefusal(int cpu, int err, const std::string& allowedCpus) {
    std::string s = "--cpu " + std::to_string(cpu) + ": sched_setaffinity refused (" + errnoName(err) + "): ";
    if (err == EINVAL) {
        s += "no such CPU for this process (it may run on " + (allowedCpus.empty() ? std::string("?") : allowedCpus) + ")";
    } else if (err == EPERM) {
        s += "needs CAP_SYS_NICE or root";
    } else {
        s += std::strerror(err);
    }
    return s;
}

std::string allowedCpuList() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) != 0) return {};
    std::string out;
    int c = 0;
    while (c < CPU_SETSIZE) {
        if (!CPU_ISSET(static_cast<std::size_t>(c), &set)) {
            ++c;
            continue;
        }
        int last = c;
        while (last + 1 < CPU_SETSIZE && CPU_ISSET(static_cast<std::size_t>(last + 1), &set)) ++last;
        if (!out.empty()) out += ",";
        out += std::to_string(c);
        if (last > c) {
            out += '-';
            out += std::to_string(last);
        }
        c = last + 1;
    }
    return out;
}

bool applyRealtime(const RtSettings& s, std::string& error) {
    const bool root = geteuid() == 0;
    if (s.cpu >= 0) {
        if (s.cpu >= CPU_SETSIZE) {
            error = cpuRefusal(s.cpu, EINVAL, allowedCpuList());
            return false;
        }
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(static_cast<std::size_t>(s.cpu), &set);
        if (sched_setaffinity(0, sizeof set, &set) != 0) {
            const int err = errno;
            error = cpuRefusal(s.cpu, err, allowedCpuList());
            return false;
        }
    }
    if (s.lockMemory) {
        // Keep freed heap in the process (no trim, no mmap'd chunks given back), so memory once
        // locked stays locked and a later allocation does not fault.
        (void)mallopt(M_TRIM_THRESHOLD, -1);
        (void)mallopt(M_MMAP_MAX, 0);
        if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
            const int err = errno;
            error = lockRefusal(err, softLimit(RLIMIT_MEMLOCK), root);
            return false;
        }
        prefaultStack(s.prefaultStackBytes);
    }
    if (s.fifoPriority != 0) {
        sched_param sp{};
        sp.sched_priority = s.fifoPriority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
            const int err = errno;
            error = fifoRefusal(s.fifoPriority, err, softLimit(RLIMIT_RTPRIO), root);
            return false;
        }
    }
    return true;
}

}  // namespace fsmc::hal::linux_can

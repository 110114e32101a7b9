// A private temporary folder (TempDir) and a child process that is never left running
// (ChildProcess): its output into a log file, its own process group, killed with this process.
// Nothing here knows about QEMU; the caller passes the hint for a program that is not installed.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace fsmc::pil {

/// A private (0700) folder made with mkdtemp, removed with everything in it on destruction. It is
/// made in $TMPDIR when that path is short (under 60 characters), else in /tmp, so that a UNIX
/// socket inside it stays within the 107 characters of sun_path.
class TempDir {
public:
    /// Make "BASE/PREFIX-XXXXXX". Throws PilError("cannot create a temporary folder in BASE: ...").
    explicit TempDir(const std::string& prefix = "fsmc-pil");
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

private:
    std::filesystem::path path_;
};

/// A child process in its own process group (a Ctrl-C on the terminal reaches only this process,
/// which stops the child itself), killed when this process dies (PR_SET_PDEATHSIG) and by the
/// destructor (SIGKILL, then reaped).
class ChildProcess {
public:
    ChildProcess() = default;
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;
    ~ChildProcess() { kill(); }

    /// Start `argv` (argv[0] looked up in PATH) with stdout and stderr into `logPath` (created or
    /// truncated) and stdin from /dev/null. Returns once the program is executing. Throws PilError
    /// with one sentence when the log cannot be created, fork fails, or the program cannot be
    /// executed ("cannot run 'PROG': REASON"; for a missing program followed by " (HINT)" when
    /// `missingHint` is not empty).
    void start(const std::vector<std::string>& argv, const std::filesystem::path& logPath,
               const std::string& missingHint = {});

    /// True while the process runs; records the exit status once it has ended (reaping it).
    bool running();
    /// Wait up to `ms` milliseconds for the process to end (polling every 5 ms). True if it has.
    bool waitExit(int ms);
    /// SIGKILL and reap, if still running (then killedByUs() is true).
    void kill();

    /// The running process' id (also its process group), -1 when none runs.
    [[nodiscard]] pid_t pid() const noexcept { return pid_; }
    [[nodiscard]] bool started() const noexcept { return pid_ >= 0 || exited_; }
    [[nodiscard]] bool exited() const noexcept { return exited_; }
    [[nodiscard]] bool killedByUs() const noexcept { return killed_; }
    /// Exit code, or 128 + signal number.
    [[nodiscard]] int exitStatus() const noexcept { return status_; }
    /// "exited with status N" or "was killed by signal N".
    [[nodiscard]] std::string describeExit() const;

private:
    void record(int waitStatus);

    pid_t pid_ = -1;
    bool exited_ = false;
    bool killed_ = false;
    int status_ = 0;
    int signal_ = 0;
};

}  // namespace fsmc::pil

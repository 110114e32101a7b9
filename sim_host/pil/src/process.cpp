// TempDir and ChildProcess (fsmc/pil/process.hpp).
#include "fsmc/pil/process.hpp"

#include "fsmc/pil/error.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <thread>

namespace fsmc::pil {

namespace fs = std::filesystem;

TempDir::TempDir(const std::string& prefix) {
    std::string base = "/tmp";
    std::error_code ec;
    const fs::path t = fs::temp_directory_path(ec);
    if (!ec && t.string().size() < 60) base = t.string();  // a UNIX socket path has 107 characters
    std::string tmpl = base + "/" + prefix + "-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data()) == nullptr) {
        throw PilError("cannot create a temporary folder in " + base + ": " + std::strerror(errno));
    }
    path_ = buf.data();
}

TempDir::~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
}

void ChildProcess::start(const std::vector<std::string>& argv, const fs::path& logPath,
                         const std::string& missingHint) {
    const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (logFd < 0) throw PilError("cannot create " + logPath.string() + ": " + std::strerror(errno));
    int errPipe[2];
    if (::pipe2(errPipe, O_CLOEXEC) != 0) {
        ::close(logFd);
        throw PilError(std::string("cannot create a pipe: ") + std::strerror(errno));
    }
    std::vector<char*> args;
    args.reserve(argv.size() + 1);
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        const int e = errno;
        ::close(logFd);
        ::close(errPipe[0]);
        ::close(errPipe[1]);
        throw PilError("cannot start '" + argv[0] + "' (fork): " + std::strerror(e));
    }
    if (pid == 0) {
        // Child: only async-signal-safe calls until exec.
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(127);
        ::setpgid(0, 0);  // a Ctrl-C on the terminal reaches the parent, which stops the child itself
        const int nul = ::open("/dev/null", O_RDONLY);
        if (nul >= 0) ::dup2(nul, 0);
        ::dup2(logFd, 1);
        ::dup2(logFd, 2);
        ::execvp(args[0], args.data());
        const int e = errno;
        (void)!::write(errPipe[1], &e, sizeof e);
        ::_exit(127);
    }
    ::close(logFd);
    ::close(errPipe[1]);
    // The pipe closes on a successful exec (CLOEXEC) or carries exec's errno.
    int childErr = 0;
    ssize_t n = 0;
    do {
        n = ::read(errPipe[0], &childErr, sizeof childErr);
    } while (n < 0 && errno == EINTR);
    ::close(errPipe[0]);
    pid_ = pid;
    if (n == static_cast<ssize_t>(sizeof childErr)) {
        (void)waitExit(1000);
        pid_ = -1;
        const std::string hint = childErr == ENOENT && !missingHint.empty() ? " (" + missingHint + ")" : "";
        throw PilError("cannot run '" + argv[0] + "': " + std::strerror(childErr) + hint);
    }
}

bool ChildProcess::running() {
    if (pid_ < 0) return false;
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
        record(st);
        return false;
    }
    return true;
}

bool ChildProcess::waitExit(int ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (running()) {
        if (std::chrono::steady_clock::now() >= deadline) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

void ChildProcess::kill() {
    if (pid_ < 0 || !running()) return;
    ::kill(pid_, SIGKILL);
    int st = 0;
    while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
    }
    record(st);
    killed_ = true;
}

std::string ChildProcess::describeExit() const {
    if (signal_ != 0) return "was killed by signal " + std::to_string(signal_);
    return "exited with status " + std::to_string(status_);
}

void ChildProcess::record(int waitStatus) {
    exited_ = true;
    pid_ = -1;
    if (WIFEXITED(waitStatus)) {
        status_ = WEXITSTATUS(waitStatus);
    } else if (WIFSIGNALED(waitStatus)) {
        signal_ = WTERMSIG(waitStatus);
        status_ = 128 + signal_;
    }
}

}  // namespace fsmc::pil

// fsmc-pil: processor-in-the-loop. The flight-controller firmware image runs on an emulated
// Cortex-M4 (QEMU's netduinoplus2, an STM32F405); its USART1 carries the protocol's CAN frames as
// SLCAN lines to this process, which is the vehicle: the same VehicleNode as fsmc-plant and
// fsmc-sil --transport can, in lock-step (sensors of step k out, step k's MOMENT_CMD in, then the
// plant's step). Writes config.json, trajectory.csv, summary.json (with the firmware's FSMC-STATS
// under "pil") and qemu.log (QEMU's and the firmware's console: semihosting output).
//
//   fsmc-pil --image build/stm32f4/fsmc-fw-q16.elf --no-noise --out out/pil/q16
//   fsmc-pil --image build/stm32f4/fsmc-fw-float.elf --icount 3 --out out/pil/float
//
// The handshake on the serial line (SLCAN, Lawicel command set):
//   host: "V\r" every 50 ms until the firmware answers "Vhhss\r" (QEMU drops bytes that arrive
//         before the firmware enables its USART, so the first ones are lost);
//   host: "S8\r" (1 Mbit/s), firmware: "\r";  host: "O\r" (open), firmware: "\r";
//   frames both ways ("tIIILDD..\r"; the firmware may answer each with "z\r");
//   host: "C\r" (close), firmware: "\r", prints "FSMC-STATS key=value ..." and exits through
//         semihosting with status 0.
#include "fsmc/hal/linux/slcan_bus.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sha256.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using fsmc::hal::linux_can::SlcanBus;

constexpr const char* kProg = "fsmc-pil";

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError(kProg, msg, code); }

/// A failure of the run: one sentence, reported by main() after QEMU has been stopped.
struct PilError : std::runtime_error {
    explicit PilError(const std::string& m, int c = 1) : std::runtime_error(m), code(c) {}
    int code;
};

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// A private temporary folder for the socket, removed on exit.
class TempDir {
public:
    TempDir() {
        std::string base = "/tmp";
        std::error_code ec;
        const fs::path t = fs::temp_directory_path(ec);
        if (!ec && t.string().size() < 60) base = t.string();  // a UNIX socket path has 107 characters
        std::string tmpl = base + "/fsmc-pil-XXXXXX";
        std::vector<char> buf(tmpl.begin(), tmpl.end());
        buf.push_back('\0');
        if (::mkdtemp(buf.data()) == nullptr) {
            throw PilError("cannot create a temporary folder in " + base + ": " + std::strerror(errno));
        }
        path_ = buf.data();
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    [[nodiscard]] const fs::path& path() const noexcept { return path_; }

private:
    fs::path path_;
};

/// QEMU as a child process: its own process group, killed when this process dies (PDEATHSIG) and
/// by the destructor, so it is never left running.
class QemuProcess {
public:
    QemuProcess() = default;
    QemuProcess(const QemuProcess&) = delete;
    QemuProcess& operator=(const QemuProcess&) = delete;
    ~QemuProcess() { kill(); }

    /// Start `argv` with stdout and stderr into `logPath`, stdin from /dev/null.
    void start(const std::vector<std::string>& argv, const fs::path& logPath) {
        const int logFd = ::open(logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (logFd < 0) throw PilError("cannot create " + logPath.string() + ": " + std::strerror(errno));
        int errPipe[2];
        if (::pipe2(errPipe, O_CLOEXEC) != 0) {
            ::close(logFd);
            throw PilError(std::string("cannot create a pipe: ") + std::strerror(errno));
        }
        std::vector<char*> args;
        for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        const pid_t parent = ::getpid();
        const pid_t pid = ::fork();
        if (pid < 0) {
            ::close(logFd);
            ::close(errPipe[0]);
            ::close(errPipe[1]);
            throw PilError(std::string("cannot start QEMU (fork): ") + std::strerror(errno));
        }
        if (pid == 0) {
            // Child: only async-signal-safe calls until exec.
            ::prctl(PR_SET_PDEATHSIG, SIGKILL);
            if (::getppid() != parent) ::_exit(127);
            ::setpgid(0, 0);  // a Ctrl-C on the terminal reaches fsmc-pil, which stops QEMU itself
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
            std::string hint = childErr == ENOENT ? " (install it: apt-get install qemu-system-arm, or pass --qemu PATH)" : "";
            throw PilError("cannot run '" + argv[0] + "': " + std::strerror(childErr) + hint);
        }
    }

    /// True while the process runs; records the exit status once it has ended.
    bool running() {
        if (pid_ < 0) return false;
        int st = 0;
        const pid_t r = ::waitpid(pid_, &st, WNOHANG);
        if (r == pid_) {
            record(st);
            return false;
        }
        return true;
    }

    /// Wait up to `ms` for the process to end. True if it has.
    bool waitExit(int ms) {
        const auto deadline = Clock::now() + std::chrono::milliseconds(ms);
        while (running()) {
            if (Clock::now() >= deadline) return false;
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        return true;
    }

    /// SIGKILL and reap, if still running.
    void kill() {
        if (pid_ < 0 || !running()) return;
        ::kill(pid_, SIGKILL);
        int st = 0;
        while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
        }
        record(st);
        killed_ = true;
    }

    [[nodiscard]] bool started() const noexcept { return pid_ >= 0 || exited_; }
    [[nodiscard]] bool exited() const noexcept { return exited_; }
    [[nodiscard]] bool killedByUs() const noexcept { return killed_; }
    /// Exit code, or 128 + signal number.
    [[nodiscard]] int exitStatus() const noexcept { return status_; }
    [[nodiscard]] std::string describeExit() const {
        if (signal_ != 0) return "was killed by signal " + std::to_string(signal_);
        return "exited with status " + std::to_string(status_);
    }

private:
    void record(int st) {
        exited_ = true;
        pid_ = -1;
        if (WIFEXITED(st)) {
            status_ = WEXITSTATUS(st);
        } else if (WIFSIGNALED(st)) {
            signal_ = WTERMSIG(st);
            status_ = 128 + signal_;
        }
    }

    pid_t pid_ = -1;
    bool exited_ = false;
    bool killed_ = false;
    int status_ = 0;
    int signal_ = 0;
};

std::string readFile(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

/// The last non-empty line of QEMU's console, for error messages ("" if none).
std::string lastLogLine(const fs::path& log) {
    const std::string text = readFile(log);
    std::string last;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (!line.empty()) last = line;
    }
    if (last.size() > 200) last = last.substr(0, 200) + "...";
    return last;
}

std::string consoleHint(const fs::path& log) {
    const std::string l = lastLogLine(log);
    return l.empty() ? " (QEMU printed nothing; see " + log.string() + ")" : " (last console line: \"" + l + "\")";
}

/// Why the serial line closed: QEMU usually exits right after; say how, with its last words.
std::string closedLine(QemuProcess& qemu, const fs::path& log, const std::string& when) {
    const bool ended = qemu.waitExit(500);
    return "QEMU closed the serial line " + when + (ended ? " and " + qemu.describeExit() : std::string()) +
           consoleHint(log);
}

/// A value of the firmware's key=value pairs as JSON: an integer, a number, or the text.
nlohmann::json valueJson(const std::string& v) {
    std::int64_t i = 0;
    const char* b = v.data();
    const char* e = v.data() + v.size();
    if (!v.empty()) {
        auto [p, ec] = std::from_chars(b, e, i);
        if (ec == std::errc() && p == e) return i;
        char* end = nullptr;
        const double d = std::strtod(v.c_str(), &end);
        if (end == v.c_str() + v.size() && std::isfinite(d)) return d;
    }
    return v;
}

/// What follows a marker ("FSMC-READY", "FSMC-STATS") on the console: key=value pairs and bare words.
struct MarkerLine {
    nlohmann::json pairs = nlohmann::json::object();
    std::vector<std::string> words;
};

/// The last console line that has `marker` as a word (nullopt if there is none).
std::optional<MarkerLine> findMarker(const std::string& console, const std::string& marker) {
    std::optional<MarkerLine> out;
    std::istringstream in(console);
    for (std::string line; std::getline(in, line);) {
        while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
        const auto at = line.find(marker);
        if (at == std::string::npos) continue;
        const std::size_t after = at + marker.size();
        if (after < line.size() && line[after] != ' ' && line[after] != '\t') continue;  // FSMC-READYX
        MarkerLine m;
        std::istringstream words(line.substr(after));
        for (std::string w; words >> w;) {
            const auto eq = w.find('=');
            if (eq == std::string::npos || eq == 0) {
                m.words.push_back(w);
            } else {
                m.pairs[w.substr(0, eq)] = valueJson(w.substr(eq + 1));
            }
        }
        out = std::move(m);
    }
    return out;
}

/// The arithmetic the firmware reports ("float" or "q16"): FSMC-READY's bare word or numeric=,
/// or FSMC-STATS' image= / numeric=. Empty when it says nothing recognisable.
std::string reportedNumeric(const std::optional<MarkerLine>& ready, const std::optional<MarkerLine>& stats) {
    auto known = [](const std::string& v) { return v == "float" || v == "q16"; };
    auto fromPairs = [&](const nlohmann::json& p) -> std::string {
        for (const char* key : {"numeric", "image"}) {
            if (p.contains(key) && p[key].is_string() && known(p[key].get<std::string>())) return p[key];
        }
        return {};
    };
    if (ready) {
        for (const auto& w : ready->words) {
            if (known(w)) return w;
        }
        if (auto v = fromPairs(ready->pairs); !v.empty()) return v;
    }
    if (stats) return fromPairs(stats->pairs);
    return {};
}

struct Options {
    std::string image, configPath, outDir = "out/pil", qemu = "qemu-system-arm";
    std::optional<double> duration, noiseDbw;
    std::optional<std::uint64_t> seed;
    std::optional<int> icount;
    bool noNoise = false, quiet = false;
    double timeoutS = 600.0;
    double readyTimeoutS = 30.0;
    int replyTimeoutMs = 5000;
};

void checkStop() {
    if (fsmc::sim::gStopRequested) throw PilError("interrupted", 130);
}

/// Send `cmd` and wait for the firmware's OK ('\r'); an error answer ('\a') or silence fails.
/// Frames that arrive meanwhile are dropped (none are expected while the channel is closed).
void commandWithAck(SlcanBus& bus, QemuProcess& qemu, const char* cmd, int timeoutMs, const fs::path& log) {
    const auto acks = bus.slcanCounters().acks;
    const auto nacks = bus.slcanCounters().nacks;
    const std::string shown = std::string(cmd).substr(0, std::strlen(cmd) - 1);
    if (!bus.sendCommand(cmd, timeoutMs)) {
        throw PilError("cannot send '" + shown + "' to the firmware: " +
                       (bus.peerClosed() ? std::string("QEMU closed the serial line") : std::strerror(bus.lastErrno())));
    }
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
    for (;;) {
        fsmc::hal::CanFrame f{};
        while (bus.receive(f) == fsmc::hal::IoResult::Done) {
        }
        if (bus.slcanCounters().nacks != nacks) throw PilError("the firmware refused '" + shown + "' (answered BEL)");
        if (bus.slcanCounters().acks != acks) return;
        if (bus.peerClosed()) throw PilError(closedLine(qemu, log, "after '" + shown + "'"));
        if (!qemu.running()) throw PilError("QEMU " + qemu.describeExit() + " after '" + shown + "'" + consoleHint(log));
        checkStop();
        if (Clock::now() >= deadline) {
            throw PilError("the firmware did not answer '" + shown + "' within " + std::to_string(timeoutMs) +
                           " ms (an SLCAN device answers '\\r')");
        }
        (void)bus.waitReadable(10);
    }
}

int run(const Options& o) {
    // ---- configuration
    fsmc::sim::SilConfig cfg = fsmc::sim::defaultConfig();
    if (!o.configPath.empty()) cfg = fsmc::sim::loadConfigFile(o.configPath, cfg);
    nlohmann::json patch = nlohmann::json::object();
    if (o.duration) patch["duration"] = *o.duration;
    if (o.seed) patch["seed"] = *o.seed;
    if (o.noiseDbw) patch["noise_dbw"] = *o.noiseDbw;
    if (o.noNoise) patch["noise_dbw"] = nullptr;
    patch["transport"] = "can";  // in the loop everything crosses the (serial) CAN link
    cfg = fsmc::sim::fromJson(patch, cfg);

    std::error_code ec;
    const fs::path image = fs::absolute(o.image, ec);
    if (fs::is_directory(image, ec)) throw PilError("firmware image '" + o.image + "' is a directory, not an ELF file");
    if (!fs::is_regular_file(image, ec)) {
        throw PilError("firmware image '" + o.image +
                       "' not found (build it: cmake --preset stm32f4 && cmake --build --preset stm32f4)");
    }
    const fs::path outDir = o.outDir;
    fs::create_directories(outDir, ec);
    if (ec) throw PilError("cannot create " + outDir.string() + ": " + ec.message());
    const fs::path log = outDir / "qemu.log";

    // ---- QEMU
    TempDir tmp;
    const fs::path sock = tmp.path() / "slcan.sock";
    std::vector<std::string> argv = {o.qemu,
                                     "-M", "netduinoplus2",
                                     "-nographic",
                                     "-monitor", "none",
                                     "-no-reboot",
                                     "-kernel", image.string(),
                                     "-semihosting-config", "enable=on,target=native",
                                     "-chardev", "socket,id=slcan,path=" + sock.string() + ",server=on,wait=off",
                                     "-serial", "chardev:slcan"};
    if (o.icount) {
        argv.push_back("-icount");
        argv.push_back("shift=" + std::to_string(*o.icount));
    }
    fsmc::sim::installStopHandlers();
    const auto wallStart = Clock::now();
    const auto runDeadline = wallStart + std::chrono::milliseconds(static_cast<long long>(o.timeoutS * 1000.0));
    auto checkBudget = [&](const std::string& where) {
        if (Clock::now() >= runDeadline) {
            throw PilError("the run took longer than --timeout " + std::to_string(static_cast<long long>(o.timeoutS)) +
                           " s (" + where + ")");
        }
    };
    QemuProcess qemu;
    qemu.start(argv, log);

    // ---- connect to QEMU's socket (it appears once QEMU is listening)
    const auto readyDeadline =
        std::min(runDeadline, wallStart + std::chrono::milliseconds(static_cast<long long>(o.readyTimeoutS * 1000.0)));
    std::unique_ptr<SlcanBus> bus;
    std::string err;
    while (!bus) {
        checkStop();
        if (!qemu.running()) throw PilError("QEMU " + qemu.describeExit() + " at start-up" + consoleHint(log));
        bus = SlcanBus::open(sock.string(), err);
        if (bus) break;
        if (Clock::now() >= readyDeadline) {
            throw PilError("cannot connect to QEMU's serial socket " + sock.string() + ": " + err);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }

    // ---- wait for the firmware: "V\r" every 50 ms until a version reply comes back
    std::string version;
    std::uint64_t vSent = 0;
    auto lastV = Clock::now() - std::chrono::seconds(1);
    while (version.empty()) {
        checkStop();
        if (Clock::now() - lastV >= std::chrono::milliseconds(50)) {
            (void)bus->sendCommand("V\r", 50);
            ++vSent;
            lastV = Clock::now();
        }
        (void)bus->waitReadable(10);
        fsmc::hal::CanFrame f{};
        while (bus->receive(f) == fsmc::hal::IoResult::Done) {
        }
        fsmc::hal::linux_can::SlcanReplyLine r{};
        while (version.empty() && bus->takeReply(r)) {
            if (r.command == 'V') version = r.args.data()[0] != '\0' ? r.args.data() : "?";
        }
        if (!version.empty()) break;
        if (bus->peerClosed()) throw PilError(closedLine(qemu, log, "before the firmware answered 'V'"));
        if (!qemu.running()) {
            throw PilError("QEMU " + qemu.describeExit() + " before the firmware answered 'V'" + consoleHint(log));
        }
        if (Clock::now() >= readyDeadline) {
            throw PilError("the firmware did not answer 'V' on USART1 within " +
                           std::to_string(static_cast<long long>(o.readyTimeoutS)) + " s (" + std::to_string(vSent) +
                           " sent)" + consoleHint(log));
        }
    }
    const double handshakeS = secondsSince(wallStart);
    commandWithAck(*bus, qemu, "S8\r", 2000, log);
    commandWithAck(*bus, qemu, "O\r", 2000, log);

    // ---- lock-step, as fsmc-plant
    fsmc::sim::VehicleNode vehicle(cfg, *bus);
    fsmc::sim::Sha256 digest;
    vehicle.setCommandTap([&](const fsmc::hal::CanFrame& f) { digest.update(f.data.data(), 6); });
    const std::int64_t n = fsmc::sim::tickCount(cfg);
    const auto loop0 = Clock::now();
    std::uint64_t failuresBefore = 0;
    Clock::time_point deadline;
    (void)fsmc::sim::runSteps(
        vehicle, n,
        [&](std::int64_t k) {
            checkStop();
            checkBudget("at step " + std::to_string(k) + " of " + std::to_string(n));
            failuresBefore = vehicle.counters().sendFailures;
        },
        [&](std::int64_t k) {
            if (vehicle.counters().sendFailures != failuresBefore) {
                if (bus->peerClosed()) throw PilError(closedLine(qemu, log, "at step " + std::to_string(k)));
                throw PilError("cannot send the sensor frames of step " + std::to_string(k) + " to the firmware: " +
                               std::strerror(bus->lastErrno()));
            }
            deadline = Clock::now() + std::chrono::milliseconds(o.replyTimeoutMs);
        },
        [&](std::int64_t k) {
            if (bus->peerClosed()) throw PilError(closedLine(qemu, log, "at step " + std::to_string(k)));
            if (!qemu.running()) {
                throw PilError("QEMU " + qemu.describeExit() + " at step " + std::to_string(k) + consoleHint(log));
            }
            checkStop();
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
            if (left <= 0) {
                throw PilError("no MOMENT_CMD from the firmware within " + std::to_string(o.replyTimeoutMs) +
                               " ms at step " + std::to_string(k) + consoleHint(log));
            }
            (void)bus->waitReadable(static_cast<int>(std::min<long long>(left, 100)));
            return true;
        });
    const double loopWall = secondsSince(loop0);

    // ---- close: the firmware answers, prints FSMC-STATS and exits through semihosting
    const auto acksBefore = bus->slcanCounters().acks;
    bool closeAcked = false;
    if (bus->sendCommand("C\r", 1000)) {
        const auto deadline = Clock::now() + std::chrono::seconds(5);
        while (Clock::now() < deadline && !bus->peerClosed()) {
            fsmc::hal::CanFrame f{};
            while (bus->receive(f) == fsmc::hal::IoResult::Done) {
            }
            if (bus->slcanCounters().acks != acksBefore) {
                closeAcked = true;
                break;
            }
            if (!qemu.running()) break;
            (void)bus->waitReadable(10);
        }
    }
    const int exitWaitMs = static_cast<int>(std::clamp<long long>(
        std::chrono::duration_cast<std::chrono::milliseconds>(runDeadline - Clock::now()).count(), 1000, 10000));
    const bool exitedByItself = qemu.waitExit(exitWaitMs);
    if (!exitedByItself) qemu.kill();
    const auto slc = bus->slcanCounters();
    const auto busCounters = bus->counters();
    bus.reset();

    // ---- outputs
    const std::string console = readFile(log);
    const auto stats = findMarker(console, "FSMC-STATS");
    const auto ready = findMarker(console, "FSMC-READY");
    // The image decides the arithmetic it ran.
    if (const std::string num = reportedNumeric(ready, stats); !num.empty()) cfg.numeric = fsmc::sim::parseNumeric(num);

    fsmc::sim::SilResult r;
    fsmc::sim::takeVehicleResults(vehicle, r);
    r.commandStreamSha256 = digest.hex();
    r.wallSeconds = loopWall;
    r.framesOnWire = busCounters.txFrames + busCounters.rxFrames;

    // summary.json += "pil": the firmware's FSMC-STATS pairs and how the run went.
    nlohmann::json pil = stats ? stats->pairs : nlohmann::json::object();
    if (stats && !stats->words.empty()) pil["words"] = stats->words;
    nlohmann::json readyJson = nullptr;
    if (ready) {
        readyJson = ready->pairs;
        if (!ready->words.empty()) readyJson["words"] = ready->words;
    }
    const auto& sc = vehicle.counters();
    pil["runner"] = {
        {"image", image.string()},
        {"qemu", o.qemu},
        {"icount_shift", o.icount ? nlohmann::json(*o.icount) : nlohmann::json(nullptr)},
        {"slcan_version", version},
        {"ready", readyJson},
        {"stats_line", stats.has_value()},
        {"qemu_exit_status", exitedByItself ? nlohmann::json(qemu.exitStatus()) : nlohmann::json(nullptr)},
        {"close_acknowledged", closeAcked},
        {"handshake_wall_s", handshakeS},
        {"total_wall_s", secondsSince(wallStart)},
        {"vehicle",
         {{"commands_applied", sc.commandsApplied},
          {"commands_rejected", sc.commandsRejected},
          {"steps_without_command", sc.stepsWithoutCommand},
          {"telemetry_frames", sc.telemetryFrames},
          {"target_frames", sc.targetFrames},
          {"other_frames", sc.otherFrames}}},
        {"slcan",
         {{"bytes_read", slc.bytesRead},
          {"bytes_written", slc.bytesWritten},
          {"tx_frames", busCounters.txFrames},
          {"rx_frames", busCounters.rxFrames},
          {"tx_would_block", busCounters.txWouldBlock},
          {"rx_errors", busCounters.rxErrors},
          {"acks", slc.acks},
          {"nacks", slc.nacks},
          {"frame_acks", slc.frameAcks},
          {"replies", slc.replies},
          {"remote_frames", slc.remoteFrames},
          {"malformed_lines", slc.malformedLines},
          {"overlong_lines", slc.overlongLines}}}};
    fsmc::sim::writeRunOutputs(outDir, cfg, r, {{"pil", pil}});

    if (!exitedByItself) {
        throw PilError("QEMU did not exit within " + std::to_string(exitWaitMs / 1000) +
                       " s after 'C' and was killed (the firmware must print FSMC-STATS and exit through semihosting)" +
                       consoleHint(log));
    }
    if (qemu.exitStatus() != 0) {
        throw PilError("the firmware ended with QEMU " + qemu.describeExit() + consoleHint(log));
    }
    if (!stats) throw PilError("the firmware printed no FSMC-STATS line (see " + log.string() + ")");

    if (!o.quiet) {
        std::string statsText;
        for (const auto& [key, value] : stats->pairs.items()) {
            statsText += " " + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
        }
        std::printf("fsmc-pil: %s in QEMU%s, %lld steps in %.2f s wall (%.2f simulated s per wall s), "
                    "commands applied %llu, rejected %llu; firmware%s -> %s\n",
                    image.filename().c_str(), o.icount ? (" -icount shift=" + std::to_string(*o.icount)).c_str() : "",
                    static_cast<long long>(sc.steps), loopWall,
                    loopWall > 0 ? static_cast<double>(sc.steps) * cfg.dt() / loopWall : 0.0,
                    static_cast<unsigned long long>(sc.commandsApplied),
                    static_cast<unsigned long long>(sc.commandsRejected), statsText.c_str(), outDir.c_str());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-pil: processor-in-the-loop: the firmware image in QEMU (netduinoplus2, Cortex-M4) "
                 "against the simulated mini-UAV, CAN frames over USART1 as SLCAN"};
    Options o;
    app.add_option("--image", o.image, "Firmware ELF, e.g. build/stm32f4/fsmc-fw-q16.elf")->required();
    app.add_option("--config", o.configPath, "JSON configuration of the vehicle and scenario (as fsmc-sil's); "
                                             "the transport is always can")
        ->check(CLI::ExistingFile);
    app.add_option("--out", o.outDir, "Output folder: config.json, trajectory.csv, summary.json, qemu.log")
        ->capture_default_str();
    app.add_option("--duration", o.duration, "Simulated time [s]");
    app.add_option("--seed", o.seed, "Seed of the disturbance");
    auto* nOpt = app.add_option("--noise-dbw", o.noiseDbw, "Disturbance power [dBW]");
    app.add_flag("--no-noise", o.noNoise, "No disturbance")->excludes(nOpt);
    app.add_option("--icount", o.icount, "QEMU -icount shift=K: each instruction advances virtual time by 2^K ns")
        ->check(fsmc::sim::integerIn(0, 10));
    app.add_option("--qemu", o.qemu, "QEMU program")->capture_default_str();
    app.add_option("--timeout", o.timeoutS, "Longest wall time of the whole run [s]; QEMU is killed after it")
        ->check(fsmc::sim::numberIn(1.0, 86400.0))
        ->capture_default_str();
    app.add_option("--ready-timeout", o.readyTimeoutS, "Longest wait for the firmware's first answer [s]")
        ->check(fsmc::sim::numberIn(0.1, 3600.0))
        ->capture_default_str();
    app.add_option("--reply-timeout-ms", o.replyTimeoutMs, "Lock-step: longest wait for a step's command [ms]")
        ->check(fsmc::sim::integerIn(1, 600000))
        ->capture_default_str();
    app.add_flag("-q,--quiet", o.quiet, "Print nothing on success");
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, kProg)) return *rc;

    try {
        return run(o);
    } catch (const PilError& e) {
        return fail(e.what(), e.code);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}

// The processor-in-the-loop parts (sim_host/pil): the console's marker lines and value typing, the
// child process (exit, kill, reaping, exec failures, its log), the private temporary folder, QEMU's
// argument list, and the SLCAN link's set-up and tear-down against a fake firmware on the other end
// of a socketpair. Every case runs in well under a second.
#include "fsmc/pil/console.hpp"
#include "fsmc/pil/error.hpp"
#include "fsmc/pil/process.hpp"
#include "fsmc/pil/qemu.hpp"
#include "fsmc/pil/slcan_link.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

// Set by SIGINT/SIGTERM (fsmc/sim/cli_common.hpp, in fsmc_sim_cli, which fsmc_pil links privately).
namespace fsmc::sim {
extern std::atomic<bool> gStopRequested;
}

namespace {

namespace fs = std::filesystem;
using fsmc::pil::ChildProcess;
using fsmc::pil::Clock;
using fsmc::pil::consoleHint;
using fsmc::pil::consoleValue;
using fsmc::pil::findMarker;
using fsmc::pil::lastLogLine;
using fsmc::pil::MarkerLine;
using fsmc::pil::PilError;
using fsmc::pil::qemuArgv;
using fsmc::pil::QemuOptions;
using fsmc::pil::reportedNumeric;
using fsmc::pil::SlcanBus;
using fsmc::pil::TempDir;
using namespace std::chrono_literals;

void writeText(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
}

/// The PilError `f` throws, as "CODE: MESSAGE" ("no error" when it returns).
template <typename F>
std::string errorOf(F&& f) {
    try {
        f();
    } catch (const PilError& e) {
        return std::to_string(e.code) + ": " + e.what();
    }
    return "no error";
}

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// ---- console ---------------------------------------------------------------------------------

TEST(PilConsole, ValuesAreIntegersNumbersOrText) {
    EXPECT_TRUE(consoleValue("42").is_number_integer());
    EXPECT_EQ(consoleValue("42"), 42);
    EXPECT_EQ(consoleValue("-7"), -7);
    EXPECT_TRUE(consoleValue("+5").is_number_integer());
    EXPECT_EQ(consoleValue("9223372036854775807"), INT64_MAX);
    EXPECT_TRUE(consoleValue("1.5").is_number_float());
    EXPECT_EQ(consoleValue("1.5"), 1.5);
    EXPECT_EQ(consoleValue("2e3"), 2000.0);
    EXPECT_TRUE(consoleValue("2e3").is_number_float());
    // Past int64: still a number, not an integer.
    EXPECT_TRUE(consoleValue("99999999999999999999").is_number_float());
    for (const char* text : {"1e999", "abc", "nan", "inf", "", "0x10", "1,5", "12ms", "++1"}) {
        const auto v = consoleValue(text);
        ASSERT_TRUE(v.is_string()) << text << " -> " << v.dump();
        EXPECT_EQ(v.get<std::string>(), text);
    }
}

TEST(PilConsole, TheLastMarkerLineWins) {
    const std::string console =
        "qemu-system-arm: warning: nothing to see\n"
        "FSMC-READY q16\n"
        "FSMC-STATS image=q16 ticks=10 law_cycles_mean=812.5\n"
        "some other line\r\n"
        "FSMC-STATS image=q16 ticks=10000 stack=1120 note=ok =odd done\r\n"
        "trailing text\n";
    const auto stats = findMarker(console, "FSMC-STATS");
    ASSERT_TRUE(stats.has_value());
    EXPECT_EQ(stats->pairs.dump(), R"({"image":"q16","note":"ok","stack":1120,"ticks":10000})");
    EXPECT_EQ(stats->words, (std::vector<std::string>{"=odd", "done"}));
    EXPECT_FALSE(stats->pairs.contains("law_cycles_mean"));  // the earlier line is not merged in

    const auto ready = findMarker(console, "FSMC-READY");
    ASSERT_TRUE(ready.has_value());
    EXPECT_EQ(ready->words, std::vector<std::string>{"q16"});
    EXPECT_TRUE(ready->pairs.empty());
}

TEST(PilConsole, TheMarkerMustEndInABlankOrTheLine) {
    EXPECT_FALSE(findMarker("FSMC-READYX float\n", "FSMC-READY").has_value());
    EXPECT_FALSE(findMarker("no markers here\n", "FSMC-READY").has_value());
    EXPECT_FALSE(findMarker("", "FSMC-READY").has_value());

    const auto late = findMarker("FSMC-READY float\nFSMC-READYX q16\n", "FSMC-READY");
    ASSERT_TRUE(late.has_value());
    EXPECT_EQ(late->words, std::vector<std::string>{"float"});  // the X line is not a later marker

    const auto bare = findMarker("FSMC-READY\n", "FSMC-READY");
    ASSERT_TRUE(bare.has_value());
    EXPECT_TRUE(bare->words.empty());

    const auto tabbed = findMarker("[fw] FSMC-READY\tnumeric=q16 k=\n", "FSMC-READY");
    ASSERT_TRUE(tabbed.has_value());
    EXPECT_EQ(tabbed->pairs["numeric"], "q16");
    EXPECT_EQ(tabbed->pairs["k"], "");
}

TEST(PilConsole, ReportedNumeric) {
    auto line = [](const std::string& text, const std::string& marker) { return findMarker(text, marker); };
    const std::optional<MarkerLine> none;
    EXPECT_EQ(reportedNumeric(line("FSMC-READY q16\n", "FSMC-READY"), none), "q16");
    EXPECT_EQ(reportedNumeric(line("FSMC-READY numeric=float\n", "FSMC-READY"), none), "float");
    EXPECT_EQ(reportedNumeric(none, line("FSMC-STATS image=float ticks=3\n", "FSMC-STATS")), "float");
    EXPECT_EQ(reportedNumeric(none, line("FSMC-STATS numeric=q16 image=float\n", "FSMC-STATS")), "q16");
    // READY's bare word before STATS; a READY that says nothing known leaves it to STATS.
    EXPECT_EQ(reportedNumeric(line("FSMC-READY float\n", "FSMC-READY"), line("FSMC-STATS image=q16\n", "FSMC-STATS")),
              "float");
    EXPECT_EQ(reportedNumeric(line("FSMC-READY v2\n", "FSMC-READY"), line("FSMC-STATS image=q16\n", "FSMC-STATS")),
              "q16");
    EXPECT_EQ(reportedNumeric(none, line("FSMC-STATS image=f32\n", "FSMC-STATS")), "");
    EXPECT_EQ(reportedNumeric(none, line("FSMC-STATS image=16\n", "FSMC-STATS")), "");  // a number, not a name
    EXPECT_EQ(reportedNumeric(none, none), "");
}

TEST(PilConsole, LastLogLineAndHint) {
    TempDir dir;
    const fs::path log = dir.path() / "qemu.log";
    writeText(log, "first\r\nsecond  \r\n\n   \n");
    EXPECT_EQ(lastLogLine(log), "second");
    EXPECT_EQ(consoleHint(log), " (last console line: \"second\")");

    writeText(log, "a\n" + std::string(300, 'x') + "\n");
    EXPECT_EQ(lastLogLine(log), std::string(200, 'x') + "...");

    writeText(log, "");
    EXPECT_EQ(lastLogLine(log), "");
    EXPECT_EQ(consoleHint(log), " (QEMU printed nothing; see " + log.string() + ")");
    const fs::path missing = dir.path() / "none.log";
    EXPECT_EQ(consoleHint(missing), " (QEMU printed nothing; see " + missing.string() + ")");
}

// ---- QEMU's command line ---------------------------------------------------------------------

TEST(PilQemu, ArgvForTheDefaultBoard) {
    QemuOptions o;
    o.image = "/fw/fsmc-fw-q16.elf";
    o.udpHostPort = 40001;
    o.udpQemuPort = 40002;
    EXPECT_EQ(qemuArgv(o), (std::vector<std::string>{
                               "qemu-system-arm", "-M", "netduinoplus2", "-nographic", "-monitor", "none",
                               "-no-reboot", "-kernel", "/fw/fsmc-fw-q16.elf", "-semihosting-config",
                               "enable=on,target=native", "-echr", "256", "-chardev",
                               "udp,id=slcan,host=127.0.0.1,port=40001,localaddr=127.0.0.1,localport=40002,mux=on",
                               "-serial", "chardev:slcan", "-serial", "null"}));
}

// USART2 (the image's MAVLink telemetry line) is the second -serial: to the ground station's UDP
// port from QEMU's own, or nowhere.
TEST(PilQemu, ArgvWithTheMavlinkLineOnUsart2) {
    QemuOptions o;
    o.image = "/fw/fsmc-fw-q16.elf";
    o.udpHostPort = 40001;
    o.udpQemuPort = 40002;
    o.mavlink = fsmc::pil::MavlinkUdp{"127.0.0.1", 14550, "127.0.0.1", 40003};
    o.icountShift = 3;
    EXPECT_EQ(qemuArgv(o), (std::vector<std::string>{
                               "qemu-system-arm", "-M", "netduinoplus2", "-nographic", "-monitor", "none",
                               "-no-reboot", "-kernel", "/fw/fsmc-fw-q16.elf", "-semihosting-config",
                               "enable=on,target=native", "-echr", "256", "-chardev",
                               "udp,id=slcan,host=127.0.0.1,port=40001,localaddr=127.0.0.1,localport=40002,mux=on",
                               "-serial", "chardev:slcan", "-chardev",
                               "udp,id=mavlink,host=127.0.0.1,port=14550,localaddr=127.0.0.1,localport=40003",
                               "-serial", "chardev:mavlink", "-icount", "shift=3"}));
}

TEST(PilQemu, MavlinkSpecIsAUdpAddressWithAFreeLocalPort) {
    const fsmc::pil::MavlinkUdp m = fsmc::pil::mavlinkUdpFromSpec("udp:127.0.0.1:14550");
    EXPECT_EQ(m.host, "127.0.0.1");
    EXPECT_EQ(m.port, 14550);
    EXPECT_EQ(m.localAddr, "127.0.0.1");
    EXPECT_GE(m.localPort, 1);
    EXPECT_LE(m.localPort, 65535);
    // A name resolves to its address; a loopback one keeps QEMU's end on 127.0.0.1.
    const fsmc::pil::MavlinkUdp l = fsmc::pil::mavlinkUdpFromSpec("udp:localhost:65535");
    EXPECT_EQ(l.host, "127.0.0.1");
    EXPECT_EQ(l.port, 65535);
    EXPECT_EQ(l.localAddr, "127.0.0.1");
    // Another host: QEMU's socket on every address (127.0.0.1 could not reach it).
    const fsmc::pil::MavlinkUdp r = fsmc::pil::mavlinkUdpFromSpec("udp:192.0.2.7:14550");
    EXPECT_EQ(r.host, "192.0.2.7");
    EXPECT_EQ(r.localAddr, "0.0.0.0");
}

TEST(PilQemu, BadMavlinkSpecsAreOneSentenceEach) {
    // The host programs' syntax and sentences (fsmc::sim::parseMavlinkAddress), prefixed "--mavlink".
    const auto err = [](const std::string& spec) { return errorOf([&] { (void)fsmc::pil::mavlinkUdpFromSpec(spec); }); };
    const std::string hint = " (e.g. udp:127.0.0.1:14550)";
    EXPECT_EQ(err("tcp:127.0.0.1:5760"), "1: --mavlink 'tcp:127.0.0.1:5760' is not udp:HOST:PORT: scheme 'tcp' is not udp "
                                         "(the host's ground station link is UDP)" + hint);
    EXPECT_EQ(err("udp:127.0.0.1"), "1: --mavlink 'udp:127.0.0.1' is not udp:HOST:PORT: no port" + hint);
    EXPECT_EQ(err("udp::14550"), "1: --mavlink 'udp::14550' is not udp:HOST:PORT: no host" + hint);
    EXPECT_EQ(err("udp:127.0.0.1:0"), "1: --mavlink 'udp:127.0.0.1:0' is not udp:HOST:PORT: port 0 is outside 1..65535" + hint);
    EXPECT_EQ(err("udp:127.0.0.1:14x"), "1: --mavlink 'udp:127.0.0.1:14x' is not udp:HOST:PORT: port '14x' is not a number" + hint);
    EXPECT_EQ(err("udp:[::1]:14550"), "1: --mavlink 'udp:[::1]:14550' is not udp:HOST:PORT: an IPv6 address; the link is "
                                      "IPv4 only" + hint);
}

TEST(PilQemu, ArgvForTheUnixSocket) {
    QemuOptions o;
    o.image = "/fw/fsmc-fw-q16.elf";
    o.link = fsmc::pil::SerialLink::Unix;
    o.socketPath = "/tmp/fsmc-pil-abc/slcan.sock";
    EXPECT_EQ(qemuArgv(o), (std::vector<std::string>{
                               "qemu-system-arm", "-M", "netduinoplus2", "-nographic", "-monitor", "none",
                               "-no-reboot", "-kernel", "/fw/fsmc-fw-q16.elf", "-semihosting-config",
                               "enable=on,target=native", "-echr", "256", "-chardev",
                               "socket,id=slcan,path=/tmp/fsmc-pil-abc/slcan.sock,server=on,wait=off,mux=on", "-serial",
                               "chardev:slcan", "-serial", "null"}));
}

TEST(PilQemu, ArgvForAnotherBoardWithIcount) {
    QemuOptions o;
    o.program = "/opt/qemu/bin/qemu-system-arm";
    o.machine = "netduino2";
    o.image = "/fw/f2.elf";
    o.link = fsmc::pil::SerialLink::Unix;
    o.socketPath = "/s/l.sock";
    o.icountShift = 3;
    EXPECT_EQ(qemuArgv(o), (std::vector<std::string>{
                               "/opt/qemu/bin/qemu-system-arm", "-M", "netduino2", "-nographic", "-monitor", "none",
                               "-no-reboot", "-kernel", "/fw/f2.elf", "-semihosting-config", "enable=on,target=native",
                               "-echr", "256", "-chardev", "socket,id=slcan,path=/s/l.sock,server=on,wait=off,mux=on",
                               "-serial", "chardev:slcan", "-serial", "null", "-icount", "shift=3"}));
    o.icountShift = 0;  // present, not "unset"
    const auto a = qemuArgv(o);
    ASSERT_GE(a.size(), 2u);
    EXPECT_EQ(a[a.size() - 2], "-icount");
    EXPECT_EQ(a.back(), "shift=0");
}

TEST(PilQemu, MachineReadFromTheImage) {
    const auto dir = std::filesystem::temp_directory_path() / ("fsmc-pil-machine-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    auto write = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir / name, std::ios::binary) << bytes;
        return dir / name;
    };
    using namespace std::string_literals;
    EXPECT_EQ(fsmc::pil::machineOfImage(write("m3.elf", "\x7f" "ELF\0\0junk FSMC-QEMU-MACHINE=netduino2\0more"s)),
              std::optional<std::string>("netduino2"));
    EXPECT_EQ(fsmc::pil::machineOfImage(write("m4.elf", "FSMC-QEMU-MACHINE=netduinoplus2\0"s)),
              std::optional<std::string>("netduinoplus2"));
    EXPECT_FALSE(fsmc::pil::machineOfImage(write("none.elf", "\x7f" "ELF no tag here\0"s)));
    EXPECT_FALSE(fsmc::pil::machineOfImage(write("empty-name.elf", "FSMC-QEMU-MACHINE=\0"s)));
    EXPECT_FALSE(fsmc::pil::machineOfImage(write("unterminated.elf", "FSMC-QEMU-MACHINE=netduino2"s)));
    EXPECT_FALSE(fsmc::pil::machineOfImage(dir / "missing.elf"));
    std::filesystem::remove_all(dir);
}

TEST(PilQemu, SensorSourceReadFromTheImage) {
    const auto dir = std::filesystem::temp_directory_path() / ("fsmc-pil-sensors-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    auto write = [&](const std::string& name, const std::string& bytes) {
        std::ofstream(dir / name, std::ios::binary) << bytes;
        return dir / name;
    };
    using namespace std::string_literals;
    // Both tags in one section, as main.cpp leaves them: each read apart.
    const auto imu = write("imu.elf", "\x7f" "ELF\0FSMC-QEMU-MACHINE=netduino2\0FSMC-SENSORS=imu\0tail"s);
    EXPECT_EQ(fsmc::pil::sensorsOfImage(imu), std::optional<std::string>("imu"));
    EXPECT_EQ(fsmc::pil::machineOfImage(imu), std::optional<std::string>("netduino2"));
    EXPECT_EQ(fsmc::pil::sensorsOfImage(write("state.elf", "FSMC-SENSORS=state\0FSMC-QEMU-MACHINE=netduinoplus2\0"s)),
              std::optional<std::string>("state"));
    EXPECT_FALSE(fsmc::pil::sensorsOfImage(write("old.elf", "FSMC-QEMU-MACHINE=netduinoplus2\0"s)));  // before the tag
    EXPECT_FALSE(fsmc::pil::sensorsOfImage(dir / "missing.elf"));
    std::filesystem::remove_all(dir);
    // The tag's rules: the first one, NUL-terminated, 1-64 characters.
    EXPECT_EQ(fsmc::pil::imageTag("A=x\0A=y\0"s, "A"), std::optional<std::string>("x"));
    EXPECT_FALSE(fsmc::pil::imageTag("A=\0"s, "A"));
    EXPECT_FALSE(fsmc::pil::imageTag("A=x"s, "A"));
    EXPECT_EQ(fsmc::pil::imageTag("A=" + std::string(64, 'k') + "\0"s, "A"), std::optional<std::string>(std::string(64, 'k')));
    EXPECT_FALSE(fsmc::pil::imageTag("A=" + std::string(65, 'k') + "\0"s, "A"));
}

// ---- TempDir and ChildProcess ----------------------------------------------------------------

TEST(PilProcess, TempDirIsPrivateShortAndRemoved) {
    fs::path kept;
    {
        TempDir dir;
        kept = dir.path();
        EXPECT_TRUE(fs::is_directory(kept));
        EXPECT_EQ(kept.filename().string().rfind("fsmc-pil-", 0), 0u) << kept;
        EXPECT_LT((kept / "slcan.sock").string().size(), sizeof(sockaddr_un::sun_path));
        struct stat st {};
        ASSERT_EQ(::stat(kept.c_str(), &st), 0);
        EXPECT_EQ(st.st_mode & 0777, 0700u);
        writeText(kept / "file", "x");
        fs::create_directory(kept / "sub");
        writeText(kept / "sub" / "more", "y");
        TempDir other("other");
        EXPECT_NE(other.path(), kept);
        EXPECT_EQ(other.path().filename().string().rfind("other-", 0), 0u);
    }
    EXPECT_FALSE(fs::exists(kept));
}

TEST(PilProcess, ExitStatusAndLog) {
    TempDir dir;
    const fs::path log = dir.path() / "child.log";
    ChildProcess c;
    EXPECT_FALSE(c.started());
    c.start({"/bin/sh", "-c", "echo to-stdout; echo to-stderr >&2; exit 3"}, log);
    EXPECT_TRUE(c.started());
    ASSERT_TRUE(c.waitExit(2000));
    EXPECT_FALSE(c.running());
    EXPECT_TRUE(c.exited());
    EXPECT_FALSE(c.killedByUs());
    EXPECT_EQ(c.exitStatus(), 3);
    EXPECT_EQ(c.describeExit(), "exited with status 3");
    EXPECT_EQ(c.pid(), -1);
    EXPECT_EQ(fsmc::pil::readFile(log), "to-stdout\nto-stderr\n");
}

TEST(PilProcess, KillStopsAndReapsTheChild) {
    TempDir dir;
    ChildProcess c;
    c.start({"sleep", "30"}, dir.path() / "child.log");  // found in PATH
    const pid_t pid = c.pid();
    ASSERT_GT(pid, 0);
    EXPECT_TRUE(c.running());
    EXPECT_EQ(::getpgid(pid), pid) << "its own process group";
    const auto t0 = Clock::now();
    c.kill();
    EXPECT_LT(msSince(t0), 500.0);
    EXPECT_FALSE(c.running());
    EXPECT_TRUE(c.killedByUs());
    EXPECT_EQ(c.exitStatus(), 128 + SIGKILL);
    EXPECT_EQ(c.describeExit(), "was killed by signal 9");
    int st = 0;
    errno = 0;
    EXPECT_EQ(::waitpid(pid, &st, WNOHANG), -1) << "reaped already";
    EXPECT_EQ(errno, ECHILD);
    c.kill();  // again: nothing happens
    EXPECT_EQ(c.exitStatus(), 128 + SIGKILL);
}

TEST(PilProcess, ASignalFromElsewhereIsNotKilledByUs) {
    TempDir dir;
    ChildProcess c;
    c.start({"sleep", "30"}, dir.path() / "child.log");
    ASSERT_EQ(::kill(c.pid(), SIGTERM), 0);
    ASSERT_TRUE(c.waitExit(2000));
    EXPECT_FALSE(c.killedByUs());
    EXPECT_EQ(c.exitStatus(), 128 + SIGTERM);
    EXPECT_EQ(c.describeExit(), "was killed by signal 15");
}

TEST(PilProcess, TheDestructorKillsTheChild) {
    TempDir dir;
    pid_t pid = -1;
    {
        ChildProcess c;
        c.start({"sleep", "30"}, dir.path() / "child.log");
        pid = c.pid();
        ASSERT_GT(pid, 0);
    }
    errno = 0;
    EXPECT_EQ(::kill(pid, 0), -1);
    EXPECT_EQ(errno, ESRCH) << "killed and reaped";
}

TEST(PilProcess, ExecFailuresAreOneSentence) {
    TempDir dir;
    const fs::path log = dir.path() / "child.log";
    const std::string hint = "install it: apt-get install qemu-system-arm, or pass --qemu PATH";
    {
        ChildProcess c;
        EXPECT_EQ(errorOf([&] { c.start({"/nonexistent/qemu-system-arm", "-M", "x"}, log, hint); }),
                  "1: cannot run '/nonexistent/qemu-system-arm': No such file or directory (" + hint + ")");
        EXPECT_FALSE(c.running());
        EXPECT_EQ(c.pid(), -1);
        EXPECT_EQ(c.exitStatus(), 127);  // the forked child's _exit, reaped
    }
    {
        ChildProcess c;  // a name looked up in PATH; no hint given
        EXPECT_EQ(errorOf([&] { c.start({"fsmc-no-such-program-xyz"}, log); }),
                  "1: cannot run 'fsmc-no-such-program-xyz': No such file or directory");
    }
    {
        ChildProcess c;  // another errno: no hint
        EXPECT_EQ(errorOf([&] { c.start({dir.path().string()}, log, hint); }),
                  "1: cannot run '" + dir.path().string() + "': Permission denied");
    }
    {
        ChildProcess c;
        const fs::path badLog = dir.path() / "no" / "such.log";
        EXPECT_EQ(errorOf([&] { c.start({"/bin/true"}, badLog, hint); }),
                  "1: cannot create " + badLog.string() + ": No such file or directory");
        EXPECT_FALSE(c.started());
    }
}

// ---- the SLCAN link against a fake firmware ----------------------------------------------------

/// The firmware's side of the serial line: the other end of a socketpair, read by a thread that
/// splits it into command lines ("V", "S8", ...; the '\r' removed), keeps them, and writes back what
/// `reply(line, n)` returns (n: how many lines with the same first character came before; "" writes
/// nothing; kHangUp closes the connection and then runs `afterHangUp`).
class FakeFirmware {
public:
    static constexpr const char* kHangUp = "<hang up>";
    using Reply = std::function<std::string(const std::string& line, int n)>;

    explicit FakeFirmware(Reply reply, std::function<void()> afterHangUp = {})
        : reply_(std::move(reply)), afterHangUp_(std::move(afterHangUp)) {
        int sv[2];
        if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) throw std::runtime_error("socketpair");
        host_ = SlcanBus::adopt(sv[0], "fake-usart1");
        fd_ = sv[1];
        thread_ = std::thread([this] { run(); });
    }
    ~FakeFirmware() {
        stop_ = true;
        thread_.join();
        if (fd_ >= 0) ::close(fd_);
    }
    FakeFirmware(const FakeFirmware&) = delete;
    FakeFirmware& operator=(const FakeFirmware&) = delete;

    SlcanBus& bus() { return *host_; }
    std::vector<std::string> lines() {
        std::lock_guard<std::mutex> l(mutex_);
        return lines_;
    }
    /// Wait up to 1 s for at least `n` lines.
    std::vector<std::string> waitLines(std::size_t n) {
        const auto until = Clock::now() + 1s;
        while (lines().size() < n && Clock::now() < until) std::this_thread::sleep_for(1ms);
        return lines();
    }

private:
    void run() {
        std::string buf;
        std::map<char, int> seen;
        while (!stop_) {
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, 10) <= 0) continue;
            char chunk[256];
            const ssize_t n = ::read(fd_, chunk, sizeof chunk);
            if (n <= 0) return;  // the host closed
            buf.append(chunk, static_cast<std::size_t>(n));
            for (std::size_t cr; (cr = buf.find('\r')) != std::string::npos;) {
                const std::string line = buf.substr(0, cr);
                buf.erase(0, cr + 1);
                {
                    std::lock_guard<std::mutex> l(mutex_);
                    lines_.push_back(line);
                }
                const std::string answer = reply_(line, line.empty() ? 0 : seen[line[0]]++);
                if (answer == kHangUp) {
                    ::close(fd_);
                    fd_ = -1;
                    if (afterHangUp_) afterHangUp_();
                    return;
                }
                if (!answer.empty() && ::write(fd_, answer.data(), answer.size()) < 0) return;
            }
        }
    }

    Reply reply_;
    std::function<void()> afterHangUp_;
    std::unique_ptr<SlcanBus> host_;
    int fd_ = -1;
    std::atomic<bool> stop_{false};
    std::mutex mutex_;
    std::vector<std::string> lines_;
    std::thread thread_;
};

/// A stand-in for QEMU: a shell that prints `firstLine` into the log and then sleeps (or runs
/// `then`). Returns once the line is in the log, so the console hint is deterministic.
void startQemu(ChildProcess& c, const fs::path& log, const std::string& firstLine, const std::string& then = "exec sleep 30") {
    c.start({"/bin/sh", "-c", "echo '" + firstLine + "'; " + then}, log);
    const auto until = Clock::now() + 2s;
    while (fsmc::pil::readFile(log).empty() && Clock::now() < until) std::this_thread::sleep_for(1ms);
}

/// The firmware as the board runs it, except that the first 'V' is lost.
std::string goodFirmware(const std::string& line, int n) {
    if (line == "V") return n == 0 ? "" : "V1013\r";
    if (line == "S8" || line == "O" || line == "C") return "\r";
    return "\a";
}

class PilLink : public ::testing::Test {
protected:
    void SetUp() override {
        fsmc::sim::gStopRequested = false;
        log_ = dir_.path() / "qemu.log";
    }
    void TearDown() override { fsmc::sim::gStopRequested = false; }

    TempDir dir_;
    fs::path log_;
    ChildProcess qemu_;
};

TEST_F(PilLink, HandshakeAndClose) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    FakeFirmware fw(goodFirmware);
    const auto t0 = Clock::now();
    EXPECT_EQ(fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0), "1013");
    const double probeMs = msSince(t0);
    EXPECT_GE(probeMs, 40.0) << "the second 'V' comes 50 ms after the first";
    EXPECT_LT(probeMs, 500.0);
    fsmc::pil::openChannel(fw.bus(), qemu_, log_, 500);
    EXPECT_TRUE(fsmc::pil::closeChannel(fw.bus(), qemu_, 500));
    EXPECT_EQ(fw.waitLines(5), (std::vector<std::string>{"V", "V", "S8", "O", "C"}));
    EXPECT_EQ(fw.bus().slcanCounters().acks, 3u);
    EXPECT_EQ(fw.bus().slcanCounters().nacks, 0u);
    EXPECT_TRUE(qemu_.running());
}

TEST_F(PilLink, CompactFramesWhenTheFirmwareAnswersY1) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    FakeFirmware fw([](const std::string& line, int n) { return line == "Y1" ? std::string("Y1\r") : goodFirmware(line, n); });
    ASSERT_EQ(fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0), "1013");
    fsmc::pil::openChannel(fw.bus(), qemu_, log_, 500);
    EXPECT_FALSE(fw.bus().compactFrames());
    EXPECT_TRUE(fsmc::pil::negotiateCompact(fw.bus(), qemu_, log_, 500));
    EXPECT_TRUE(fw.bus().compactFrames());
    EXPECT_EQ(fw.waitLines(5), (std::vector<std::string>{"V", "V", "S8", "O", "Y1"}));
}

TEST_F(PilLink, APlainSlcanDeviceKeepsTheFramesText) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    // slcanpty and most adapters answer an unknown command with BEL; some with OK; some with a
    // 'Y' reply that is not "Y1".
    for (const std::string answer : {"\a", "\r", "Y0\r"}) {
        FakeFirmware fw([answer](const std::string& line, int n) { return line == "Y1" ? answer : goodFirmware(line, n); });
        const auto t0 = Clock::now();
        EXPECT_FALSE(fsmc::pil::negotiateCompact(fw.bus(), qemu_, log_, 500)) << answer;
        EXPECT_LT(msSince(t0), 400.0) << "an answer, not the timeout";
        EXPECT_FALSE(fw.bus().compactFrames());
    }
    // Silence is a broken line, as for the other commands.
    FakeFirmware mute([](const std::string&, int) { return std::string(); });
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::negotiateCompact(mute.bus(), qemu_, log_, 100); }),
              "1: the firmware did not answer 'Y1' within 100 ms (an SLCAN device answers '\\r' or BEL)");
    EXPECT_FALSE(mute.bus().compactFrames());
}

TEST_F(PilLink, TheLineClosingDuringTheCompactQuestion) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    const pid_t pid = qemu_.pid();
    FakeFirmware fw([](const std::string& line, int n) { return line == "Y1" ? FakeFirmware::kHangUp : goodFirmware(line, n); },
                    [pid] {
                        std::this_thread::sleep_for(100ms);
                        ::kill(pid, SIGKILL);
                    });
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::negotiateCompact(fw.bus(), qemu_, log_, 2000); }),
              "1: QEMU closed the serial line after 'Y1' and was killed by signal 9 "
              "(last console line: \"FSMC-READY q16\")");
}

TEST(PilUdpLink, TwoLoopbackPortsAndADatagramBus) {
    fsmc::pil::UdpLink link = fsmc::pil::makeUdpLink();
    ASSERT_TRUE(link.bus);
    EXPECT_TRUE(link.bus->datagram());
    EXPECT_GT(link.hostPort, 0);
    EXPECT_GT(link.qemuPort, 0);
    EXPECT_NE(link.hostPort, link.qemuPort);
    // Stand in for QEMU: bind its port, connect back, and talk.
    const int q = ::socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(q, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(link.qemuPort));
    ASSERT_EQ(::bind(q, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    a.sin_port = htons(static_cast<std::uint16_t>(link.hostPort));
    ASSERT_EQ(::connect(q, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
    ASSERT_TRUE(link.bus->sendCommand("V", 500));
    char buf[16] = {};
    pollfd p{q, POLLIN, 0};
    ASSERT_EQ(::poll(&p, 1, 1000), 1);
    EXPECT_EQ(::recv(q, buf, sizeof buf, 0), 2);
    EXPECT_EQ(std::string(buf, 2), "V\r");
    for (const char c : std::string("V1013\r")) ASSERT_EQ(::send(q, &c, 1, 0), 1);  // as QEMU: a byte each
    ASSERT_TRUE(link.bus->waitReadable(1000));
    fsmc::hal::linux_can::SlcanReplyLine r{};
    for (int i = 0; i < 100 && !link.bus->takeReply(r); ++i) {
        (void)link.bus->pump();
        (void)link.bus->waitReadable(10);
    }
    EXPECT_EQ(r.command, 'V');
    EXPECT_STREQ(r.args.data(), "1013");
    ::close(q);
}

TEST_F(PilLink, ABelAnswerToOpenIsARefusal) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    FakeFirmware fw([](const std::string& line, int n) { return line == "O" ? std::string("\a") : goodFirmware(line, n); });
    ASSERT_EQ(fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0), "1013");
    EXPECT_EQ(errorOf([&] { fsmc::pil::openChannel(fw.bus(), qemu_, log_, 500); }),
              "1: the firmware refused 'O' (answered BEL)");
    EXPECT_EQ(fw.waitLines(4), (std::vector<std::string>{"V", "V", "S8", "O"}));
}

TEST_F(PilLink, SilenceIsATimeout) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    FakeFirmware fw([](const std::string&, int) { return std::string(); });
    auto t0 = Clock::now();
    EXPECT_EQ(errorOf([&] { fsmc::pil::commandWithAck(fw.bus(), qemu_, "S8\r", 100, log_); }),
              "1: the firmware did not answer 'S8' within 100 ms (an SLCAN device answers '\\r')");
    EXPECT_GE(msSince(t0), 100.0);
    EXPECT_LT(msSince(t0), 500.0);

    // No version: the sentence names the --ready-timeout and how many 'V' went out.
    t0 = Clock::now();
    const std::string err = errorOf([&] { (void)fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 150ms, 2.0); });
    EXPECT_LT(msSince(t0), 500.0);
    // (No std::regex: g++ 12 warns inside <regex> under the sanitizer build's -O1.)
    const std::string head = "1: the firmware did not answer 'V' on USART1 within 2 s (";
    const std::string tail = " sent) (last console line: \"FSMC-READY q16\")";
    ASSERT_EQ(err.rfind(head, 0), 0u) << err;
    ASSERT_GT(err.size(), head.size() + tail.size()) << err;
    ASSERT_EQ(err.substr(err.size() - tail.size()), tail) << err;
    const std::string count = err.substr(head.size(), err.size() - head.size() - tail.size());
    ASSERT_FALSE(count.empty());
    ASSERT_EQ(count.find_first_not_of("0123456789"), std::string::npos) << err;
    const auto sent = std::stoul(count);
    EXPECT_GE(sent, 2u);
    EXPECT_LE(sent, 5u);
    const auto lines = fw.waitLines(1 + sent);
    EXPECT_EQ(std::count(lines.begin(), lines.end(), "V"), static_cast<long>(sent));

    EXPECT_FALSE(fsmc::pil::closeChannel(fw.bus(), qemu_, 100)) << "no OK to 'C'";
}

TEST_F(PilLink, APeerThatClosesIsTheClosedLine) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    const pid_t pid = qemu_.pid();
    // QEMU closes the socket and then ends (here: is killed), as when the firmware crashes.
    FakeFirmware fw([](const std::string&, int) { return std::string(FakeFirmware::kHangUp); },
                    [pid] {
                        std::this_thread::sleep_for(100ms);
                        ::kill(pid, SIGKILL);
                    });
    const auto t0 = Clock::now();
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0); }),
              "1: QEMU closed the serial line before the firmware answered 'V' and was killed by signal 9 "
              "(last console line: \"FSMC-READY q16\")");
    EXPECT_LT(msSince(t0), 500.0);
}

TEST_F(PilLink, APeerThatClosesAfterACommand) {
    startQemu(qemu_, log_, "FSMC-READY float");
    const pid_t pid = qemu_.pid();
    FakeFirmware fw([](const std::string& line, int n) { return line == "S8" ? FakeFirmware::kHangUp : goodFirmware(line, n); },
                    [pid] {
                        std::this_thread::sleep_for(100ms);
                        ::kill(pid, SIGTERM);
                    });
    ASSERT_EQ(fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0), "1013");
    EXPECT_EQ(errorOf([&] { fsmc::pil::openChannel(fw.bus(), qemu_, log_, 500); }),
              "1: QEMU closed the serial line after 'S8' and was killed by signal 15 "
              "(last console line: \"FSMC-READY float\")");
    EXPECT_FALSE(fsmc::pil::closeChannel(fw.bus(), qemu_, 500));
}

TEST_F(PilLink, QemuEndingDuringTheProbe) {
    startQemu(qemu_, log_, "boot failed", "exit 4");
    FakeFirmware fw([](const std::string&, int) { return std::string(); });
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0); }),
              "1: QEMU exited with status 4 before the firmware answered 'V' (last console line: \"boot failed\")");
}

TEST_F(PilLink, AnInterruptionIsExitStatus130) {
    startQemu(qemu_, log_, "FSMC-READY q16");
    FakeFirmware fw([](const std::string&, int) { return std::string(); });
    fsmc::sim::gStopRequested = true;
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::probeVersion(fw.bus(), qemu_, log_, Clock::now() + 2s, 2.0); }),
              "130: interrupted");
    EXPECT_EQ(errorOf([&] { fsmc::pil::commandWithAck(fw.bus(), qemu_, "O\r", 500, log_); }), "130: interrupted");
    EXPECT_EQ(errorOf([&] { (void)fsmc::pil::connectSlcan((dir_.path() / "s").string(), qemu_, log_, Clock::now() + 1s); }),
              "130: interrupted");
}

TEST_F(PilLink, ConnectToTheSocket) {
    startQemu(qemu_, log_, "listening");
    const fs::path sock = dir_.path() / "slcan.sock";
    // Nobody listens: the deadline passes.
    auto t0 = Clock::now();
    const std::string err =
        errorOf([&] { (void)fsmc::pil::connectSlcan(sock.string(), qemu_, log_, Clock::now() + 100ms); });
    EXPECT_EQ(err.rfind("1: cannot connect to QEMU's serial socket " + sock.string() + ": ", 0), 0u) << err;
    EXPECT_GE(msSince(t0), 100.0);
    EXPECT_LT(msSince(t0), 500.0);

    // A listening socket (as QEMU's server=on,wait=off): connected.
    const int srv = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(srv, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, sock.c_str(), sizeof addr.sun_path - 1);
    ASSERT_EQ(::bind(srv, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
    ASSERT_EQ(::listen(srv, 1), 0);
    const auto bus = fsmc::pil::connectSlcan(sock.string(), qemu_, log_, Clock::now() + 1s);
    EXPECT_NE(bus, nullptr);
    ::close(srv);
}

TEST_F(PilLink, QemuEndingAtStartUp) {
    startQemu(qemu_, log_, "qemu-system-arm: could not load kernel", "exit 1");
    EXPECT_EQ(errorOf([&] {
                  (void)fsmc::pil::connectSlcan((dir_.path() / "slcan.sock").string(), qemu_, log_, Clock::now() + 2s);
              }),
              "1: QEMU exited with status 1 at start-up (last console line: \"qemu-system-arm: could not load kernel\")");
}

}  // namespace

#include "fsmc/sim/cli_common.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/number_parse.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <limits>
#include <cstdio>
#include <map>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>

namespace fsmc::sim {

std::atomic<bool> gStopRequested{false};

namespace {
extern "C" void onStopSignal(int) { gStopRequested.store(true); }
}  // namespace

void installStopHandlers() {
    struct sigaction sa {};
    sa.sa_handler = onStopSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: a blocking poll returns EINTR and the loop sees the flag
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

int reportError(std::string_view prog, const std::string& msg, int code) {
    std::string line;
    line.reserve(msg.size());
    for (std::size_t i = 0; i < msg.size(); ++i) {
        const char c = msg[i];
        if (c == '\n' || c == '\r') {
            while (i + 1 < msg.size() && (msg[i + 1] == '\n' || msg[i + 1] == '\r' || msg[i + 1] == ' ')) ++i;
            if (i + 1 < msg.size() && !line.empty()) line += "; ";
        } else {
            line += c;
        }
    }
    std::cerr << prog << ": error: " << line << "\n";
    return code;
}

namespace {
std::string shortNumber(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}
}  // namespace

CLI::Validator numberIn(double lo, double hi) {
    return CLI::Validator(
        [lo, hi](std::string& s) -> std::string {
            double v = 0.0;
            const NumberStatus st = parseNumber(s, v);
            if (st == NumberStatus::NotANumber) return "'" + s + "' is not a number";
            if (st == NumberStatus::OutOfRange) v = std::numeric_limits<double>::infinity();
            if (!(v >= lo && v <= hi)) return s + " is outside [" + shortNumber(lo) + ", " + shortNumber(hi) + "]";
            return {};
        },
        "in [" + shortNumber(lo) + ", " + shortNumber(hi) + "]");
}

CLI::Validator integerIn(long long lo, long long hi) {
    return CLI::Validator(
        [lo, hi](std::string& s) -> std::string {
            const auto parsed = parseInteger(s);
            if (!parsed) {
                WholeNumber w;
                if (parseWhole(s, w) == NumberStatus::NotANumber) return "'" + s + "' is not a whole number";
                // A whole number beyond 64 bits.
                return s + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
            }
            const long long v = *parsed;
            if (v < lo || v > hi) return s + " is outside [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
            return {};
        },
        "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

CLI::Validator isChoice(std::string_view key) {
    const auto names = choiceNames(key);
    return CLI::IsMember(std::vector<std::string>(names.begin(), names.end()));
}

void addScenarioOptions(CLI::App& app, ScenarioOverrides& s) {
    app.add_option("--duration", s.duration, "Simulated time [s]");
    app.add_option("--seed", s.seed, "Seed of the disturbance generator");
    auto* noise = app.add_option("--noise-dbw", s.noiseDbw, "Disturbance power per axis [dBW]");
    app.add_flag("--no-noise", s.noNoise, "No disturbance")->excludes(noise);
    app.add_option("--dt", s.dt, "Control period [s] (the plant's step and the noise's sample period)");
    app.add_option("--substeps", s.substeps, "RK4 steps per period");
    app.add_option("--protocol", s.protocol,
                   "fsmc (the project's frames) or dronecan (DroneCAN; its profile's defaults transport can, dt 2 ms "
                   "and 2 substeps where neither this command line nor --config sets them)")
        ->check(isChoice("protocol"));
    app.add_option("--actuators", s.actuators, "moments (the paper) or motors (mixer and four motors)")
        ->check(isChoice("actuators"));
    app.add_option("--motor-tau", s.motorTau, "The motors' thrust time constant [s] (with --actuators motors)");
}

void createOutputDir(const std::string& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw std::invalid_argument("cannot create " + dir + ": " + ec.message());
    if (!std::filesystem::is_directory(dir, ec)) throw std::invalid_argument("cannot create " + dir + ": not a folder");
}

namespace {

constexpr const char* kWholeCheck = "fsmc-whole-number";

/// What CLI11 converts after the checks: the text as a canonical decimal ("+010" -> "10", "-0" ->
/// "0"), within the sign and 64 bits of the option's type.
CLI::Validator wholeNumber(bool isUnsigned) {
    return CLI::Validator(
        [isUnsigned](std::string& s) -> std::string {
            WholeNumber w;
            const NumberStatus st = parseWhole(s, w);
            if (st == NumberStatus::NotANumber) return "'" + s + "' is not a whole number";
            constexpr std::uint64_t kMaxU = std::numeric_limits<std::uint64_t>::max();
            constexpr auto kMaxI = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
            if (isUnsigned) {
                if (w.negative) return s + " is negative: the option takes a whole number >= 0";
                if (st == NumberStatus::OutOfRange) return s + " is outside [0, " + std::to_string(kMaxU) + "]";
            } else if (st == NumberStatus::OutOfRange || w.magnitude > kMaxI + (w.negative ? 1 : 0)) {
                return s + " is outside [" + std::to_string(std::numeric_limits<std::int64_t>::min()) + ", " +
                       std::to_string(kMaxI) + "]";
            }
            s = (w.negative ? "-" : "") + std::to_string(w.magnitude);
            return {};
        },
        "");
}

enum class IntegerType : std::uint8_t { None, Signed, Unsigned };

/// What CLI11 reads the option's value as: its type name ("UINT", "INT:in [1, 99]", ...).
IntegerType integerType(const CLI::Option& o) {
    const std::string type = o.get_type_name();
    if (type.rfind("UINT", 0) == 0) return IntegerType::Unsigned;
    if (type.rfind("INT", 0) == 0) return IntegerType::Signed;
    return IntegerType::None;
}

/// wholeNumber() last on every option of `app` (and its subcommands) whose type is INT or UINT.
void checkIntegerOptions(CLI::App& app) {
    for (CLI::Option* o : app.get_options()) {
        const IntegerType t = integerType(*o);
        if (t == IntegerType::None) continue;
        o->check(wholeNumber(t == IntegerType::Unsigned), kWholeCheck);
        o->get_validator(kWholeCheck)->non_modifying(false);  // check() copies; this one rewrites the text
    }
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) checkIntegerOptions(*sub);
}

}  // namespace

std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv, std::string_view prog) {
    checkIntegerOptions(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ConversionError& e) {
        // CLI11 says "Could not convert: --duration = fast"; say what was expected.
        std::string m = e.what();
        const std::string head = "Could not convert: ";
        if (const auto eq = m.find(" = "); m.rfind(head, 0) == 0 && eq != std::string::npos) {
            const std::string name = m.substr(head.size(), eq - head.size()), value = m.substr(eq + 3);
            const CLI::Option* o = app.get_option_no_throw(name);
            if (o != nullptr && integerType(*o) != IntegerType::None && !value.empty()) {
                // wholeNumber() passed it: a whole number beyond the range of a type narrower than 64 bits.
                m = name + ": " + value + " is too " + (value.front() == '-' ? "small" : "large") + " for this option";
            } else {
                m = name + ": '" + value + "' is not a valid number";
            }
        }
        return reportError(prog, m + " (see --help)", 2);
    } catch (const CLI::ParseError& e) {
        return reportError(prog, std::string(e.what()) + " (see --help)", 2);
    }
    return std::nullopt;
}

SendStateFile::SendStateFile(const std::string& iface, const std::string& kind) {
    const char* dir = std::getenv("XDG_RUNTIME_DIR");
    path_ = std::string(dir != nullptr ? dir : "/tmp") + "/fsmc-send-" + iface + "." + kind;
}

std::optional<std::vector<unsigned>> SendStateFile::read(std::size_t n) const {
    std::ifstream f(path_);
    std::vector<unsigned> v(n);
    for (unsigned& x : v) {
        if (!(f >> x)) return std::nullopt;
    }
    return v;
}

void SendStateFile::write(const std::vector<unsigned>& values) const {
    std::ofstream f(path_);
    for (std::size_t i = 0; i < values.size(); ++i) f << (i == 0 ? "" : " ") << values[i];
    f << "\n";
    f.flush();
    if (!f) {
        throw std::runtime_error("cannot write " + path_ + ": the next fsmc-send would repeat this one's counters");
    }
}

void addProgressOption(CLI::App& app, ProgressMode& mode) {
    app.add_option("--progress", mode,
                   "Show progress on stderr: auto (when it is a terminal), always (also in a log file), never")
        ->transform(CLI::CheckedTransformer(
            std::map<std::string, ProgressMode>{{"auto", ProgressMode::Auto}, {"always", ProgressMode::Always},
                                                {"never", ProgressMode::Never}}));
}

ProgressLine::ProgressLine(std::string prog, std::string unit, std::size_t total, ProgressMode mode)
    : prog_(std::move(prog)),
      unit_(std::move(unit)),
      total_(total),
      enabled_(mode == ProgressMode::Always || (mode == ProgressMode::Auto && isatty(STDERR_FILENO) == 1)),
      terminal_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      lastDraw_(start_) {}

ProgressLine::~ProgressLine() { finish(); }

std::string ProgressLine::text(std::size_t done, double elapsed) const {
    char b[160];
    const double rate = elapsed > 0.0 ? static_cast<double>(done) / elapsed : 0.0;
    if (done >= total_) {
        std::snprintf(b, sizeof b, "%s: %zu/%zu %s, %.1f %s/s, done in %.0f s", prog_.c_str(), done, total_,
                      unit_.c_str(), rate, unit_.c_str(), elapsed);
    } else if (done == 0 || rate <= 0.0) {
        std::snprintf(b, sizeof b, "%s: %zu/%zu %s", prog_.c_str(), done, total_, unit_.c_str());
    } else {
        const double left = static_cast<double>(total_ - done) / rate;
        std::snprintf(b, sizeof b, "%s: %zu/%zu %s, %.1f %s/s, %.0f s left", prog_.c_str(), done, total_,
                      unit_.c_str(), rate, unit_.c_str(), left);
    }
    return b;
}

void ProgressLine::draw(std::size_t done, bool last) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::string line = text(done, elapsed);
    if (terminal_) {
        std::fprintf(stderr, "\r\033[K%s%s", line.c_str(), last ? "\n" : "");
    } else {
        std::fprintf(stderr, "%s\n", line.c_str());
    }
    std::fflush(stderr);
    drawn_ = true;
}

void ProgressLine::update(std::size_t done) {
    if (!enabled_) return;
    const std::lock_guard<std::mutex> lock(mu_);
    if (finished_ || done < last_) return;
    last_ = done;
    const auto now = std::chrono::steady_clock::now();
    const auto every = terminal_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(5000);
    if (drawn_ && now - lastDraw_ < every) return;
    lastDraw_ = now;
    draw(done, false);
}

void ProgressLine::finish() {
    if (!enabled_) return;
    const std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    finished_ = true;
    draw(last_, true);
}

}  // namespace fsmc::sim

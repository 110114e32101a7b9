// What the command-line programs share: the one error line, number checks for options, output
// folders, and stopping cleanly on SIGINT/SIGTERM. (Configuration files: config_json.hpp; a
// node's CAN interface: bus_runner.hpp.)
#pragma once

#include "fsmc/sim/config_json.hpp"

#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::sim {

/// One line "PROG: error: MSG" on stderr (line breaks in MSG become "; "); returns `code` (1: bad
/// values or a failed run, 2: bad command line).
int reportError(std::string_view prog, const std::string& msg, int code = 1);

/// A CLI11 check for a number in [lo, hi] (NaN is outside) whose messages say which it is:
/// "'fast' is not a number" or "16 is outside [0, 15]". Use instead of CLI::Range.
[[nodiscard]] CLI::Validator numberIn(double lo, double hi);
/// The same for integers.
[[nodiscard]] CLI::Validator integerIn(long long lo, long long hi);

/// A CLI11 check that the value is one of the names of the configuration's choice `key`
/// ("controller", "numeric", ...: config_fields.hpp).
[[nodiscard]] CLI::Validator isChoice(std::string_view key);

/// --duration, --seed, --noise-dbw and --no-noise (which excludes --noise-dbw), into `s`.
void addScenarioOptions(CLI::App& app, ScenarioOverrides& s);

/// Make the folder `dir` (and its parents) now, before a run, so an unwritable output fails at
/// once; throws std::invalid_argument("cannot create DIR: REASON").
void createOutputDir(const std::string& dir);

/// Parse the command line. nullopt: go on; otherwise the exit status to return (0 after --help or
/// --version, 2 after one error line for a bad option).
///
/// Every option CLI11 reads as an integer (type INT or UINT in --help: bound to a signed or
/// unsigned integer, alone, in std::optional or in a vector) takes a decimal whole number only,
/// checked here after the option's own checks: "--seed -1" is "-1 is negative" (CLI11 alone
/// would wrap it to 18446744073709551615), "--seed 99999999999999999999" is outside [0,
/// 18446744073709551615] (CLI11 would saturate it), "0x10" and "1e3" are not whole numbers, and
/// "010" is 10 (CLI11 would read octal 8). A value beyond a narrower type (unsigned: 4294967296)
/// is "too large for this option".
[[nodiscard]] std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv, std::string_view prog);

/// fsmc-send's state between invocations, one file per interface and kind
/// ($XDG_RUNTIME_DIR, else /tmp: fsmc-send-IFACE.KIND): a line of unsigned numbers (the alive
/// counters last sent, the DroneCAN transfer ID last used), so that the next invocation does not
/// repeat them and the FC does not take its frames for duplicates.
class SendStateFile {
public:
    SendStateFile(const std::string& iface, const std::string& kind);
    /// The `n` numbers stored; nullopt when there is no file or it does not hold n numbers.
    [[nodiscard]] std::optional<std::vector<unsigned>> read(std::size_t n) const;
    /// Store `values`; throws std::runtime_error naming the file when it cannot be written.
    void write(const std::vector<unsigned>& values) const;
    [[nodiscard]] const std::string& path() const { return path_; }

private:
    std::string path_;
};

/// When a campaign shows its progress (--progress): auto (only when stderr is a terminal),
/// always, never.
enum class ProgressMode : std::uint8_t { Auto, Always, Never };

/// --progress auto|always|never into `mode`.
void addProgressOption(CLI::App& app, ProgressMode& mode);

/// A long campaign's progress on stderr: "PROG: 120/400 runs, 35.2 runs/s, 8 s left". On a
/// terminal one line redrawn in place (at most 5 times a second); with --progress always and
/// stderr a file or a pipe (a batch job's log), a full line at most every 5 s. Thread-safe.
class ProgressLine {
public:
    ProgressLine(std::string prog, std::string unit, std::size_t total, ProgressMode mode);
    ProgressLine(const ProgressLine&) = delete;
    ProgressLine& operator=(const ProgressLine&) = delete;
    ~ProgressLine();  ///< finish()

    [[nodiscard]] bool enabled() const { return enabled_; }
    /// `done` of the total are finished.
    void update(std::size_t done);
    /// The last state, and the line ended, if anything was drawn; idempotent.
    void finish();
    /// The line for `done` after `elapsed` seconds (what update() draws).
    [[nodiscard]] std::string text(std::size_t done, double elapsed) const;

private:
    void draw(std::size_t done, bool last);

    std::string prog_, unit_;
    std::size_t total_;
    bool enabled_, terminal_, drawn_ = false, finished_ = false;
    std::size_t last_ = 0;
    std::chrono::steady_clock::time_point start_, lastDraw_;
    std::mutex mu_;
};

/// Set by SIGINT/SIGTERM once installStopHandlers() ran.
extern std::atomic<bool> gStopRequested;
void installStopHandlers();

}  // namespace fsmc::sim

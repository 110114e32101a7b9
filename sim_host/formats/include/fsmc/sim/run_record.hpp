// What a run records as it goes: bus.log (every frame on the wire, candump format) and the
// command-stream digest (SHA-256 of bytes 0-5 of every MOMENT_CMD the vehicle applied,
// docs/q-format.md). The taps plug into any transport's runner.
#pragma once

#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/sha256.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <memory>
#include <string>

namespace fsmc::sim {

struct RecordOptions {
    std::string busLogPath;              ///< candump-format log of every frame; empty: none
    std::string logInterface = "vcan0";  ///< interface name written into the log (canplayer replays onto it)
};

class RunRecorder {
public:
    /// Opens the log; throws std::runtime_error when it cannot be created.
    explicit RunRecorder(const RecordOptions& o);
    RunRecorder(const RunRecorder&) = delete;
    RunRecorder& operator=(const RunRecorder&) = delete;

    /// The taps for the runner (valid while the recorder lives). A failed log write throws
    /// std::runtime_error out of the run.
    [[nodiscard]] RunTaps taps();
    /// Close the log and put the digest and the line count into `r`; throws std::runtime_error
    /// when the log could not be written completely.
    void finish(SilResult& r);

private:
    RecordOptions o_;
    CandumpLogWriter log_;
    bool logging_ = false;
    Sha256 digest_;
};

/// runSil(cfg) recorded: bus.log at `o.busLogPath` (if any) and the digest in the result.
[[nodiscard]] SilResult runSilRecorded(const SilConfig& cfg, const RecordOptions& o = {}, bool keepRows = true);

}  // namespace fsmc::sim

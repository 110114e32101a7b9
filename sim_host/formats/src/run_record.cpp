#include "fsmc/sim/run_record.hpp"

#include "fsmc/can/protocol.hpp"

#include <stdexcept>

namespace fsmc::sim {

RunRecorder::RunRecorder(const RecordOptions& o) : o_(o) {
    if (o_.busLogPath.empty()) return;
    log_.open(o_.busLogPath);
    logging_ = true;
}

RunTaps RunRecorder::taps() {
    RunTaps t;
    if (logging_) {
        t.bus = [this](const hal::CanFrame& f) {
            if (!log_.write(f, o_.logInterface, f.timestampUs)) throw std::runtime_error("bus.log: " + log_.error());
        };
    }
    t.command = [this](const hal::CanFrame& f) { digest_.update(f.data.data(), 6); };  // l, m, n as sent
    return t;
}

void RunRecorder::finish(SilResult& r) {
    r.commandStreamSha256 = digest_.hex();
    if (!logging_) return;
    logging_ = false;
    if (!log_.close()) throw std::runtime_error("bus.log: " + log_.error());
    r.busLogLines = log_.linesWritten();
}

SilResult runSilRecorded(const SilConfig& cfg, const RecordOptions& o, bool keepRows) {
    RunRecorder rec(o);
    SilResult r = runSil(cfg, keepRows, rec.taps());
    rec.finish(r);
    return r;
}

}  // namespace fsmc::sim

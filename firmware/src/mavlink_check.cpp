// Compiles the MAVLink codec (fsmc/mavlink/: the generated messages, framing, the parser) under
// the firmware rules (no exceptions, no RTTI, every warning an error), for every message.
#include "fsmc/mavlink/crc.hpp"
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"

namespace fsmc::mavlink {

namespace {
constexpr std::uint8_t kCheck[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
static_assert(crcCalculate(kCheck, sizeof kCheck) == 0x6F91, "CRC-16/MCRF4XX check value");
}  // namespace

namespace {
// Every message through encodeFrame and decodeFrame, so each codec compiles here.
template <class M>
std::size_t roundTrip(std::uint8_t* out, Parser& parser, Frame& frame) noexcept {
    const M m{};
    const std::size_t n = encodeFrame(m, 0, 1, 1, out);
    for (std::size_t i = 0; i < n; ++i) {
        if (parser.push(out[i], frame)) {
            M back{};
            if (!decodeFrame(frame, back)) return 0;
        }
    }
    return n;
}
}  // namespace

std::size_t checkAllMessages(std::uint8_t* out) noexcept;
std::size_t checkAllMessages(std::uint8_t* out) noexcept {
    Parser parser;
    Frame frame;
    std::size_t total = 0;
#define FSMC_MAVLINK_CHECK(M) total += roundTrip<M>(out, parser, frame);
    FSMC_MAVLINK_MESSAGES(FSMC_MAVLINK_CHECK)
#undef FSMC_MAVLINK_CHECK
    parser.feed(out, total > kMaxFrameLen ? kMaxFrameLen : total, [&](const Frame& f) { total += f.len; });
    return total;
}

}  // namespace fsmc::mavlink

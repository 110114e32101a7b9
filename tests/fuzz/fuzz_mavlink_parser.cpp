// libFuzzer harness: a chunking byte + a byte stream -> the MAVLink parser (fsmc/mavlink/
// packet.hpp) and every generated message codec (fsmc/mavlink/messages.hpp, tools/
// mavlink_codegen.py from mavlink/). The stream is fed in chunks of (first byte % 64) + 1 bytes
// through Parser::feed, and byte by byte through push + drain into a second parser. Checked:
//   - both parsers deliver the same frames (a read split anywhere changes nothing) and count the
//     same; every byte is accounted for (bytes == frameBytes + skippedBytes + garbageBytes +
//     pending()), pending() stays within one frame and a byte, the event counters add up;
//   - a delivered frame is of a generated message; a v1 frame's length is within its message's
//     minimum and maximum;
//   - every frame decodes as every message without reading out of bounds (ASan/UBSan), and as
//     another message decodeFrame refuses it;
//   - its message re-encodes (encodeFrame: v2, truncated) into a frame a fresh parser delivers
//     alone with the same header, whose payload is the encoded payload truncated, and which
//     decodes back to the same encoded bytes (encode(decode(x)) is a fixed point); a v1 frame
//     also round-trips through encodeFrameV1;
//   - reset() leaves nothing pending and keeps the byte count exact.
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace {

namespace mav = fsmc::mavlink;

[[noreturn]] void die(const char* what, std::uint32_t msgid = 0) {
    std::fprintf(stderr, "fuzz_mavlink_parser: %s (msgid %u)\n", what, static_cast<unsigned>(msgid));
    std::abort();
}

void checkAccounting(const mav::Parser& p) {
    const auto& c = p.counters();
    if (c.bytes != c.frameBytes + c.skippedBytes + c.garbageBytes + p.pending()) die("bytes not accounted for");
    if (p.pending() > mav::kMaxFrameLen + 1) die("more than a frame and a byte pending");
    if (c.v1Frames > c.frames) die("more v1 frames than frames");
    if (c.frameBytes < c.frames * (mav::kHeaderLenV1 + mav::kChecksumLen)) die("frames shorter than a header");
}

bool sameFrame(const mav::Frame& a, const mav::Frame& b) {
    return a.h.seq == b.h.seq && a.h.sysid == b.h.sysid && a.h.compid == b.h.compid && a.h.msgid == b.h.msgid &&
           a.h.v2 == b.h.v2 && a.len == b.len && a.payload == b.payload;
}

// Every message's decode on the frame's payload; decodeFrame only for the frame's own message.
void decodeAsEveryMessage(const mav::Frame& f) {
#define FSMC_DECODE_AS(M)                                                                  \
    {                                                                                      \
        M m{};                                                                             \
        if (!M::decode(f.payload.data(), f.len, m)) die("decode refused a payload", M::kId); \
        if (mav::decodeFrame(f, m) != (f.h.msgid == M::kId)) die("decodeFrame's ID check", M::kId); \
    }
    FSMC_MAVLINK_MESSAGES(FSMC_DECODE_AS)
#undef FSMC_DECODE_AS
}

template <class M>
void roundTrip(const mav::Frame& f, const M& m) {
    std::array<std::uint8_t, M::kMaxLen> enc{};
    if (m.encode(enc.data()) != M::kMaxLen) die("encode's length", M::kId);
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrame(m, f.h.seq, f.h.sysid, f.h.compid, buf.data());
    const std::size_t len = mav::truncatedLength(enc.data(), enc.size());
    if (n != mav::kHeaderLenV2 + len + mav::kChecksumLen || buf[1] != len) die("encodeFrame's length", M::kId);
    mav::Parser fresh;
    int count = 0;
    fresh.feed(buf.data(), n, [&](const mav::Frame& g) {
        ++count;
        if (g.h.msgid != M::kId || g.h.seq != f.h.seq || g.h.sysid != f.h.sysid || g.h.compid != f.h.compid ||
            !g.h.v2 || g.len != len || std::memcmp(g.payload.data(), enc.data(), len) != 0) {
            die("a re-encoded frame came back different", M::kId);
        }
        M back{};
        if (!mav::decodeFrame(g, back)) die("a re-encoded frame does not decode", M::kId);
        std::array<std::uint8_t, M::kMaxLen> again{};
        back.encode(again.data());
        if (again != enc) die("encode(decode(encode(m))) != encode(m)", M::kId);
    });
    if (count != 1 || fresh.pending() != 0) die("a re-encoded frame is not exactly one frame", M::kId);
    if constexpr (M::kId < 256) {
        if (!f.h.v2) {
            const std::size_t n1 = mav::encodeFrameV1(m, f.h.seq, f.h.sysid, f.h.compid, buf.data());
            mav::Parser v1;
            int c1 = 0;
            v1.feed(buf.data(), n1, [&](const mav::Frame& g) {
                ++c1;
                if (g.h.v2 || g.len != M::kMinLen || std::memcmp(g.payload.data(), enc.data(), M::kMinLen) != 0) {
                    die("a re-encoded v1 frame came back different", M::kId);
                }
            });
            if (c1 != 1) die("a re-encoded v1 frame is not exactly one frame", M::kId);
        }
    }
}

void checkFrame(const mav::Frame& f) {
    const mav::MessageInfo* info = mav::messageInfo(f.h.msgid);
    if (info == nullptr) die("delivered a frame of an unknown message", f.h.msgid);
    if (!f.h.v2 && (f.len < info->minLen || f.len > info->maxLen)) die("a v1 frame outside its lengths", f.h.msgid);
    if (!f.h.v2 && f.h.msgid > 255) die("a v1 frame with a 24-bit ID", f.h.msgid);
    for (std::size_t i = f.len; i < f.payload.size(); ++i) {
        if (f.payload[i] != 0) die("bytes after the payload not zero", f.h.msgid);
    }
    decodeAsEveryMessage(f);
    const bool known = mav::visitPayload(f.h.msgid, f.payload.data(), f.len, [&](const auto& m) { roundTrip(f, m); });
    if (!known) die("visitPayload does not know a delivered message", f.h.msgid);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::size_t chunk = (data[0] % 64u) + 1u;
    const std::uint8_t* stream = data + 1;
    const std::size_t n = size - 1;

    static mav::Parser chunked;  // static: two frames of bytes each; reset below
    static mav::Parser single;
    chunked = mav::Parser{};
    single = mav::Parser{};
    std::vector<mav::Frame> a;
    std::vector<mav::Frame> b;
    for (std::size_t i = 0; i < n; i += chunk) {
        chunked.feed(stream + i, std::min(chunk, n - i), [&](const mav::Frame& f) { a.push_back(f); });
        checkAccounting(chunked);
    }
    static mav::Frame f;
    for (std::size_t i = 0; i < n; ++i) {
        if (single.push(stream[i], f)) {
            b.push_back(f);
            while (single.drain(f)) b.push_back(f);
        } else if (single.drain(f)) {
            die("drain found a frame after push found none");
        }
    }
    checkAccounting(single);
    if (a.size() != b.size()) die("feed and push deliver different numbers of frames");
    for (std::size_t i = 0; i < a.size(); ++i) {
        if (!sameFrame(a[i], b[i])) die("feed and push deliver different frames", a[i].h.msgid);
    }
    const auto& ca = chunked.counters();
    const auto& cb = single.counters();
    if (ca.frames != a.size() || cb.frames != b.size()) die("frames counted differ from frames delivered");
    if (ca.badCrc != cb.badCrc || ca.unknownId != cb.unknownId || ca.incompatFlags != cb.incompatFlags ||
        ca.lostSync != cb.lostSync || ca.badLength != cb.badLength || ca.garbageBytes != cb.garbageBytes ||
        ca.skippedBytes != cb.skippedBytes || ca.frameBytes != cb.frameBytes || chunked.pending() != single.pending()) {
        die("feed and push count differently");
    }
    std::size_t v1 = 0;
    for (const auto& fr : a) {
        v1 += fr.h.v2 ? 0u : 1u;
        checkFrame(fr);
    }
    if (v1 != ca.v1Frames) die("v1 frames counted differ from v1 frames delivered");
    const std::uint64_t pendingBefore = single.pending();
    const std::uint64_t garbageBefore = single.counters().garbageBytes;
    single.reset();
    if (single.pending() != 0 || single.counters().garbageBytes != garbageBefore + pendingBefore) die("reset's count");
    checkAccounting(single);
    return 0;
}

// libFuzzer harness: the MAVLink ground-station endpoint (firmware/include/fsmc/node/gcs_endpoint.hpp)
// on a real FcNode (the fsmc protocol; its sensor on the in-process bus), driven by a sequence of
// steps from a ground station: raw bytes, and well-formed frames of every message the FC takes
// with edge values (NaN, infinities, out-of-range numbers, foreign targets), between control ticks.
//
// Input layout: byte 0 = options (bit 0: the Q16 law instead of float; bit 1: armed at start;
// bit 2: actuators motors; bit 3: a slow link, 300 B/s; bit 4: the link takes at most 20 bytes a
// write (packets lost); bit 5: the PID (its parameters served too)), then steps of 16 bytes (a
// short last step is zero-padded), r0 % 7 the kind:
//   0  r1..r15 as raw bytes onto the link
//   1  COMMAND_LONG: the command kCommands[r1 % 8] (the last: r2 << 8 | r3), param1..3 from r4..r6
//      (edge(), below), target system / component from r7 (bits 0-1: ours, 0, another; bits 2-3 the same)
//   2  PARAM_SET: the parameter r1 of the served table (r1 >= count: a name no parameter has), the
//      value edge(r2) or, with r3 bit 0, the bits r4..r7; param_type r8 % 3: REAL32, INT32, UINT8
//   3  PARAM_REQUEST_READ: by index (int16 r1 << 8 | r2; -1 by the name of parameter r3), or with
//      r4 bit 0 PARAM_REQUEST_LIST (to component r5 % 2)
//   4  SET_ATTITUDE_TARGET: q from edge(r1..r4), or with r5 bit 0 from the Euler angles
//      (r6, r7, r8) as signed bytes / 40 rad; type_mask r9
//   5  1 + (r1 & 0x0F) control periods (clock + 1 ms; a sensor sample unless r2 bit 0)
//   6  a v1 frame (the same COMMAND_LONG as kind 1) and a frame of an unknown message ID
// Checks (abort on failure), after every step: every byte the FC wrote parses into good frames
// (when the link takes whole packets); the endpoint's bytesOut is the link's txBytes, and its sent
// packets plus linkDrops are the link's writes; a sendDue() sends at most maxMessagesPerSendDue
// budgeted messages (the STATUSTEXTs it sends on fault transitions aside); the node's configuration
// keeps every served parameter in its range; the law's target passes its own check.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/gcs_endpoint.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <vector>

namespace {

using namespace fsmc;
namespace mv = fsmc::mavlink;

#define FUZZ_CHECK(cond)                                                          \
    do {                                                                          \
        if (!(cond)) {                                                            \
            std::fprintf(stderr, "fuzz_gcs_endpoint: check failed: %s\n", #cond); \
            std::abort();                                                         \
        }                                                                         \
    } while (0)

class Link final : public hal::ByteLink {
public:
    std::size_t read(std::uint8_t* dst, std::size_t max) noexcept override {
        std::size_t n = 0;
        while (n < max && !in.empty()) {
            dst[n++] = in.front();
            in.pop_front();
        }
        c_.rxBytes += n;
        return n;
    }
    std::size_t write(const std::uint8_t* src, std::size_t size) noexcept override {
        const std::size_t n = std::min(size, accept);
        out.insert(out.end(), src, src + n);
        c_.txBytes += n;
        c_.txDropped += size - n;
        ++writes;
        // The packet's message ID (v2: bytes 7..9), whether the link took it whole or not.
        if (size >= 10 && src[0] == 0xFD && (src[7] | (src[8] << 8) | (src[9] << 16)) == 253) ++texts;
        return n;
    }
    [[nodiscard]] hal::ByteLinkCounters counters() const noexcept override { return c_; }
    std::deque<std::uint8_t> in;
    std::vector<std::uint8_t> out;
    std::size_t accept = SIZE_MAX;
    std::uint64_t writes = 0;
    std::uint64_t texts = 0;  ///< STATUSTEXT packets written

private:
    hal::ByteLinkCounters c_{};
};

float edge(std::uint8_t b) {
    static constexpr std::array<float, 16> kEdges{0.0f, 1.0f, -1.0f, 2.0f, 0.5f, 148.0f, 244.0f, 30.0f,
                                                  36.0f, 100000.0f, -2.0f, 1e9f, 0.0f, 0.0f, 0.0f, 1e-30f};
    switch (b >> 4) {
        case 0xC: return std::numeric_limits<float>::quiet_NaN();
        case 0xD: return std::numeric_limits<float>::infinity();
        case 0xE: return -std::numeric_limits<float>::infinity();
        default: break;
    }
    return (b & 0x80) != 0 ? static_cast<float>(static_cast<std::int8_t>(b)) / 8.0f : kEdges[b & 0x0F];
}

template <class C>
struct Rig {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    node::FcConfig cfg;
    C ctl;
    node::RangeCheckHooks<control::kKindOf<C>> hooks;
    node::FcNode<C> fc;
    Link link;
    node::GcsConfig gcfg;
    node::GcsEndpoint<node::FcNode<C>> gcs;
    mv::Parser station;
    can::AliveCounter counter;
    std::uint64_t k = 0;
    std::uint8_t seq = 0;

    Rig(const node::FcConfig& c, const node::GcsConfig& g)
        : cfg(c), ctl(control::makeController<C>(c.controller)), fc(c, *fcPort, clock, ctl, hooks), gcfg(g),
          gcs(g, fc, link, clock) {}

    template <class M>
    void send(const M& m, std::uint8_t sys = 255, std::uint8_t comp = 190) {
        std::array<std::uint8_t, mv::kMaxFrameLen> b{};
        const std::size_t n = mv::encodeFrame(m, seq++, sys, comp, b.data());
        link.in.insert(link.in.end(), b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n));
    }

    void period(bool sample) {
        clock.set(++k * 1000);
        if (sample) {
            const std::uint8_t c = counter.take();
            (void)tool->send(can::encodeAttitude<double>(Eigen::Vector3d(0.1, -0.1, 0.2), c));
            (void)tool->send(can::encodeRates<double>(Eigen::Vector3d(0.0, 0.0, 0.0), c));
        }
        (void)fc.poll();
        gcs.poll();
        fc.tick();
        const std::uint64_t writes = link.writes;
        const std::uint64_t texts = link.texts;
        gcs.sendDue();
        const std::uint64_t textsHere = link.texts - texts;
        FUZZ_CHECK(link.writes - writes - textsHere <= gcfg.maxMessagesPerSendDue);
        hal::CanFrame f;
        while (tool->receive(f) == hal::IoResult::Done) {
        }
    }

    void check() {
        if (link.accept == SIZE_MAX) {
            const std::uint64_t bad = station.counters().badCrc + station.counters().garbageBytes;
            station.feed(link.out.data(), link.out.size(), [](const mv::Frame&) {});
            FUZZ_CHECK(station.counters().badCrc + station.counters().garbageBytes == bad);
        }
        link.out.clear();
        const node::GcsCounters& c = gcs.counters();
        FUZZ_CHECK(c.bytesOut == link.counters().txBytes);
        std::uint64_t sent = 0;
        for (std::uint64_t s : c.sent) sent += s;
        FUZZ_CHECK(sent + c.linkDrops == link.writes);
        FUZZ_CHECK(c.bytesIn == link.counters().rxBytes);
        FUZZ_CHECK(node::paramsInRange(fc.params().config(), node::kServedParams<control::kKindOf<C>>));
        FUZZ_CHECK(ctl.checkTarget(ctl.target()) == control::TargetCheck::Accepted);
    }
};

mv::CommandLong commandOf(const std::uint8_t* r) {
    static constexpr std::array<std::uint16_t, 7> kCommands{400, 512, 520, 511, 510, 245, 176};
    mv::CommandLong c{};
    c.command = (r[1] % 8) < 7 ? kCommands[r[1] % 8] : static_cast<std::uint16_t>((r[2] << 8) | r[3]);
    c.param1 = edge(r[4]);
    c.param2 = edge(r[5]);
    c.param3 = edge(r[6]);
    static constexpr std::array<std::uint8_t, 4> kIds{1, 0, 42, 1};
    c.target_system = kIds[r[7] & 3];
    c.target_component = kIds[(r[7] >> 2) & 3];
    return c;
}

template <class C>
void run(const std::uint8_t* data, std::size_t size, std::uint8_t options) {
    node::FcConfig cfg;
    cfg.armAtStart = (options & 2) != 0;
    if ((options & 4) != 0) cfg.actuators = node::Actuators::Motors;
    node::GcsConfig g;
    if ((options & 8) != 0) g.linkBytesPerS = 300;
    Rig<C> rig(cfg, g);
    if ((options & 16) != 0) rig.link.accept = 20;
    constexpr std::size_t kStep = 16;
    constexpr std::size_t kMaxSteps = 256;
    std::uint64_t periods = 0;
    for (std::size_t at = 0, n = 0; at < size && n < kMaxSteps; at += kStep, ++n) {
        std::array<std::uint8_t, kStep> r{};
        std::memcpy(r.data(), data + at, std::min(kStep, size - at));
        auto& ps = rig.fc.params();
        switch (r[0] % 7) {
            case 0: rig.link.in.insert(rig.link.in.end(), r.begin() + 1, r.end()); break;
            case 1: rig.send(commandOf(r.data())); break;
            case 2: {
                mv::ParamSet m{};
                m.target_system = 1;
                m.target_component = 1;
                if (r[1] < ps.count()) {
                    m.param_id = node::mavlinkParamName(ps.info(r[1]).name).id;
                } else {
                    std::memcpy(m.param_id.data(), "NO_SUCH_PARAM_XY", 16);
                }
                if ((r[3] & 1) != 0) {
                    std::uint32_t bits = 0;
                    std::memcpy(&bits, r.data() + 4, 4);
                    m.param_value = std::bit_cast<float>(bits);
                } else {
                    m.param_value = edge(r[2]);
                }
                static constexpr std::array<std::uint8_t, 3> kTypes{mv::MAV_PARAM_TYPE_REAL32, mv::MAV_PARAM_TYPE_INT32,
                                                                    mv::MAV_PARAM_TYPE_UINT8};
                m.param_type = kTypes[r[8] % 3];
                rig.send(m);
                break;
            }
            case 3:
                if ((r[4] & 1) != 0) {
                    mv::ParamRequestList m{};
                    m.target_system = 1;
                    m.target_component = static_cast<std::uint8_t>(r[5] % 2);
                    rig.send(m);
                } else {
                    mv::ParamRequestRead m{};
                    m.target_system = 1;
                    m.target_component = 1;
                    m.param_index = static_cast<std::int16_t>((r[1] << 8) | r[2]);
                    if (m.param_index == -1 && r[3] < ps.count()) m.param_id = node::mavlinkParamName(ps.info(r[3]).name).id;
                    rig.send(m);
                }
                break;
            case 4: {
                mv::SetAttitudeTarget m{};
                m.target_system = 1;
                m.target_component = 1;
                if ((r[5] & 1) != 0) {
                    const auto q = math::quaternionFromEuler<float>(
                        {static_cast<float>(static_cast<std::int8_t>(r[6])) / 40.0f,
                         static_cast<float>(static_cast<std::int8_t>(r[7])) / 40.0f,
                         static_cast<float>(static_cast<std::int8_t>(r[8])) / 40.0f});
                    m.q = {q.w, q.x, q.y, q.z};
                } else {
                    m.q = {edge(r[1]), edge(r[2]), edge(r[3]), edge(r[4])};
                }
                m.type_mask = r[9];
                rig.send(m);
                break;
            }
            case 5: {
                const int count = 1 + (r[1] & 0x0F);
                for (int i = 0; i < count && periods < 4000; ++i, ++periods) rig.period((r[2] & 1) == 0);
                break;
            }
            case 6: {
                std::array<std::uint8_t, mv::kMaxFrameLen> b{};
                const std::size_t n1 = mv::encodeFrameV1(commandOf(r.data()), rig.seq++, 255, 190, b.data());
                rig.link.in.insert(rig.link.in.end(), b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n1));
                const std::array<std::uint8_t, 4> payload{r[8], r[9], r[10], r[11]};
                const std::size_t n2 = mv::encodeFrameBytes(60000u + r[12], r[13], payload.data(), payload.size(), rig.seq++, 255,
                                                            190, b.data());
                rig.link.in.insert(rig.link.in.end(), b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n2));
                break;
            }
            default: break;
        }
        // A request is served by the next poll; one period after each step that is not one.
        if (r[0] % 7 != 5 && periods < 4000) {
            rig.period(true);
            ++periods;
        }
        rig.check();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::uint8_t options = data[0];
    if ((options & 1) != 0) {
        if ((options & 32) != 0) {
            run<control::CascadedPid<fixed::Q16>>(data + 1, size - 1, options);
        } else {
            run<control::FuzzySmc<fixed::Q16>>(data + 1, size - 1, options);
        }
    } else if ((options & 32) != 0) {
        run<control::CascadedPid<float>>(data + 1, size - 1, options);
    } else {
        run<control::FuzzySmc<float>>(data + 1, size - 1, options);
    }
    return 0;
}

// libFuzzer harness: arbitrary bytes -> CAN frames -> every frame decoder of the protocol and the
// flight-controller node over the in-process bus.
//
// Input layout: byte 0 = node options (bit 0 arm at start, bits 1-2 telemetry/status divider
// choice, bit 3 sensors imu: the node flies IMU_GYRO + IMU_ACCEL and MAG through its estimator
// instead of ATTITUDE + RATES), then records of 11 bytes (a short last record is zero-padded):
//   b0 b1  identifier: b0 bit 7 set -> one of the protocol's IDs (b1 picks it), else
//          ((b0 & 0x07) << 8) | b1 (11-bit) or, with b0 bit 6, a 29-bit extended ID from b0..b1
//   b2     bits 0-3 DLC (values 9..15 are kept: decoders must reject them), bit 4: repair the
//          CRC (e2eProtect keeping the counter in data[6]) so frames pass E2E, bit 5:
//          tick the node after this frame, bit 6: advance the clock by 1 ms
//   b3..b10 data[0..7]
// Checks: no crash / sanitizer report; the node never commands a non-finite moment; every frame
// the node sends is well-formed (standard ID, DLC 8, valid CRC) and decodes with finite signals.
#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/frame_decoder.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>

namespace {

using namespace fsmc;

constexpr std::array<std::uint32_t, 17> kIds{can::kArmCommandId, can::kMomentCommandId, can::kAttitudeId,
                                             can::kRatesId,      can::kSetpointId,      can::kFcStatusId,
                                             can::kFcE2eId,      can::kFcHealthId,      can::kTelemSId,
                                             can::kTelemEtaId,   can::kTelemSdotId,     can::kFcTargetId,
                                             can::kFcCanId,      can::kImuGyroId,       can::kImuAccelId,
                                             can::kMagId,        0x7FF};

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_can_frames: %s\n", what);
    std::abort();
}

template <class T>
void touch(const T& v) {
    // Keep the optimiser from dropping the decode.
    volatile std::uint8_t sink = 0;
    sink = static_cast<std::uint8_t>(sizeof(v));
    (void)sink;
}

/// A raw sensor frame that unpacks packs back to the same bytes 0-5 and clip bits (byte 6 bits 4-6),
/// and its samples are finite.
template <std::uint32_t Id>
void checkSensor(const std::optional<can::SensorRaw<Id>>& raw, const hal::CanFrame& f) {
    if (!raw) return;
    if (raw->clipped > 7) die("sensor frame: clip flags beyond bits 0-2");
    const hal::CanFrame again = can::detail::packSensor(*raw, can::e2eCounterOf(f));
    for (std::size_t i = 0; i < 6; ++i) {
        if (again.data[i] != f.data[i]) die("sensor frame: repack changed a signal byte");
    }
    if ((again.data[6] & 0x7Fu) != (f.data[6] & 0x7Fu)) die("sensor frame: repack changed the counter or clip bits");
    for (const float v : can::physicalOf(*raw)) {
        if (!std::isfinite(v)) die("sensor frame: non-finite physical value");
    }
}

void decodeEverything(const hal::CanFrame& f, can::E2eReceiver& rx) {
    if (const auto m = can::unpackMomentCommand(f)) {
        for (const auto r : m->moment) {
            if (!std::isfinite(can::momentFromRaw(r))) die("momentFromRaw not finite");
        }
    }
    touch(can::unpackAttitude(f));
    touch(can::unpackRates(f));
    touch(can::unpackSetpoint(f));
    touch(can::unpackTelemS(f));
    touch(can::unpackTelemEta(f));
    touch(can::unpackTelemSdot(f));
    touch(can::unpackArmCommand(f));
    touch(can::armRequestOf(f));
    touch(can::unpackFcStatus(f));
    touch(can::unpackFcE2e(f));
    touch(can::unpackFcHealth(f));
    touch(can::unpackFcTarget(f));
    touch(can::unpackFcCan(f));
    checkSensor(can::unpackImuGyro(f), f);
    checkSensor(can::unpackImuAccel(f), f);
    checkSensor(can::unpackMag(f), f);
    touch(rx.check(f));
    if (const auto d = sim::decodeFrame(f)) {
        if (d->count > d->signals.size()) die("decodeFrame: count > signals");
        for (std::size_t i = 0; i < d->count; ++i) {
            if (!std::isfinite(d->signals[i].value)) die("decodeFrame: non-finite signal");
        }
    }
}

void checkNodeOutput(const hal::CanFrame& f) {
    if (f.extended || f.dlc != 8) die("node sent a malformed frame (extended or DLC != 8)");
    if (!can::e2eCrcOk(f)) die("node sent a frame with a bad CRC");
    const auto d = sim::decodeFrame(f);
    if (!d) die("node sent a frame decodeFrame does not know");
    for (std::size_t i = 0; i < d->count; ++i) {
        if (!std::isfinite(d->signals[i].value)) die("node frame decodes to a non-finite signal");
    }
    if (f.id == can::kMomentCommandId) {
        const auto m = can::unpackMomentCommand(f);
        if (!m) die("node MOMENT_CMD does not decode");
        for (const auto r : m->moment) {
            if (!std::isfinite(can::momentFromRaw(r))) die("NaN moment on the wire");
        }
    }
}

struct Setup {
    sim::SilConfig cfg = sim::defaultConfig();
};
const Setup& setup() {
    static const Setup s;
    return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::uint8_t opts = data[0];
    ++data;
    --size;

    const sim::SilConfig& cfg = setup().cfg;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(cfg.controller());
    node::FcConfig ncfg = cfg.fc;  // dt 1 ms
    ncfg.armAtStart = (opts & 1u) != 0;
    ncfg.telemetryHz = (opts & 2u) != 0 ? 1000.0 : 100.0;  // every tick or every 10th
    ncfg.statusHz = (opts & 4u) != 0 ? 1000.0 : 10.0;      // every tick or every 100th
    if ((opts & 8u) != 0) {
        ncfg.sensors = node::SensorSource::Imu;
        ncfg.imuRateHz = 0.0;  // one pair per tick
    }
    node::RangeCheckHooks<control::ControllerKind::Fsmc> hooks;
    node::FcNode<control::FuzzySmc<float>> fc{ncfg, *fcPort, clock, ctl, hooks};

    std::array<can::E2eReceiver, kIds.size()> receivers{
        can::E2eReceiver{kIds[0]}, can::E2eReceiver{kIds[1]}, can::E2eReceiver{kIds[2]}, can::E2eReceiver{kIds[3]},
        can::E2eReceiver{kIds[4]}, can::E2eReceiver{kIds[5]}, can::E2eReceiver{kIds[6]}, can::E2eReceiver{kIds[7]},
        can::E2eReceiver{kIds[8]}, can::E2eReceiver{kIds[9]}, can::E2eReceiver{kIds[10]},
        can::E2eReceiver{kIds[11]}, can::E2eReceiver{kIds[12]}, can::E2eReceiver{kIds[13]},
        can::E2eReceiver{kIds[14]}, can::E2eReceiver{kIds[15]}, can::E2eReceiver{kIds[16], 0}};

    // One FC tick on what has arrived; its command must be finite, its frames well formed.
    auto tickAndCheck = [&] {
        (void)fc.poll();
        fc.tick();
        const auto& cmd = fc.loop().lastCommand();
        for (int i = 0; i < 3; ++i) {
            if (!std::isfinite(cmd(i))) die("FcNode commanded a non-finite moment");
        }
        hal::CanFrame out{};
        while (tool->receive(out) == hal::IoResult::Done) checkNodeOutput(out);
    };

    std::uint64_t now = 0;
    constexpr std::size_t kRecord = 11;
    for (std::size_t at = 0; at < size; at += kRecord) {
        std::array<std::uint8_t, kRecord> r{};
        for (std::size_t i = 0; i < kRecord && at + i < size; ++i) r[i] = data[at + i];

        hal::CanFrame f{};
        if ((r[0] & 0x80u) != 0) {
            f.id = kIds[r[1] % kIds.size()];
        } else if ((r[0] & 0x40u) != 0) {
            f.extended = true;
            f.id = ((static_cast<std::uint32_t>(r[0] & 0x1Fu) << 24) | (static_cast<std::uint32_t>(r[1]) << 16) |
                    (static_cast<std::uint32_t>(r[3]) << 8) | r[4]);
        } else {
            f.id = (static_cast<std::uint32_t>(r[0] & 0x07u) << 8) | r[1];
        }
        f.dlc = static_cast<std::uint8_t>(r[2] & 0x0Fu);
        for (std::size_t i = 0; i < 8; ++i) f.data[i] = r[3 + i];
        if ((r[2] & 0x10u) != 0) can::e2eProtect(f, can::e2eCounterOf(f));
        if ((r[2] & 0x40u) != 0) {
            now += 1000;
            clock.set(now);
        }
        f.timestampUs = now;

        // Decoders see every frame, DLC 9..15 included (they must reject it, not read past data).
        decodeEverything(f, receivers[(r[1] ^ r[0]) % receivers.size()]);

        // The bus only carries what a real bus can: DLC 0..8.
        if (f.dlc <= 8) (void)tool->send(f);

        if ((r[2] & 0x20u) != 0) tickAndCheck();
    }
    tickAndCheck();
    return 0;
}

#include "fsmc/sim/send_tools.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/dronecan_tool.hpp"
#include "fsmc/sim/schedule.hpp"

#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>
#include <thread>

namespace fsmc::sim {

namespace {

int fail(const std::string& msg, int code = 1) { return reportError("fsmc-send", msg, code); }

/// Alive counters survive between invocations (one file per interface), so consecutive commands
/// are never taken for repeats by the FC's end-to-end check. The file holds the last counter sent
/// of each frame (SETPOINT, ARM_CMD).
class CounterStore {
public:
    explicit CounterStore(const std::string& iface) : file_(iface, "counters") {
        const auto v = file_.read(2).value_or(std::vector<unsigned>{0, 0});  // no file: as if 0 had been sent last
        setpoint_ = can::AliveCounter(static_cast<std::uint8_t>(v[0] + 1));
        arm_ = can::AliveCounter(static_cast<std::uint8_t>(v[1] + 1));
    }
    std::uint8_t nextSetpoint() { return setpoint_.take(); }
    std::uint8_t nextArm() { return arm_.take(); }
    void save() const { file_.write({last(setpoint_), last(arm_)}); }

private:
    static unsigned last(const can::AliveCounter& c) {
        return (c.next() + can::kE2eCounterModulo - 1) & can::kE2eCounterMask;
    }
    SendStateFile file_;
    can::AliveCounter setpoint_, arm_;
};

}  // namespace

int FsmcSendTool::run(const SendRequest& r) {
    if (!r.param.empty() || r.value) return fail("--param and --set need --protocol dronecan", 2);
    if (r.target.empty() && r.schedule.empty() && !r.arm && !r.disarm) {
        return fail("nothing to send: give --target, --schedule, --arm or --disarm", 2);
    }
    if (!r.print && r.iface.empty()) return fail("--can IF is required unless --print is given", 2);
    try {
        std::vector<Setpoint> points;
        if (!r.target.empty()) {
            points.push_back({0.0, Eigen::Vector3d(r.target[0], r.target[1], r.target[2])});
            if (const std::string e = checkSetpointTarget(points.back().target); !e.empty()) return fail(e, 2);
        }
        if (!r.schedule.empty()) points = readScheduleFile(r.schedule);
        if (r.print && points.size() > 1) return fail("--print takes one frame: use --target, --arm or --disarm", 2);

        CounterStore store(r.iface.empty() ? "print" : r.iface);
        if (r.counter < 0) store.save();  // unchanged: an unwritable state file fails before anything is sent
        auto nextCounter = [&](bool isArm) {
            if (r.counter >= 0) return static_cast<std::uint8_t>(r.counter);
            return isArm ? store.nextArm() : store.nextSetpoint();
        };

        std::unique_ptr<hal::linux_can::SocketCanBus> bus;
        if (!r.print) {
            std::string err;
            hal::linux_can::SocketCanOptions o;
            o.interface = r.iface;
            o.sendOnly = true;
            bus = hal::linux_can::SocketCanBus::open(o, err);
            if (!bus) return fail(err);
        }
        auto emit = [&](const hal::CanFrame& f) -> bool {
            if (r.print) {
                std::printf("%s\n", frameText(f).c_str());
                return true;
            }
            for (int tries = 0; tries < 100; ++tries) {
                const auto res = bus->send(f);
                if (res == hal::IoResult::Done) return true;
                if (res == hal::IoResult::Error) return false;
                (void)bus->waitWritable(10);
            }
            return false;
        };

        installStopHandlers();
        if (r.arm || r.disarm) {
            const auto f = can::packArmCommand(r.arm ? can::ArmRequest::Arm : can::ArmRequest::Disarm, nextCounter(true));
            if (!emit(f)) return fail("cannot send on " + r.iface);
        }
        const auto start = std::chrono::steady_clock::now();
        for (const Setpoint& p : points) {
            std::this_thread::sleep_until(start + std::chrono::duration<double>(p.t));
            if (gStopRequested) break;
            const auto f = can::encodeSetpoint<double>(p.target, nextCounter(false));
            if (!emit(f)) return fail("cannot send on " + r.iface);
            if (!r.print && points.size() > 1) {
                std::printf("fsmc-send: t=%.3f s target %.4f %.4f %.4f\n", p.t, p.target(0), p.target(1), p.target(2));
            }
        }
        if (r.counter < 0) store.save();
        return gStopRequested ? 130 : 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}

int DronecanSendTool::run(const SendRequest& r) {
    if (!r.schedule.empty()) return fail("--schedule is for the fsmc protocol: send one --target at a time", 2);
    if (r.target.empty() && !r.arm && !r.disarm && r.param.empty()) {
        return fail("nothing to send: give --target, --arm, --disarm or --param", 2);
    }
    if (!r.print && r.iface.empty()) return fail("--can IF is required unless --print is given", 2);
    try {
        DronecanToolRequest q;
        q.iface = r.iface;
        q.print = r.print;
        q.source = static_cast<std::uint8_t>(r.source);
        q.fcNode = static_cast<std::uint8_t>(r.fcNode);
        if (r.transferId >= 0) q.transferId = static_cast<std::uint8_t>(r.transferId);
        q.target = r.target;
        if (r.arm || r.disarm) q.arm = r.arm;
        q.param = r.param;
        q.value = r.value;
        runDronecanTool(q);
        return 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}

}  // namespace fsmc::sim

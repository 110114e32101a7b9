// fsmc-send: set the flight controller's target attitude (one value or a timed schedule), arm and
// disarm it, with end-to-end protected frames. --print writes the frame in cansend syntax instead.
// --protocol dronecan: the same as DroneCAN transfers (fsmc.AttitudeTarget, safety.ArmingStatus)
// and parameter reads and writes (param.GetSet), e.g.
//   fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x --set 6
//
//   fsmc-send --can vcan0 --target 0.3 0.7 1.2
//   fsmc-send --can vcan0 --schedule setpoints.txt      lines: "t_s phi theta psi" (rad)
//   fsmc-send --can vcan0 --arm | --disarm
//   cansend vcan0 $(fsmc-send --print --target 0.1 0.2 0.3)
#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/dronecan_tool.hpp"
#include "fsmc/sim/schedule.hpp"

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-send", msg, code); }

using fsmc::sim::Setpoint;


/// Alive counters survive between invocations (one file per interface), so consecutive commands
/// are never taken for repeats by the FC's end-to-end check. The file holds the last counter sent
/// of each frame (SETPOINT, ARM_CMD).
class CounterStore {
public:
    explicit CounterStore(const std::string& iface) : file_(iface, "counters") {
        const auto v = file_.read(2).value_or(std::vector<unsigned>{0, 0});  // no file: as if 0 had been sent last
        setpoint_ = fsmc::can::AliveCounter(static_cast<std::uint8_t>(v[0] + 1));
        arm_ = fsmc::can::AliveCounter(static_cast<std::uint8_t>(v[1] + 1));
    }
    std::uint8_t nextSetpoint() { return setpoint_.take(); }
    std::uint8_t nextArm() { return arm_.take(); }
    void save() const { file_.write({last(setpoint_), last(arm_)}); }

private:
    static unsigned last(const fsmc::can::AliveCounter& c) {
        return (c.next() + fsmc::can::kE2eCounterModulo - 1) & fsmc::can::kE2eCounterMask;
    }
    fsmc::sim::SendStateFile file_;
    fsmc::can::AliveCounter setpoint_, arm_;
};

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-send: set the flight controller's target, arm or disarm it, over CAN"};
    std::string iface, schedule;
    std::vector<double> target;
    bool arm = false, disarm = false, print = false;
    int counter = -1;
    app.add_option("--can", iface, "CAN interface, e.g. vcan0");
    auto* tOpt = app.add_option("--target", target, "Target attitude PHI THETA PSI [rad]")->expected(3);
    auto* sOpt = app.add_option("--schedule", schedule, "File of timed setpoints: 't phi theta psi' per line")
                     ->check(CLI::ExistingFile);
    auto* aOpt = app.add_flag("--arm", arm, "Arm the flight controller");
    auto* dOpt = app.add_flag("--disarm", disarm, "Disarm the flight controller");
    app.add_flag("--print", print, "Print the frame in cansend syntax (ID#DATA) instead of sending it");
    app.add_option("--counter", counter, "Alive counter to use (0..15); default: the next one for this interface")
        ->check(fsmc::sim::integerIn(0, 15));
    std::string protocol = "fsmc", param;
    std::optional<double> setValue;
    int fcNode = 10, source = 127, transferId = -1;
    app.add_option("--protocol", protocol, "fsmc (the project's frames) or dronecan")->check(fsmc::sim::isChoice("protocol"));
    app.add_option("--param", param, "DroneCAN: read the FC's parameter NAME (or #INDEX); with --set, write it");
    app.add_option("--set", setValue, "DroneCAN: the value to write to --param");
    app.add_option("--node", fcNode, "DroneCAN: the flight controller's node ID")->check(fsmc::sim::integerIn(1, 127));
    app.add_option("--source", source, "DroneCAN: this tool's node ID")->check(fsmc::sim::integerIn(1, 127));
    app.add_option("--transfer-id", transferId, "DroneCAN: transfer ID (0..31); default: the next one for this interface")
        ->check(fsmc::sim::integerIn(0, 31));
    tOpt->excludes(sOpt)->excludes(aOpt)->excludes(dOpt);
    sOpt->excludes(aOpt)->excludes(dOpt);
    aOpt->excludes(dOpt);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-send")) return *rc;
    if (protocol == "dronecan") {
        if (!schedule.empty()) return fail("--schedule is for the fsmc protocol: send one --target at a time", 2);
        if (target.empty() && !arm && !disarm && param.empty()) {
            return fail("nothing to send: give --target, --arm, --disarm or --param", 2);
        }
        if (!print && iface.empty()) return fail("--can IF is required unless --print is given", 2);
        try {
            fsmc::sim::DronecanToolRequest r;
            r.iface = iface;
            r.print = print;
            r.source = static_cast<std::uint8_t>(source);
            r.fcNode = static_cast<std::uint8_t>(fcNode);
            if (transferId >= 0) r.transferId = static_cast<std::uint8_t>(transferId);
            r.target = target;
            if (arm || disarm) r.arm = arm;
            r.param = param;
            r.value = setValue;
            fsmc::sim::runDronecanTool(r);
            return 0;
        } catch (const std::exception& e) {
            return fail(e.what());
        }
    }
    if (!param.empty() || setValue) return fail("--param and --set need --protocol dronecan", 2);
    if (target.empty() && schedule.empty() && !arm && !disarm) {
        return fail("nothing to send: give --target, --schedule, --arm or --disarm", 2);
    }
    if (!print && iface.empty()) return fail("--can IF is required unless --print is given", 2);
    try {
        std::vector<Setpoint> points;
        if (!target.empty()) {
            points.push_back({0.0, Eigen::Vector3d(target[0], target[1], target[2])});
            if (const std::string e = fsmc::sim::checkSetpointTarget(points.back().target); !e.empty()) return fail(e, 2);
        }
        if (!schedule.empty()) points = fsmc::sim::readScheduleFile(schedule);
        if (print && points.size() > 1) return fail("--print takes one frame: use --target, --arm or --disarm", 2);

        CounterStore store(iface.empty() ? "print" : iface);
        if (counter < 0) store.save();  // unchanged: an unwritable state file fails before anything is sent
        auto nextCounter = [&](bool isArm) {
            if (counter >= 0) return static_cast<std::uint8_t>(counter);
            return isArm ? store.nextArm() : store.nextSetpoint();
        };

        std::unique_ptr<fsmc::hal::linux_can::SocketCanBus> bus;
        if (!print) {
            std::string err;
            fsmc::hal::linux_can::SocketCanOptions o;
            o.interface = iface;
            o.sendOnly = true;
            bus = fsmc::hal::linux_can::SocketCanBus::open(o, err);
            if (!bus) return fail(err);
        }
        auto emit = [&](const fsmc::hal::CanFrame& f) -> bool {
            if (print) {
                std::printf("%s\n", fsmc::sim::frameText(f).c_str());
                return true;
            }
            for (int tries = 0; tries < 100; ++tries) {
                const auto r = bus->send(f);
                if (r == fsmc::hal::IoResult::Done) return true;
                if (r == fsmc::hal::IoResult::Error) return false;
                (void)bus->waitWritable(10);
            }
            return false;
        };

        fsmc::sim::installStopHandlers();
        if (arm || disarm) {
            const auto f = fsmc::can::packArmCommand(arm ? fsmc::can::ArmRequest::Arm : fsmc::can::ArmRequest::Disarm,
                                                     nextCounter(true));
            if (!emit(f)) return fail("cannot send on " + iface);
        }
        const auto start = std::chrono::steady_clock::now();
        for (const Setpoint& p : points) {
            std::this_thread::sleep_until(start + std::chrono::duration<double>(p.t));
            if (fsmc::sim::gStopRequested) break;
            const auto f = fsmc::can::encodeSetpoint<double>(p.target, nextCounter(false));
            if (!emit(f)) return fail("cannot send on " + iface);
            if (!print && points.size() > 1) {
                std::printf("fsmc-send: t=%.3f s target %.4f %.4f %.4f\n", p.t, p.target(0), p.target(1), p.target(2));
            }
        }
        if (counter < 0) store.save();
        return fsmc::sim::gStopRequested ? 130 : 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}

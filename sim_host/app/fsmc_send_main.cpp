// fsmc-send: set the flight controller's target attitude (one value or a timed schedule), arm and
// disarm it, with end-to-end protected frames. --print writes the frame in cansend syntax instead.
// --protocol dronecan: the same as DroneCAN transfers (fsmc.AttitudeTarget, safety.ArmingStatus)
// and parameter reads and writes (param.GetSet). The protocol's profile picks the tool
// (send_tools.hpp); this file only reads the command line. E.g.
//   fsmc-send --protocol dronecan --can vcan0 --param fsmc.lambda_x --set 6
//
//   fsmc-send --can vcan0 --target 0.3 0.7 1.2
//   fsmc-send --can vcan0 --schedule setpoints.txt      lines: "t_s phi theta psi" (rad)
//   fsmc-send --can vcan0 --arm | --disarm
//   cansend vcan0 $(fsmc-send --print --target 0.1 0.2 0.3)
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/send_tools.hpp"

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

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
    fsmc::sim::SendRequest r;
    r.iface = iface;
    r.print = print;
    r.target = target;
    r.schedule = schedule;
    r.arm = arm;
    r.disarm = disarm;
    r.counter = counter;
    r.param = param;
    r.value = setValue;
    r.fcNode = fcNode;
    r.source = source;
    r.transferId = transferId;
    // The protocol's profile names the tool; each reports its own errors (one line, exit 1 or 2).
    return fsmc::sim::withProfile(fsmc::sim::parseProtocol(protocol),
                                  [&]<class Profile>(Profile) { return Profile::SendTool::run(r); });
}

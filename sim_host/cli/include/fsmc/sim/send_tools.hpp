// fsmc-send's tools, one per protocol (a protocol profile's SendTool, protocol_profile.hpp): what
// a ground station sends the flight controller, on an interface or printed in cansend syntax.
//   FsmcSendTool      SETPOINT frames (one target, or a timed schedule) and ARM_CMD, their alive
//                     counters kept per interface between invocations
//   DronecanSendTool  fsmc.AttitudeTarget, safety.ArmingStatus and param.GetSet requests from a
//                     tool node (dronecan_tool.hpp)
// Each refuses what its protocol cannot send (exit 2: a bad command line) and reports every error
// as one line "fsmc-send: error: ..." (cli_common.hpp's reportError).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace fsmc::sim {

/// What fsmc-send's command line asks, for either protocol.
struct SendRequest {
    std::string iface;            ///< the CAN interface; empty with print
    bool print = false;           ///< print the frames in cansend syntax instead of sending them
    std::vector<double> target;   ///< roll, pitch, yaw [rad], or empty
    std::string schedule;         ///< a file of timed setpoints, or empty
    bool arm = false, disarm = false;
    int counter = -1;             ///< fsmc: the alive counter to use (0..15); -1: the next one for the interface
    std::string param;            ///< DroneCAN: a parameter (name or "#INDEX") to read, or to write with `value`
    std::optional<double> value;  ///< DroneCAN: the value to write
    int fcNode = 10;              ///< DroneCAN: the flight controller's node ID
    int source = 127;             ///< DroneCAN: this tool's node ID
    int transferId = -1;          ///< DroneCAN: the transfer ID (0..31); -1: the next one for the interface
};

struct FsmcSendTool {
    /// Send (or print) what `r` asks; returns the exit status (130 when stopped by a signal).
    static int run(const SendRequest& r);
};

struct DronecanSendTool {
    static int run(const SendRequest& r);
};

}  // namespace fsmc::sim

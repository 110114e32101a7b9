// A protocol profile: one type per protocol carrying everything the host does differently in it,
// so that no runner, program or node branches on the protocol. withProfile() below is the one
// place on the host that maps the configured protocol (SilConfig::protocol, config.json
// `protocol`) to its profile; everything else is a template over the profile it is handed (the
// board picks its profile with a header: firmware/board/protocols/<protocol>.hpp).
//
// A profile P (FsmcProfile in fsmc_profile.hpp, DronecanProfile in dronecan_profile.hpp) has:
//   kProtocol, kName                   its value of Protocol and its config.json name
//   kFcFilters, kVehicleFilters        each node's receive filters (hal::IdFilter lists)
//   kDefaults                          the keys it sets where no layer of the configuration did,
//                                      each with its reason (ProfileDefault; config_json.hpp's
//                                      ConfigLayers applies them, the programs show them)
//   kHalTransport                      whether transport hal (the bare loop's MOMENT_CMD) is it
//   kCommandName, kOption              what the programs call its command, and the option a
//                                      program's command line adds to speak it
//   FcNode<C>, makeFcNode(...)         the flight-controller node, a node::FlightControllerNode
//                                      (poll, tick, its services and telemetry)
//   VehicleIo                          the vehicle's side of the bus (vehicle_io.hpp)
//   GroundIo                           a ground station's setpoints (fsmc-sil's schedule)
//   LogDecoder                         fsmc-log's decoder (sim_host/formats, log_decoders.hpp)
//   SendTool                           fsmc-send's tool (sim_host/cli, send_tools.hpp)
//   validate(c)                        its rules on a configuration (throws, one sentence why)
//   busLoad(c), kBusLoadUnit           its worst-case bus-load rows (bus_load.hpp)
// A new protocol is a new profile and one more case below.
#pragma once

#include "fsmc/sim/dronecan_profile.hpp"
#include "fsmc/sim/fsmc_profile.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <string_view>
#include <utility>

namespace fsmc::sim {

/// Call f(Profile{}) with the profile of `protocol`; returns what f returns (the same type for
/// every profile).
template <class F>
decltype(auto) withProfile(Protocol protocol, F&& f) {
    switch (protocol) {
        case Protocol::Dronecan: return std::forward<F>(f)(DronecanProfile{});
        case Protocol::Fsmc: break;
    }
    return std::forward<F>(f)(FsmcProfile{});
}

/// The protocol named `text` ("fsmc", "dronecan"); throws std::invalid_argument otherwise.
[[nodiscard]] Protocol parseProtocol(std::string_view text);

}  // namespace fsmc::sim

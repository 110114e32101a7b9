// fsmc-sil --bus IF: the flight-controller node and the vehicle in this process, each on its own
// socket of a real SocketCAN interface (vcan0, can0), a third socket recording the bus; stepped
// by the one lock-step routine, waiting on the sockets, in the configured protocol (its profile's
// nodes and filters, protocol_profile.hpp). Also opens a SocketCAN bus for a node
// with the node's receive filters (fsmc-fc, fsmc-plant).
#pragma once

#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <memory>
#include <span>
#include <string>

namespace fsmc::sim {

/// A non-blocking socket on `iface` that takes only the frames `filters` accept (a node's list
/// from fsmc/can/protocol.hpp), with a receive buffer of `rcvbufBytes`. Throws
/// std::runtime_error with the backend's sentence when it cannot be opened.
[[nodiscard]] std::unique_ptr<hal::linux_can::SocketCanBus> openNodeBus(const std::string& iface,
                                                                        std::span<const hal::IdFilter> filters,
                                                                        int rcvbufBytes = 1 << 20);

/// The run of `cfg` (transport can) over the interface `iface`; the bus tap sees every frame on
/// the interface, stamped with the simulation's time. Throws std::runtime_error when the
/// interface cannot be used or a frame does not come back within 2 s.
[[nodiscard]] SilResult runSilOnInterface(const SilConfig& cfg, const std::string& iface, bool keepRows = true,
                                          const RunTaps& taps = {});

}  // namespace fsmc::sim

// DroneCAN transfers -> named fields, for fsmc-log --protocol dronecan (docs/dronecan.md, "Logging").
//
// dronecanLogTypes() is the receive table of a bus monitor: every type of
// firmware/include/fsmc/dronecan/types.hpp that the decoder knows (messages, and both the request
// and the response of each service). decodeDronecanTransfer() turns the payload of a completed
// transfer into (field, value) pairs through the codecs of types.hpp, e.g. for a NodeStatus:
// uptime_sec=12, health=0, mode=0, sub_mode=0, vendor_specific_status_code=4660.
//
// The vendor type fsmc.AttitudeTarget is decoded at the ID the bus uses (DronecanTypeIds: default
// its DSDL file's 20720; fsmc-log --dronecan-type-id fsmc.AttitudeTarget=ID); the standard and
// ardupilot types at their fixed IDs.
#pragma once

#include "fsmc/dronecan/frame.hpp"
#include "fsmc/dronecan/rx.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::sim {

/// One decoded field: a DSDL-style name ("orientation.x", "commands[0].actuator_id", "name") and
/// its value as text (integers in decimal, floats with %.9g, strings as received).
struct DronecanField {
    std::string name;
    std::string value;
};

struct DronecanDecoded {
    std::string_view typeName;  ///< the full DSDL name, e.g. "uavcan.equipment.ahrs.Solution"
    std::vector<DronecanField> fields;
    /// Empty when the payload decoded; else why not ("truncated", "trailing bytes", ...), fields empty.
    std::string error;
};

/// The data type IDs of the configurable (vendor) types on the bus decoded.
struct DronecanTypeIds {
    std::uint16_t attitudeTarget;  ///< fsmc.AttitudeTarget (message)
    DronecanTypeIds() noexcept;    ///< the defaults: each type's DSDL file's ID
};

/// Parse one `--dronecan-type-id` assignment, "fsmc.AttitudeTarget=ID" (ID 0..65535, a message ID
/// no other decoded type has), into `ids`; false with one sentence in `error`.
bool parseDronecanTypeId(const std::string& assignment, DronecanTypeIds& ids, std::string& error);

/// The number of rows of the receive table (every (data type ID, kind) decoded here).
inline constexpr std::size_t kDronecanLogTypeCount = 21;
/// The receive table for a promiscuous Reassembler: every (data type ID, kind) decoded here, the
/// configurable types at `ids`.
[[nodiscard]] std::array<dronecan::KnownType, kDronecanLogTypeCount> dronecanLogTypes(const DronecanTypeIds& ids = {});

/// The receive table at the default IDs (static storage).
[[nodiscard]] dronecan::TypeTable dronecanLogTable() noexcept;

/// The full DSDL name of (data type ID, kind), or nullopt for a type the decoder does not know.
[[nodiscard]] std::optional<std::string_view> dronecanTypeName(std::uint16_t dataTypeId, dronecan::TransferKind kind,
                                                               const DronecanTypeIds& ids = {});

/// What a field's meaning depends on beyond the payload.
struct DronecanDecodeContext {
    bool anonymous = false;             ///< the transfer's source is 0 (dynamic_node_id.Allocation requests)
    std::size_t allocatorUidBytes = 0;  ///< unique ID bytes in the allocator's last Allocation (its stage)
};

/// Decode one transfer's payload; nullopt for a type the decoder does not know.
[[nodiscard]] std::optional<DronecanDecoded> decodeDronecanTransfer(std::uint16_t dataTypeId,
                                                                    dronecan::TransferKind kind,
                                                                    std::span<const std::uint8_t> payload,
                                                                    const DronecanTypeIds& ids = {},
                                                                    const DronecanDecodeContext& ctx = {});

/// "message", "request" or "response".
[[nodiscard]] std::string_view transferKindName(dronecan::TransferKind kind) noexcept;

}  // namespace fsmc::sim

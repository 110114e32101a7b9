// A value a protocol profile gives a configuration key that no layer of the configuration set
// (the defaults, config.json, the command line), with its reason: DroneCAN's 2 ms period, for
// one. config_json.hpp applies them (ConfigLayers::resolve) and says which it applied; the
// programs print them (--print-config, a run's first line).
#pragma once

#include <cstdint>
#include <string_view>
#include <variant>

namespace fsmc::sim {

struct ProfileDefault {
    std::string_view key;                                         ///< the config.json key ("dt")
    std::variant<double, std::int64_t, std::string_view> value;  ///< a number, an integer or a choice
    std::string_view reason;                                      ///< why, one clause
};

}  // namespace fsmc::sim

// The controller a SilConfig names, in the scalar its `numeric` names: the host's run-time choice
// over the firmware's one factory (control::makeController, controller_config.hpp).
#pragma once

#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <stdexcept>
#include <string>

namespace fsmc::sim {

/// Build the controller `c` asks for (numeric x kind), its target set, and call `f(controller)`;
/// returns what f returns. Throws std::invalid_argument when a parameter does not fit the numeric
/// type (a Q16 conversion saturated).
template <class F>
decltype(auto) withController(const SilConfig& c, F&& f) {
    auto run = [&](auto tag) -> decltype(auto) {
        using T = decltype(tag);
        if constexpr (fixed::isFixed<T>) fixed::clearOverflow();  // the one global flag: Q16 only
        return control::visitController<T>(c.controller(), [&](auto& ctl) -> decltype(auto) {
            if (math::ScalarStatus<T>::takeOverflow()) {
                throw std::invalid_argument("a parameter does not fit the numeric type '" +
                                            std::string(nameOf(c.numeric)) + "' (see docs/q-format.md for its ranges)");
            }
            return f(ctl);
        });
    };
    if (c.numeric == Numeric::Q16) return run(fixed::Q16{});
    return run(float{});
}

}  // namespace fsmc::sim

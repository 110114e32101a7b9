// The host board: what firmware/board/ needs of a board (boards/<board>.hpp: hal::drivers, the
// clock plan, the QEMU machine), on the host, where the peripherals are register blocks in RAM
// and the bxCAN ones sit behind the register-level model (bxcan_model.hpp). The board's
// composition (links/bxcan.hpp, protocols/<protocol>.hpp, the driver, the node) compiles against
// it unchanged: it is FSMC_BOARD_TRAITS of the host's board runs (board_composition.cpp).
#pragma once

#include "fsmc/hal/stm32f2/clock_plan.hpp"
#include "fsmc/hal/stm32f4/bxcan.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/gpio.hpp"
#include "fsmc/hal/stm32f4/nvic.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::sim::board_host {

/// The register blocks the composition touches: RCC (clock gates), GPIO B (the CAN pins), the
/// NVIC and both bxCAN controllers. One run owns them (BoardRun), `current()` is its set.
struct Peripherals {
    hal::stm32f4::RccRegs rcc{};
    hal::stm32f4::GpioRegs gpioB{};
    hal::stm32f4::NvicRegs nvic{};
    hal::stm32f4::CanRegs can1{};
    hal::stm32f4::CanRegs can2{};
};

/// The run's peripherals (set by the run before the composition starts; one run at a time per thread).
Peripherals& current() noexcept;
void setCurrent(Peripherals* p) noexcept;

inline hal::stm32f4::RccRegs& rcc() noexcept { return current().rcc; }
inline hal::stm32f4::GpioRegs& gpioB() noexcept { return current().gpioB; }
inline hal::stm32f4::NvicRegs& nvic() noexcept { return current().nvic; }
inline hal::stm32f4::CanRegs& can1() noexcept { return current().can1; }
inline hal::stm32f4::CanRegs& can2() noexcept { return current().can2; }

}  // namespace fsmc::sim::board_host

namespace fsmc::hal::host_board_drivers {
using namespace fsmc::hal::stm32f4;  // NOLINT(google-build-using-namespace): the drivers' names, as drivers.hpp gives them
using fsmc::sim::board_host::can1;
using fsmc::sim::board_host::can2;
using fsmc::sim::board_host::gpioB;
using fsmc::sim::board_host::nvic;
using fsmc::sim::board_host::rcc;
}  // namespace fsmc::hal::host_board_drivers

namespace fsmc::hal {
namespace drivers = host_board_drivers;
}  // namespace fsmc::hal

namespace fsmc::board::target {
// Internal linkage: the compositions of both boards are linked into one program, each with its own.
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces)
#if FSMC_HOST_BOARD_STM32F205
inline constexpr const char* kName = "stm32f205 (host, bxCAN model)";
/// The STM32F205's clock plan: APB1 30 MHz, the bit timing the F205 images have.
inline constexpr hal::stm32f4::ClockPlan kClockPlan = hal::stm32f2::kStm32f205Plan;
#else
inline constexpr const char* kName = "stm32f405 (host, bxCAN model)";
/// The STM32F405's clock plan: APB1 42 MHz, the bit timing the F405 images have.
inline constexpr hal::stm32f4::ClockPlan kClockPlan = hal::stm32f4::kStm32f405Plan;
#endif
}  // namespace
}  // namespace fsmc::board::target

#define FSMC_BOARD_QEMU_MACHINE "none"

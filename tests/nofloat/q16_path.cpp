// The whole Q16 path of the loop — sensor sample in, controller, CAN frames out (command,
// telemetry, the quaternion conversion of the DroneCAN node; the CAN node's sensor frames carry int16 and become a float sample in the node, the
// HAL boundary of docs/q-format.md) — compiled for a
// Cortex-M0 (no FPU, soft-float ABI) with FSMC_FIXED_NO_RUNTIME_FLOAT, so that a float constant
// converted at run time is a compile error. check_no_float.sh then proves the object references
// no floating-point helper (__aeabi_f*, __aeabi_d*, libgcc's *sf3/*df3) and no libm function.
#include "fsmc/control/cascaded_pid.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/estimation/attitude_estimator.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/can/protocol.hpp"

namespace fsmc {
template class control::SlidingModeController<Q16, control::FuzzyBound<Q16>>;
template class control::SlidingModeController<Q16, control::ConstantBound<Q16>>;
template class loop::AttitudeLoop<control::FuzzySmc<Q16>>;
template class loop::AttitudeLoop<control::Smc<Q16>>;
// The cascaded PID (quaternion error, reduced attitude, rate PID) with integers only.
template class control::CascadedPid<Q16>;
template class loop::AttitudeLoop<control::CascadedPid<Q16>>;
template class control::Mixer<Q16>;
// DroneCAN's ahrs.Solution quaternion (floats read as bits) to the Q16 Euler angles.
template std::optional<math::EulerAngles<Q16>> math::eulerFromQuaternionFixed<Q16>(const math::Quaternion<float>&) noexcept;  // the mix itself (its factory runs in double, at start)
template hal::CanFrame can::encodeMomentCommand<Q16>(const math::Vec3<Q16>&, std::uint8_t) noexcept;
template hal::CanFrame can::encodeTelemS<Q16>(const math::Vec3<Q16>&, std::uint8_t) noexcept;
template hal::CanFrame can::encodeTelemEta<Q16>(const math::Vec3<Q16>&, std::uint8_t) noexcept;
template hal::CanFrame can::encodeTelemSdot<Q16>(const math::Vec3<Q16>&, std::uint8_t) noexcept;
template hal::CanFrame can::encodeFcTarget<Q16>(const math::Vec3<Q16>&, std::uint8_t) noexcept;
// The attitude estimator's updates (its constructor and configure() convert the configuration from
// double, the factory's side, and are not part of the path).
template void estimation::AttitudeEstimator<Q16>::updateImu(const std::array<float, 3>&, const std::array<float, 3>&) noexcept;
template void estimation::AttitudeEstimator<Q16>::updateImu(const math::Vec3<Q16>&, const math::Vec3<Q16>&) noexcept;
template void estimation::AttitudeEstimator<Q16>::updateMag(const std::array<float, 3>&) noexcept;
template void estimation::AttitudeEstimator<Q16>::updateMag(const math::Vec3<Q16>&) noexcept;
template void estimation::AttitudeEstimator<Q16>::reset() noexcept;
}  // namespace fsmc

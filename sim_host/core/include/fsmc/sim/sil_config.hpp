// Every parameter of a software-in-the-loop run: the flight controller's (node::FcConfig, owned
// by the firmware and compiled into the board with the same defaults), the simulated vehicle's,
// the scenario's and the fault injection's. The defaults are the paper's Section 4 scenario and
// the choices of docs/design-choices.md. Each parameter is one entry of the field table
// (config_fields.hpp), which gives it its config.json key, its JSON form, its range check and
// its line in docs/sil.md.
#pragma once

#include "fsmc/node/fc_config.hpp"
#include "fsmc/sim/fault_injection.hpp"
#include "fsmc/sim/motor_model.hpp"
#include "fsmc/sim/sensor_models.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace fsmc::sim {

using Triple = std::array<double, 3>;

/// The scalar of the control arithmetic (the board builds one image per choice).
enum class Numeric : std::uint8_t { Float, Q16 };

/// How the flight controller and the vehicle talk in fsmc-sil.
enum class Transport : std::uint8_t {
    Hal,  ///< the sensor sample through the host HAL, the moment commands as CAN frames
    Can,  ///< sensors, commands and telemetry all as CAN frames, between the FC and vehicle nodes
};

/// Which protocol the frames speak (transport can, and the two-process and PIL programs).
enum class Protocol : std::uint8_t {
    Fsmc,      ///< the project's own frames (docs/can-protocol.md, tools/fsmc.dbc)
    Dronecan,  ///< DroneCAN (UAVCAN v0): the FC as node fc.dronecan.nodeId, the vehicle as AHRS/ESC node
};

/// The simulated vehicle as DroneCAN nodes (protocol dronecan): an AHRS node and an ESC node
/// (AP_Periph-like), and an optional GlobalTimeSync master (docs/dronecan.md, "The simulated nodes").
struct VehicleDronecanConfig {
    std::uint8_t nodeId = 20;   ///< the AHRS node's ID, 1..127 (its preferred ID with dynamicIds)
    double ahrsHz = 0.0;        ///< ahrs.Solution rate [Hz]; 0: every period (1/dt)
    std::uint8_t escNodeId = 21;  ///< the ESC node's ID, 1..127 (its preferred ID with dynamicIds)
    /// esc.Status rate per ESC [Hz] with actuators motors; 0: none. AP_Periph's ESC_TELEM_RATE default
    /// is 50 Hz, which puts the motors configuration above the 60 % bus-load rule (61.8 %): 25 Hz.
    double escStatusHz = 25.0;
    /// The ESC node zeroes its outputs this long after the last esc.RawCommand [s]; AP_Periph's
    /// ESC_CMD_TIMO default, 200 ms; 0: never.
    double escCommandTimeout = 0.2;
    /// The ESC node's outputs stay off until it hears ardupilot.indication.SafetyState 255
    /// (AP_Periph starts with safety on); false: on from the start.
    bool escWaitSafety = true;
    /// The AHRS and ESC nodes start anonymous (node ID 0) and ask the FC's allocator for their IDs
    /// (nodeId, escNodeId preferred); the flight starts when the AHRS has its ID.
    bool dynamicIds = false;
    /// A GlobalTimeSync master's node ID (uavcan.protocol.GlobalTimeSync every 1 s); 0: none.
    std::uint8_t timeMasterNodeId = 0;
    /// The master's clock: the simulation's time plus this [us].
    std::int64_t timeMasterOffsetUs = 0;
    friend constexpr bool operator==(const VehicleDronecanConfig&, const VehicleDronecanConfig&) noexcept = default;
};

/// The simulated vehicle: the "real" airframe, which may differ from the controller's nominal model.
struct PlantConfig {
    Triple inertia{0.0144, 0.0254, 0.0312};  ///< Jx, Jy, Jz [kg m^2]
    double jxz = 0.0;                        ///< product of inertia [kg m^2]
    Triple initialAttitude{0.0, 0.0, 0.0};   ///< phi, theta, psi at t = 0 [rad]
    Triple initialRates{0.0, 0.0, 0.0};      ///< P, Q, R at t = 0 [rad/s]
};

/// One change of the flight controller's target during a run (config.json `setpoints`).
struct TimedTarget {
    double t = 0.0;       ///< when it takes effect [s] (the first tick at or after t)
    Triple target{};      ///< phi0, theta0, psi0 [rad]
    friend constexpr bool operator==(const TimedTarget&, const TimedTarget&) noexcept = default;
};

struct SilConfig {
    /// The flight controller: controller, telemetry rate, actuator limits, sensor timeout. A run
    /// flies from t = 0, so it starts armed.
    node::FcConfig fc = [] {
        node::FcConfig c;
        c.armAtStart = true;
        return c;
    }();
    Numeric numeric = Numeric::Float;
    int substeps = 1;          ///< RK4 steps per control period (1 is converged: docs/design-choices.md)
    double duration = 10.0;    ///< simulated time [s]
    PlantConfig plant{};
    std::optional<double> noiseDbw = 1.0;  ///< disturbance power [dBW]; nullopt = off
    std::uint64_t seed = 1;                ///< disturbance seed
    Transport transport = Transport::Hal;
    Protocol protocol = Protocol::Fsmc;
    VehicleDronecanConfig vehicleDronecan{};
    /// DroneCAN's redundant transport: the FC and the vehicle's nodes on 1 or 2 virtual buses
    /// (docs/dronecan.md, "Redundant interfaces"); protocol dronecan only.
    int dronecanInterfaces = 1;
    FaultConfig faults{};                  ///< fault injection (transport can only)
    MotorSettings motors{};                ///< the motors' lag and ESC timeout (actuators Motors; geometry: fc.mixer)
    ImuModelConfig imu{};                  ///< the vehicle's IMU model (sensors imu; docs/sensors.md)
    MagModelConfig mag{};                  ///< the vehicle's magnetometer model (sensors imu)
    /// The setpoint schedule: the target changes in flight, times strictly increasing, after the
    /// start target `fc.controller.target`. Transport hal sets it in the law directly; transport
    /// can sends it as a ground station would (SETPOINT, or fsmc.AttitudeTarget in DroneCAN).
    std::vector<TimedTarget> setpoints;

    [[nodiscard]] const control::ControllerConfig& controller() const noexcept { return fc.controller; }
    [[nodiscard]] control::ControllerConfig& controller() noexcept { return fc.controller; }
    /// The control period, which is also the plant's step and the noise's sample period [s].
    [[nodiscard]] double dt() const noexcept { return fc.controller.dt; }
};

/// The project's default configuration: the paper's Section 4 scenario (SilConfig{}).
[[nodiscard]] SilConfig defaultConfig();

/// Throws std::invalid_argument with one sentence naming the key when a parameter is outside its
/// documented range or the parameters contradict each other (config_fields.cpp).
void validate(const SilConfig& c);

/// Throws std::invalid_argument (one sentence naming `where`) when `c` has a setpoint schedule:
/// only fsmc-sil's in-process runs play it; over a real bus or the board a tool sends the
/// setpoints (fsmc-send --schedule), and a program that would ignore them refuses them instead.
/// The same for DroneCAN on two buses (dronecan.interfaces 2), which only the in-process run builds,
/// and for the anonymous start (dronecan.dynamic_ids), whose pre-flight only the in-process run has.
void requireNoSetpoints(const SilConfig& c, const std::string& where);

/// Number of control ticks of a run: round(duration / dt).
[[nodiscard]] std::int64_t tickCount(const SilConfig& c);

}  // namespace fsmc::sim

// One row of trajectory.csv: what a run records at each control tick.
#pragma once

#include <Eigen/Core>

#include <array>

namespace fsmc::sim {

/// One control tick, SI units. The state is the one at t, before the tick's command acts;
/// `applied` and `d` act over [t, t + dt). `ref`, `s`, `sdot`, `eta` and `cmd` are the flight
/// controller's side as the vehicle knows it (VehicleNode's FcView).
struct TrajectoryRow {
    double t = 0.0;
    Eigen::Vector3d euler, rates, ref, s, sdot, eta, cmd, applied, d;
    /// DroneCAN with actuators motors (hasEsc): what the ESC node last sent in esc.Status per ESC
    /// 0..3, as on the wire: rpm [1/min], voltage [V], current [A], temperature [K].
    std::array<std::array<double, 4>, 4> esc{};
    bool hasEsc = false;
    /// sensors imu (hasEstimate): the FC's estimate of the attitude (phi, theta, psi) [rad] and of
    /// the gyro's bias [rad/s], as the FC held it when it ticked in this step (trajectory.csv's
    /// phi_est ... br_est; empty where no estimate was seen: fsmc-plant, before the first sample).
    Eigen::Vector3d estEuler = Eigen::Vector3d::Zero(), estBias = Eigen::Vector3d::Zero();
    bool hasEstimate = false;
    /// sensors imu: the gyro's true bias in this step [rad/s] (the sensor model's), for summary.json.
    Eigen::Vector3d gyroBias = Eigen::Vector3d::Zero();
};

}  // namespace fsmc::sim

#include "fsmc/sim/plant.hpp"

#include <cmath>

namespace fsmc::sim {

Eigen::Matrix3d eulerRateMatrix(const Eigen::Vector3d& euler) {
    const double sphi = std::sin(euler(0));
    const double cphi = std::cos(euler(0));
    const double tth = std::tan(euler(1));
    const double cth = std::cos(euler(1));
    Eigen::Matrix3d m;
    m << 1.0, sphi * tth, cphi * tth,
         0.0, cphi, -sphi,
         0.0, sphi / cth, cphi / cth;
    return m;
}

Plant::Plant(const PlantParams& p)
    : params_(p),
      coupled_(p.jxz != 0.0),
      gamma_(p.inertia(0) * p.inertia(2) - p.jxz * p.jxz),
      cP_((p.inertia(1) - p.inertia(2)) / p.inertia(0)),
      cQ_((p.inertia(2) - p.inertia(0)) / p.inertia(1)),
      cR_((p.inertia(0) - p.inertia(1)) / p.inertia(2)) {}

Vector6d Plant::derivative(const Vector6d& x, const Eigen::Vector3d& u,
                           const Eigen::Vector3d& d) const noexcept {
    const double phi = x(0), theta = x(1);
    const double p = x(3), q = x(4), r = x(5);
    const double l = u(0), m = u(1), n = u(2);
    const double jx = params_.inertia(0), jy = params_.inertia(1), jz = params_.inertia(2);

    Vector6d xd;
    // Kinematics (11)-(13).
    // sin and cos of one argument compile to one sincos call; tan and sec derive from them.
    const double sphi = std::sin(phi), cphi = std::cos(phi);
    const double sth = std::sin(theta), cth = std::cos(theta);
    const double secTh = 1.0 / cth;
    const double a = q * sphi + r * cphi;
    xd(0) = p + sth * secTh * a;
    xd(1) = q * cphi - r * sphi;
    xd(2) = a * secTh;

    if (!coupled_) {
        // Decoupled dynamics (8)-(10).
        xd(3) = cP_ * q * r + l / jx + d(0);
        xd(4) = cQ_ * r * p + m / jy + d(1);
        xd(5) = cR_ * p * q + n / jz + d(2);
    } else {
        // Full dynamics with the xz-plane of symmetry (5)-(7).
        const double jxz = params_.jxz;
        const double k = jx - jy + jz;
        xd(3) = (jz * (l + (jy - jz) * q * r) + jxz * (n + k * p * q - jxz * q * r)) / gamma_ + d(0);
        xd(4) = (m + (jz - jx) * r * p + jxz * (r * r - p * p)) / jy + d(1);
        xd(5) = (jx * (n + (jx - jy) * p * q) + jxz * (l - k * r * q + jxz * p * q)) / gamma_ + d(2);
    }
    return xd;
}

void Plant::step(double dt, int substeps, const Eigen::Vector3d& u, const Eigen::Vector3d& d) noexcept {
    const double h = dt / static_cast<double>(substeps);
    const auto f = [this, &u, &d](const Vector6d& s) { return derivative(s, u, d); };
    for (int i = 0; i < substeps; ++i) x_ = rk4Step(f, x_, h);
}

Eigen::Matrix3d Plant::inertiaTensor() const noexcept {
    Eigen::Matrix3d j;
    j << params_.inertia(0), 0.0, -params_.jxz,
         0.0, params_.inertia(1), 0.0,
         -params_.jxz, 0.0, params_.inertia(2);
    return j;
}

}  // namespace fsmc::sim

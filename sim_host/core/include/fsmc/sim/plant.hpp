// Rigid-body attitude plant of the mini-UAV: Yeh (2012) eqs (5)-(13), restated in the design notes (equations.md).
#pragma once

#include <Eigen/Core>

namespace fsmc::sim {

/// Plant state x = (phi, theta, psi, P, Q, R): Euler angles [rad], then body rates [rad/s].
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// Mass properties of the airframe.
struct PlantParams {
    Eigen::Vector3d inertia{0.0144, 0.0254, 0.0312};  ///< Jx, Jy, Jz [kg m^2]
    double jxz = 0.0;                                  ///< product of inertia Jxz [kg m^2]
};

/// Kinematic matrix M(Theta) of eqs (11)-(13), Theta_dot = M * omega, for euler = (phi, theta, psi) [rad].
/// Singular at theta = +-pi/2.
Eigen::Matrix3d eulerRateMatrix(const Eigen::Vector3d& euler);

/// One classic fourth-order Runge-Kutta step of size h for x' = f(x).
/// X is a double or a fixed-size Eigen vector; f maps const X& to X. Evaluated exactly as
/// k1 = f(x), k2 = f(x + (h/2) k1), k3 = f(x + (h/2) k2), k4 = f(x + h k3),
/// x + (h/6) (k1 + 2 k2 + 2 k3 + k4).
template <class F, class X>
[[nodiscard]] X rk4Step(F&& f, const X& x, double h) {
    const double halfH = 0.5 * h;
    const X k1 = f(x);
    const X k2 = f(X(x + halfH * k1));
    const X k3 = f(X(x + halfH * k2));
    const X k4 = f(X(x + h * k3));
    return X(x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
}

/// The plant: rigid-body rotational dynamics (5)-(7) (or the decoupled (8)-(10) when Jxz = 0)
/// plus the Euler-angle kinematics (11)-(13). The state starts at zero.
class Plant {
public:
    /// Precomputes the inertia-derived constants. Does not validate (the caller does).
    explicit Plant(const PlantParams& p);

    /// x_dot for state x, moments u = (l, m, n) [N m] and disturbance d [rad/s^2], the latter
    /// added to (Pdot, Qdot, Rdot). Angle rates in [rad/s], body accelerations in [rad/s^2].
    Vector6d derivative(const Vector6d& x, const Eigen::Vector3d& u, const Eigen::Vector3d& d) const noexcept;

    /// Advances the state by dt [s] with `substeps` RK4 steps of dt/substeps, u and d held constant.
    void step(double dt, int substeps, const Eigen::Vector3d& u, const Eigen::Vector3d& d) noexcept;

    const Vector6d& state() const noexcept { return x_; }
    void setState(const Vector6d& x) noexcept { x_ = x; }
    const PlantParams& params() const noexcept { return params_; }

    /// Inertia tensor J = [[Jx,0,-Jxz],[0,Jy,0],[-Jxz,0,Jz]] [kg m^2]; angular momentum H = J omega.
    Eigen::Matrix3d inertiaTensor() const noexcept;

private:
    PlantParams params_;
    bool coupled_;      ///< Jxz != 0: use (5)-(7)
    double gamma_;      ///< Gamma = Jx Jz - Jxz^2 [kg^2 m^4]
    double cP_, cQ_, cR_;  ///< (Jy-Jz)/Jx, (Jz-Jx)/Jy, (Jx-Jy)/Jz of (8)-(10) [-]
    Vector6d x_ = Vector6d::Zero();
};

}  // namespace fsmc::sim

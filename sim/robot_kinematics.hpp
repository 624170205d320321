// Kinematics of the mecanum-wheeled omnidirectional robot (Sensors 2017, 17, 2518, §5.2.1,
// Eq. 2-7; wheel layout of the paper's Fig. 8). Floating point (the plant and its controller are
// simulation, not firmware).
//
// Frames: the body frame Sigma_0 (X_m forward, Y_m left, Z_m up) and the global frame
// (X_G, Y_G, Z_G). V_0 = [xdot_m, ydot_m, psidot_m] is the body velocity in Sigma_0 (m/s, m/s,
// rad/s); V_w = [V_1w .. V_4w] are the wheels' rim speeds, V_iw = R_w omega_i (m/s), omega_i the
// wheel's angular speed (rad/s). L and l are the half wheelbase and the half track (m).
//
//   V_w = J0 V_0                                   (Eq. 2)
//   J0 = [ 1 -1 -(l+L) ]
//        [ 1  1  (l+L) ]
//        [ 1  1 -(l+L) ]
//        [ 1 -1  (l+L) ]
//   V_0 = J0+ V_w,  J0+ = (J0^T J0)^-1 J0^T        (Eq. 3)
// J0's columns are orthogonal (J0^T J0 = diag(4, 4, 4 (l+L)^2)), so
//   J0+ = 1/4 [ 1 1 1 1 ; -1 1 1 -1 ; (-1 1 -1 1) / (l+L) ]
// which, with V_iw = R_w omega_i, is Eq. 4-6. Eq. 7 rotates V_0 into the global frame by the
// heading psi.
#ifndef HC_SIM_ROBOT_KINEMATICS_HPP
#define HC_SIM_ROBOT_KINEMATICS_HPP

#include <Eigen/Dense>

namespace hc::sim::robot {

typedef Eigen::Vector3d Vec3;  // [x, y, psi] quantities
typedef Eigen::Vector4d Vec4;  // one value per wheel, wheels 1..4 at indices 0..3

struct Geometry {
  double wheel_radius_m = 0.05;  // R_w
  double half_length_m = 0.15;   // L: half the distance between the front and rear axles
  double half_width_m = 0.15;    // l: half the distance between the left and right wheels
  double lever_m() const { return half_length_m + half_width_m; }  // l + L
};

// Eq. 2's J0 (4 x 3): rim speeds from the body velocity.
Eigen::Matrix<double, 4, 3> j0(const Geometry& g);
// Eq. 3's J0+ in closed form (3 x 4): body velocity from the rim speeds.
Eigen::Matrix<double, 3, 4> j0_pinv(const Geometry& g);

// Wheel angular speeds (rad/s) for a body velocity: omega = J0 V_0 / R_w (Eq. 2).
Vec4 wheel_speeds(const Geometry& g, const Vec3& v_body);
// Body velocity from the wheel angular speeds (Eq. 4-6).
Vec3 body_velocity(const Geometry& g, const Vec4& omega);
// Global-frame velocity [xdot, ydot, psidot] from the body velocity at heading psi (Eq. 7).
Vec3 world_velocity(double psi, const Vec3& v_body);
// The inverse rotation: body velocity from a global-frame velocity (Eq. 10's u from r).
Vec3 body_from_world(double psi, const Vec3& v_world);

// An angle wrapped to (-pi, pi].
double wrap_angle(double a);

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_KINEMATICS_HPP

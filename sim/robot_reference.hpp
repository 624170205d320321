// The desired trajectory of the robot experiments (Sensors 2017, §5.2.5-5.2.7): the circle of
// 1 m diameter, counter-clockwise from the +x side of its centre, with a constant or sinusoidal
// heading. xi_d(t) = [x_d, y_d, psi_d] and its derivative (the controller's feed-forward, Eq. 16).
//
// The robot starts at rest, so the reference does too: it holds its first point until start_s,
// then runs on a warped time tau(t) whose rate rises linearly from 0 to 1 over ramp_s
// (tau = dt^2 / (2 ramp_s) for dt = t - start_s < ramp_s, then dt - ramp_s / 2): the reference
// accelerates smoothly instead of asking a standing robot for 0.2 m/s at once.
//   x_d = cx + R cos(2 pi tau / T),  y_d = cy + R sin(2 pi tau / T)
//   psi_d = psi_0 + A sin(2 pi tau / T_psi)
#ifndef HC_SIM_ROBOT_REFERENCE_HPP
#define HC_SIM_ROBOT_REFERENCE_HPP

#include "sim/robot_kinematics.hpp"

namespace hc::sim::robot {

struct ReferenceParams {
  double center_x_m = 0, center_y_m = 0;
  double radius_m = 0.5;        // the paper's 1 m circle
  double period_s = 16;         // one turn (0.196 m/s on the 1 m circle)
  double heading_deg = 0;       // psi_0
  double heading_amp_deg = 0;   // A (Fig. 12: a sinusoid; Fig. 13, 16: 0)
  double heading_period_s = 8;  // T_psi
  double start_s = 0.5;         // the reference holds its first point until then
  double ramp_s = 2;            // the warped time's rate rises from 0 to 1 over this
};

// Throws std::invalid_argument naming a bad parameter (negative radius, zero period, ...).
void check_reference_params(const ReferenceParams& p);

struct ReferencePoint {
  Vec3 pos;  // xi_d: x, y (m), psi (rad)
  Vec3 vel;  // d xi_d / dt
};

ReferencePoint reference_at(const ReferenceParams& p, double t_s);

}  // namespace hc::sim::robot

#endif  // HC_SIM_ROBOT_REFERENCE_HPP

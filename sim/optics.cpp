#include "sim/optics.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace hc::sim {

std::array<Eigen::Vector3d, 3> photodiode_axes() {
  const double tilt = std::acos(std::sqrt(2.0 / 3.0));
  const double az[3] = {210.0, 330.0, 90.0};  // Ph_l, Ph_r, Ph_m
  std::array<Eigen::Vector3d, 3> a;
  for (int i = 0; i < 3; ++i) {
    const double t = az[i] * M_PI / 180.0;
    a[static_cast<size_t>(i)] =
        Eigen::Vector3d(std::sin(tilt) * std::cos(t), std::sin(tilt) * std::sin(t), std::cos(tilt));
  }
  return a;
}

Eigen::Matrix3d sensor_to_world(const Pose& pose) {
  // Base frame: z along boresight_world, x horizontal (perpendicular to world z), y = z cross x.
  const Eigen::Vector3d z = pose.boresight_world.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z);
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d base;
  base.col(0) = x;
  base.col(1) = y;
  base.col(2) = z;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(pose.yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pose.pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pose.roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return base * r;
}

double lambertian_order(double half_angle_deg) {
  return -std::log(2.0) / std::log(std::cos(half_angle_deg * M_PI / 180.0));
}

std::array<double, 3> photocurrents(const Pose& pose, const LedEmitter& led,
                                    const PhotodiodeParams& pd) {
  const Eigen::Vector3d d = led.position - pose.position;  // sensor -> LED
  const double r = d.norm();
  const Eigen::Vector3d u = d / r;
  const double cos_emit = std::max(0.0, (-u).dot(led.axis.normalized()));
  const double m = lambertian_order(led.half_angle_deg);
  const double irradiance = led.intensity_w_sr * std::pow(cos_emit, m) / (r * r);  // W/m^2
  const Eigen::Matrix3d rot = sensor_to_world(pose);
  const auto axes = photodiode_axes();
  std::array<double, 3> i{};
  for (size_t k = 0; k < 3; ++k) {
    const double c = std::max(0.0, (rot * axes[k]).dot(u));  // cosine angular sensitivity
    i[k] = irradiance * pd.area_m2 * pd.responsivity_a_w * c;
  }
  return i;
}

double irradiance(const Eigen::Vector3d& at, const LedEmitter& led) {
  const Eigen::Vector3d d = at - led.position;  // LED -> point
  const double r = d.norm();
  const double cos_emit = std::max(0.0, (d / r).dot(led.axis.normalized()));
  return led.intensity_w_sr * std::pow(cos_emit, lambertian_order(led.half_angle_deg)) / (r * r);
}

std::array<double, 3> incidence_cosines(const Pose& pose, const Eigen::Vector3d& led_position) {
  const Eigen::Vector3d u = (led_position - pose.position).normalized();  // sensor -> LED
  const Eigen::Matrix3d rot = sensor_to_world(pose);
  const auto axes = photodiode_axes();
  std::array<double, 3> c{};
  for (size_t k = 0; k < 3; ++k) c[k] = (rot * axes[k]).dot(u);
  return c;
}

}  // namespace hc::sim

// A C++ user of the generated controller: the law at the paper's initial state and t = 0.3 s,
// with the default parameters and with K_p = 4; one line "u <5 values>" each, then the status
// of a negative gain.
#include <array>
#include <cstdio>

#include "rtr_unicycle_api.h"

int main() {
  const double pi = 3.14159265358979323846;
  std::array<double, RTR_UNICYCLE_NQ> q{0, 0, 0, 0, 0, pi / 2, 0.2, -pi / 2};
  std::array<double, RTR_UNICYCLE_NZ> z{}, u{};
  std::array<double, RTR_UNICYCLE_NY> yd{}, yd_dot{}, yd_ddot{};
  std::array<double, RTR_UNICYCLE_NP> p{};
  const double t = 0.3;
  rtr_unicycle_default_parameters(p.data());
  if (rtr_unicycle_desired_batch(1, &t, yd.data(), yd_dot.data(), yd_ddot.data()) != RTR_UNICYCLE_OK) return 1;
  for (int round = 0; round < 2; ++round) {
    int status = rtr_unicycle_control(q.data(), z.data(), yd.data(), yd_dot.data(), yd_ddot.data(), p.data(),
                                      u.data(), nullptr);
    if (status != RTR_UNICYCLE_OK) return 2;
    std::printf("u");
    for (double v : u) std::printf(" %.17g", v);
    std::printf("\n");
    for (int i = 0; i < RTR_UNICYCLE_NY; ++i) p[RTR_UNICYCLE_P_KP + i] = 4.0;
  }
  p[RTR_UNICYCLE_P_KP] = -100.0;
  int bad = -1;
  const int status = rtr_unicycle_control(q.data(), z.data(), yd.data(), yd_dot.data(), yd_ddot.data(),
                                          p.data(), u.data(), nullptr);
  const int checked = rtr_unicycle_check_parameters(p.data(), &bad);
  std::printf("negative_gain %d %d %s\n", status, checked, bad >= 0 ? rtr_unicycle_parameter_name(bad) : "?");
  return 0;
}

// Small scenes shared by the planning tests: a spring-linked ball (no gravity, no obstacle) with
// a spherical tumour zone and tracked points; given an initial velocity every particle moves by
// exactly v t (springs at rest length exert no force), a rigid translation with a closed form.
#pragma once

#include <string>

namespace planning_test {

/// The ball: radius 20 mm at the origin, particles R = 4 mm, tumour zone radius 8 mm at
/// (0, 0, 0), tracked points p1 (+4 mm x) and p2 (-4 mm x). `top` is prepended (respiration,
/// obstacles), `targets` appended (the `targets:` block).
inline std::string ballScene(const std::string& targets, const std::string& velocity = "[0, 0, 0]",
                             const std::string& top = "") {
  return top + R"(
integrator: {method: semi_implicit_euler, dt: 1.0e-3}
organs:
  - name: ball
    shape: "sphere:r=0.02"
    layers:
      - {name: skin, radius: 0.004, density: 1060}
    links: {mode: springs, springs: {ks: 5.0}}
    velocity: )" +
         velocity + R"(
    zones:
      - {name: tumour, shape: "sphere:r=0.008"}
      - {name: rim, layer: skin}
    tracked_points:
      - {name: p1, position: [0.004, 0, 0]}
      - {name: p2, position: [-0.004, 0, 0]}
)" + targets;
}

inline const char* kTumourTarget = R"(
targets:
  - {name: GTV, organ: ball, zone: tumour}
  - {name: marks, organ: ball, tracked_points: [p1, p2]}
)";

}  // namespace planning_test

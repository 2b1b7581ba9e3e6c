// Random corridor scenes for parameter sweeps (`envrecon scene generate`).
#pragma once

#include <cstdint>

#include "sim/scene.h"

namespace envrecon::sim {

struct CorridorSpec {
  double length_m = 12.0;
  double width_m = 2.2;
  double height_m = 2.7;
  int doors = 3;             // door recesses, spread over both walls
  int pillars = 0;           // boxes standing out of the walls
  int clutter = 0;           // free-form objects along the walls: cylinders, spheres, capsules and
                             // the meshes of sim/furniture.h (chairs, plant pots, rounded boxes)
  int round = 0;             // round objects near the walls: standing vertical cylinders and
                             // spheres, 0.1-0.3 m in radius, 1-10 cm off the wall
  double door_width_m = 0.9;
  double door_height_m = 2.1;
  double recess_depth_m = 0.2;
  double station_spacing_m = 4.0;  // two stations on the axis, this far apart
  void Check() const;              // throws OptionError
};

// Same spec and seed give the same scene.
Scene GenerateCorridor(const CorridorSpec& spec, uint64_t seed);

}  // namespace envrecon::sim

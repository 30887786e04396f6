#include <iostream>

#include "commands.hpp"

namespace particle_organ_model {
namespace tool {

int runBench(const Args& args) {
  (void)args;
  std::cerr << "organ_tool bench: not built yet\n";
  return 2;
}

}  // namespace tool
}  // namespace particle_organ_model

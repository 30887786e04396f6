// organ_tool: the command line of the particle organ model (ROS-free).
#include <cstring>
#include <exception>
#include <iostream>
#include <string>

#include "commands.hpp"
#include "particle_organ_model/core/common/errors.hpp"

namespace {

struct CommandEntry {
  const char* name;
  const char* summary;
  int (*run)(const particle_organ_model::tool::Args&);
};

// One line per subcommand.
const CommandEntry kCommands[] = {
    {"bench", "benchmarks: 'bench lj --box B --steps S --threads T' (LAMMPS in.lj system)",
     &particle_organ_model::tool::runBench},
    {"reconstruct", "fill a closed boundary (mesh, RTSTRUCT, implicit) with layered particles",
     &particle_organ_model::tool::runReconstruct},
    {"inspect", "validate a mesh file: 'inspect FILE [--units mm|cm|m] [--json]'",
     &particle_organ_model::tool::runInspect},
    {"simulate", "run a scene: 'simulate SCENE.yaml [--duration S] [--threads T] [--out F.csv]'",
     &particle_organ_model::tool::runSimulate},
    {"phantom", "the default thorax phantom: 'phantom --out DIR' writes its files, '--print'",
     &particle_organ_model::tool::runPhantom},
    {"export", "4D export: 'export SCENE.yaml --out DIR' (per phase RTSTRUCT + DVF .mha)",
     &particle_organ_model::tool::runExport},
    {"envelope",
     "a target's motion envelope: 'envelope SCENE --target NAME [--cycles N] [--out F]'",
     &particle_organ_model::tool::runEnvelope},
    {"calibrate", "fit scene parameters to observed landmarks: 'calibrate SCENE --observations F'",
     &particle_organ_model::tool::runCalibrate},
    {"predict", "score target prediction: 'predict SCENE.yaml --trace F [--horizon 0.2]'",
     &particle_organ_model::tool::runPredict},
};

void printHelp(std::ostream& os) {
  os << "usage: organ_tool <command> [options]   (organ_tool <command> --help for details)\n\n"
        "Particle-based organ model for radiotherapy: reconstruction of organ volumes from closed\n"
        "boundaries and their animation under respiration. SI units (metres) throughout.\n\n"
        "commands:\n";
  for (const auto& c : kCommands) {
    os << "  " << c.name << std::string(13 - std::strlen(c.name), ' ') << c.summary << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    printHelp(std::cerr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    printHelp(std::cout);
    return 0;
  }
  particle_organ_model::tool::Args args(argv + 2, argv + argc);
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(args);
    } catch (const particle_organ_model::core::Error& e) {
      std::cerr << "organ_tool " << name << ": "
                << particle_organ_model::core::errorCodeName(e.code()) << ": " << e.what() << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "organ_tool " << name << ": error: " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "organ_tool: unknown command '" << name << "'\n";
  printHelp(std::cerr);
  return 2;
}

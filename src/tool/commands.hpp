// Subcommands of organ_tool. Each lives in its own src/tool/cmd_<name>.cpp and is listed in the
// table in organ_tool_main.cpp. A command gets the arguments after its name and returns the exit
// status (0 ok, 1 the input cannot be used, 2 bad usage); errors go to stderr.
#pragma once

#include <string>
#include <vector>

namespace particle_organ_model {
namespace tool {

using Args = std::vector<std::string>;

int runBench(const Args& args);        // organ_tool bench lj|...
int runReconstruct(const Args& args);  // organ_tool reconstruct INPUT [...]
int runInspect(const Args& args);      // organ_tool inspect FILE [--units U] [--json]
int runSimulate(const Args& args);     // organ_tool simulate SCENE.yaml ...
int runPhantom(const Args& args);      // organ_tool phantom --out DIR | --print
int runExport(const Args& args);       // organ_tool export SCENE.yaml --out DIR ...
int runEnvelope(const Args& args);     // organ_tool envelope SCENE.yaml --target NAME ...
int runCalibrate(const Args& args);    // organ_tool calibrate SCENE.yaml --observations F ...
int runPredict(const Args& args);      // organ_tool predict SCENE.yaml --trace F [...]
}  // namespace tool
}  // namespace particle_organ_model

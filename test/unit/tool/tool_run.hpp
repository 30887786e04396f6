// Running organ_tool (POM_TOOL_PATH) as a process from a test: its exit status, standard output
// and standard error (header only; shared by the tool tests).
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "mesh_test_util.hpp"

namespace pom_test {

struct ToolRun {
  int status;  ///< exit status, -1 when the tool did not exit normally
  std::string out, err;
};

/// Runs `organ_tool ARGS` through the shell; stderr goes through a file in `dir`.
inline ToolRun runTool(const std::string& args, const TempDir& dir) {
  const std::string err_file = dir.file("stderr.txt");
  const std::string cmd = std::string(POM_TOOL_PATH) + " " + args + " 2>" + err_file;
  ToolRun r;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream f(err_file);
  r.err.assign(std::istreambuf_iterator<char>(f), {});
  return r;
}

}  // namespace pom_test

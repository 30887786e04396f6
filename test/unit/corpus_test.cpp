// The corpus of bad inputs (test/corpus/manifest.tsv): every entry goes through its core entry
// point or through organ_tool, and its outcome must be exactly the expected one: the error code
// and a message that names the defect (a substring of it), never a crash, an untyped exception or
// a silent acceptance.
//
// Entry points whose unit is not in this build yet (a header missing, an organ_tool subcommand
// unknown) are reported as skipped with the reason; so are entries marked `pending:OWNER` whose
// outcome is not yet the expected one (the skip message says what happened instead).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "corpus_inputs.hpp"
#include "particle_organ_model/core/common/errors.hpp"
#include "particle_organ_model/core/config/scene.hpp"
#include "particle_organ_model/core/recon/layers.hpp"
#include "particle_organ_model/core/recon/model_io.hpp"
#include "particle_organ_model/core/recon/plausibility.hpp"
#include "particle_organ_model/core/recon/reconstruction.hpp"
#include "particle_organ_model/core/shapes/implicit_spec.hpp"

#if __has_include("particle_organ_model/core/mesh/mesh_boundary.hpp")
#include "particle_organ_model/core/mesh/mesh_boundary.hpp"
#define POM_CORPUS_HAVE_MESH 1
#endif

namespace core = particle_organ_model::core;
namespace fs = std::filesystem;

extern char** environ;

namespace {

// The manifest reader and the generated inputs (shared with test/ros/node_corpus_test.cpp).
using namespace pom_corpus;  // NOLINT(build/namespaces)

/// Directory of the generated inputs (created once per process, removed at exit).
class GeneratedInputs : public ::testing::Environment {
 public:
  static std::string dir() { return dir_; }
  void SetUp() override {
    char tmpl[] = "/tmp/pom_corpus_XXXXXX";
    const char* d = mkdtemp(tmpl);
    ASSERT_NE(d, nullptr);
    dir_ = d;
    writeGeneratedInputs(dir_);
    if (std::getenv("POM_CORPUS_KEEP")) std::cout << "corpus: generated inputs in " << dir_ << "\n";
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty() && !std::getenv("POM_CORPUS_KEEP")) fs::remove_all(dir_, ec);
  }

 private:
  static std::string dir_;
};
std::string GeneratedInputs::dir_;

const auto* const kEnvironment = ::testing::AddGlobalTestEnvironment(new GeneratedInputs);

/// The file path (or literal text) an entry's input stands for.
std::string inputPath(const Entry& e) {
  if (e.input.rfind("gen:", 0) == 0) return GeneratedInputs::dir() + "/" + e.input.substr(4);
  if (!e.input.empty() && e.input[0] == '/') return e.input;  // a device (/dev/zero)
  return kCorpusDir + "/" + e.input;
}

std::string inputText(const Entry& e) {
  if (e.input == "<empty>") return "";
  if (e.input.rfind("gen:", 0) == 0) return readFile(inputPath(e));
  return e.input;
}

// ---------------------------------------------------------------------------------------------
// Running an entry

struct Outcome {
  std::string code;     ///< error code name, "OK", or what went wrong ("CRASH", "STD_EXCEPTION")
  std::string message;  ///< error message, or warnings / tool output for OK
  std::string skip;     ///< non-empty: the entry point is not in this build
};

template <class F>
Outcome catching(F&& f) {
  Outcome o;
  try {
    o.message = f();
    o.code = "OK";
  } catch (const core::Error& e) {
    o.code = core::errorCodeName(e.code());
    o.message = e.what();
  } catch (const std::exception& e) {
    o.code = "STD_EXCEPTION";
    o.message = std::string("untyped exception: ") + e.what();
  } catch (...) {
    o.code = "UNKNOWN_EXCEPTION";
  }
  return o;
}

#ifdef POM_CORPUS_HAVE_MESH
core::MeshLoadOptions meshOptions(const Entry& e) {
  core::MeshLoadOptions o;
  for (const auto& [k, v] : keyValues(e.args)) {
    if (k == "units") {
      o.read.units = core::parseLengthUnit(v);
    } else if (k == "max_triangles") {
      o.read.max_triangles = std::stoull(v);
    } else if (k == "max_bytes") {
      o.read.max_file_bytes = std::stoull(v);
    } else {
      throw std::runtime_error("corpus: unknown mesh option '" + k + "'");
    }
  }
  return o;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}
#endif

Outcome runCore(const Entry& e) {
  const std::string& x = e.entry;
  if (x == "scene")
    return catching([&] {
      core::loadScene(inputPath(e));
      return std::string();
    });
  if (x == "layers")
    return catching([&] {
      core::loadLayersYaml(inputPath(e));
      return std::string();
    });
  if (x == "shape") return catching([&] { return core::parseShape(inputText(e))->describe(); });
  if (x == "model")
    return catching([&] {
      const auto m = core::loadModel(inputPath(e));
      return std::to_string(m.particles.size()) + " particles";
    });
  if (x == "plausible")
    return catching([&] {
      core::requirePlausibleOrganSize(*core::parseShape(inputText(e)), e.id);
      return std::string();
    });
  if (x == "recon")
    return catching([&] {
      core::ReconstructionOptions o;
      for (const auto& [k, v] : keyValues(e.args)) {
        if (k == "precision") {
          o.precision = std::stod(v);
        } else if (k == "max_particles") {
          o.max_particles = std::stoull(v);
        } else {
          throw std::runtime_error("corpus: unknown recon option '" + k + "'");
        }
      }
      const auto r = core::reconstruct(core::parseShape(inputText(e)), o);
      return std::to_string(r.particles.size()) + " particles";
    });
  if (x == "rtstruct") {
#ifdef POM_CORPUS_HAVE_RTSTRUCT
    return catching([&] {
      const auto kv = keyValues(e.args);
      const auto roi = core::readRtStructRoi(inputPath(e), kv.count("roi") ? kv.at("roi") : "");
      const core::ContourStack stack = core::contourStackFromRoi(roi);
      return std::to_string(stack.totalPolygons()) + " contours";
    });
#else
    Outcome o;
    o.skip = "the RTSTRUCT reader (core/shapes/rtstruct.hpp) is not in this build yet";
    return o;
#endif
  }
  if (x == "mesh" || x == "mesh_plausible") {
#ifdef POM_CORPUS_HAVE_MESH
    return catching([&] {
      const auto b = core::MeshBoundary::load(inputPath(e), meshOptions(e));
      if (x == "mesh_plausible") core::requirePlausibleOrganSize(*b, e.input);
      return joined(b->report().warnings);
    });
#else
    Outcome o;
    o.skip = "the mesh loader (core/mesh/mesh_boundary.hpp) is not in this build yet";
    return o;
#endif
  }
  Outcome o;
  o.code = "BAD_MANIFEST";
  o.message = "unknown entry point '" + x + "' (manifest line " + std::to_string(e.line) + ")";
  return o;
}

struct ProcessResult {
  int exit_code = -1;  ///< -1 when killed by a signal or timed out
  int signal = 0;
  bool timed_out = false;
  std::string out, err;
};

/// Runs a program with arguments (no shell), with a watchdog.
ProcessResult runProcess(const std::vector<std::string>& argv, double timeout_s = 300.0) {
  ProcessResult r;
  const std::string out_path = GeneratedInputs::dir() + "/stdout.txt";
  const std::string err_path = GeneratedInputs::dir() + "/stderr.txt";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    r.err = std::string("posix_spawn failed: ") + std::strerror(rc);
    return r;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (true) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // watchdog poll, not a wait
  }
  if (!r.timed_out) {
    if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  }
  r.out = readFile(out_path);
  r.err = readFile(err_path);
  return r;
}

/// Whether organ_tool has a subcommand (it answers "unknown command" with status 2 otherwise).
bool toolHas(const std::string& command) {
  static std::map<std::string, bool> cache;
  const auto it = cache.find(command);
  if (it != cache.end()) return it->second;
  const ProcessResult r = runProcess({POM_TOOL_PATH, command, "--help"}, 60.0);
  const bool has = r.err.find("unknown command '" + command + "'") == std::string::npos;
  cache[command] = has;
  return has;
}

Outcome runTool(const Entry& e) {
  Outcome o;
  if (!toolHas(e.entry)) {
    o.skip = "organ_tool has no '" + e.entry + "' command in this build yet";
    return o;
  }
  std::vector<std::string> argv = {POM_TOOL_PATH, e.entry};
  for (std::string a : splitSpaces(e.args)) {
    if (a == "{}") a = inputPath(e);
    argv.push_back(a);
  }
  const ProcessResult r = runProcess(argv);
  const std::string all = r.out + r.err;
  if (r.timed_out) {
    o.code = "TIMEOUT";
  } else if (r.signal != 0) {
    o.code = "CRASH";
    o.message = "killed by signal " + std::to_string(r.signal) + "\n" + r.err;
  } else if (all.find("Sanitizer") != std::string::npos ||
             all.find("runtime error:") != std::string::npos) {
    o.code = "SANITIZER";
    o.message = r.err;
  } else if (r.exit_code == 0) {
    o.code = "OK";
    o.message = all;
  } else if (r.exit_code == 1) {
    // "organ_tool CMD: CODE_NAME: message" (organ_tool_main.cpp); mesh defects may be printed
    // as the whole report, so the code is looked for anywhere in stderr.
    const std::string prefix = "organ_tool " + e.entry + ": ";
    o.code = "UNTYPED_ERROR";
    o.message = r.err;
    for (int c = 0; c <= 255; ++c) {
      const std::string name = core::errorCodeName(static_cast<core::ErrorCode>(c));
      if (name == "INTERNAL" && c != 255) continue;
      if (r.err.find(prefix + name + ": ") != std::string::npos) {
        o.code = name;
        break;
      }
    }
  } else {
    o.code = "EXIT_" + std::to_string(r.exit_code);
    o.message = all;
  }
  return o;
}

bool isToolEntry(const Entry& e) {
  return e.entry == "inspect" || e.entry == "reconstruct" || e.entry == "simulate";
}

// ---------------------------------------------------------------------------------------------
// The tests

class Corpus : public ::testing::TestWithParam<Entry> {};

TEST_P(Corpus, ExactOutcome) {
  const Entry& e = GetParam();
  ASSERT_NE(e.entry, "<malformed manifest line>")
      << "manifest line " << e.line << " does not have 7 TAB-separated columns";
  const Outcome o = isToolEntry(e) ? runTool(e) : runCore(e);
  if (!o.skip.empty()) GTEST_SKIP() << o.skip;
  RecordProperty("outcome", o.code + ": " + o.message);
  if (std::getenv("POM_CORPUS_VERBOSE"))
    std::cout << "  -> " << o.code << ": " << o.message << "\n";
  const bool code_ok = o.code == e.expect;
  const bool message_ok = e.message == "-" || o.message.find(e.message) != std::string::npos;
  if (e.status.rfind("pending", 0) == 0 && !(code_ok && message_ok)) {
    GTEST_SKIP() << e.status << "\n  now: " << o.code << ": " << o.message;
  }
  EXPECT_EQ(o.code, e.expect) << e.id << " (" << e.entry << " " << e.input << "): " << o.message;
  EXPECT_TRUE(message_ok) << e.id << ": the message does not contain '" << e.message << "':\n  "
                          << o.message;
}

std::string entryName(const ::testing::TestParamInfo<Entry>& info) {
  std::string s = info.param.id;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(Manifest, Corpus, ::testing::ValuesIn(manifest()), entryName);

TEST(CorpusManifest, IdsUniqueAndInputsExist) {
  std::set<std::string> ids;
  ASSERT_GT(manifest().size(), 50u);
  const std::set<std::string> codes = {
      "OK",          "INVALID_ARGUMENT", "FILE_NOT_FOUND", "ACCESS_DENIED",
      "PARSE_ERROR", "MESH_DEFECT",      "LIMIT_EXCEEDED", "NUMERICAL_ERROR",
      "BUSY",        "CONFIG_ERROR",     "NOT_FOUND"};
  for (const Entry& e : manifest()) {
    EXPECT_TRUE(ids.insert(e.id).second) << "duplicate id " << e.id;
    EXPECT_TRUE(codes.count(e.expect)) << e.id << ": unknown expected code " << e.expect;
    EXPECT_TRUE(e.status == "ok" || e.status.rfind("pending:", 0) == 0) << e.id;
    if (e.input.rfind("gen:", 0) == 0) {
      const std::string name = e.input.substr(4);
      bool known = generators().count(name) > 0;
#ifdef POM_CORPUS_HAVE_RTSTRUCT
      known = known || fileGenerators().count(name) > 0;
#endif
      EXPECT_TRUE(known || name.rfind("rtstruct_", 0) == 0) << e.id << ": no generator";
    } else if (e.entry != "shape" && e.entry != "recon" && e.entry != "plausible" &&
               e.input != "-" && e.input.rfind("nonexistent/", 0) != 0 && e.input[0] != '/') {
      EXPECT_TRUE(fs::exists(kCorpusDir + "/" + e.input)) << e.id << ": " << e.input;
    }
  }
}

TEST(CorpusManifest, EveryCorpusFileIsUsed) {
  std::set<std::string> used;
  for (const Entry& e : manifest()) {
    used.insert(e.input);
    for (const std::string& a : splitSpaces(e.args)) used.insert(a);
  }
  for (const auto& f : fs::recursive_directory_iterator(kCorpusDir)) {
    if (!f.is_regular_file()) continue;
    const std::string rel = fs::relative(f.path(), kCorpusDir).string();
    if (rel == "manifest.tsv" || rel == "README.md" || rel == "scene/valid_base.yaml") continue;
    EXPECT_TRUE(used.count(rel)) << rel << " is in test/corpus but not in the manifest";
  }
}

// The valid base that the scene variants start from really loads, so each variant fails for its
// own defect.
TEST(CorpusManifest, ValidBaseSceneLoads) {
  EXPECT_NO_THROW(core::loadScene(kCorpusDir + "/scene/valid_base.yaml"));
}

// ---------------------------------------------------------------------------------------------
// plausibility.hpp (owned here): closed-form checks of the bounds and the hints.

TEST(Plausibility, BoundsAndHints) {
  core::Aabb liver;
  liver.extend(core::Vec3(0, 0, 0));
  liver.extend(core::Vec3(0.15, 0.10, 0.08));  // diagonal 0.197 m
  EXPECT_EQ(core::implausibleOrganSize(liver, 1.2e-3, "liver"), "");
  core::Aabb big;
  big.extend(liver.min * 1000.0);
  big.extend(liver.max * 1000.0);
  const std::string why = core::implausibleOrganSize(big, -1.0, "liver");
  EXPECT_NE(why.find("bounding-box diagonal 197 m is above the maximum 1 m"), std::string::npos)
      << why;
  EXPECT_NE(why.find("a file in mm read as m?"), std::string::npos) << why;
  core::Aabb small;
  small.extend(liver.min / 1000.0);
  small.extend(liver.max / 1000.0);
  EXPECT_NE(core::implausibleOrganSize(small, -1.0, "liver").find("a file in m read as mm?"),
            std::string::npos);
  // 10 times too big: the cm/mm mix-up.
  core::Aabb ten;
  ten.extend(liver.min * 10.0);
  ten.extend(liver.max * 10.0);
  EXPECT_NE(core::implausibleOrganSize(ten, -1.0, "liver").find("a file in mm read as cm?"),
            std::string::npos);
  // Volume bounds, NaN and an empty box.
  EXPECT_NE(core::implausibleOrganSize(liver, 5.0, "liver").find("volume 5 m^3 is above"),
            std::string::npos);
  EXPECT_NE(core::implausibleOrganSize(liver, std::nan(""), "liver").find("not finite"),
            std::string::npos);
  EXPECT_NE(core::implausibleOrganSize(core::Aabb(), 1e-3, "liver").find("empty"),
            std::string::npos);
  // Disabled bounds accept anything finite.
  core::PlausibilityOptions off;
  off.min_diagonal = 0.0;
  off.max_diagonal = std::numeric_limits<double>::infinity();
  off.min_volume = 0.0;
  off.max_volume = std::numeric_limits<double>::infinity();
  EXPECT_EQ(core::implausibleOrganSize(big, 1e6, "liver", off), "");
  // Bad options are a ConfigError naming the key.
  core::PlausibilityOptions bad;
  bad.min_diagonal = 2.0;
  try {
    core::implausibleOrganSize(liver, 1e-3, "liver", bad);
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("min_diagonal"), std::string::npos);
  }
  EXPECT_THROW(core::requirePlausibleOrganSize(big, -1.0, "liver"), core::InvalidArgument);
}

}  // namespace
